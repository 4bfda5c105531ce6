"""Read part outlines from the text formats: JSON, GeoJSON and WKT.

Only the outer boundary matters to a probe that approaches from outside, so holes are
dropped (and said so in the notes). Content is checked as structure before any library
sees it (GeoJSON members and their types, empty WKT, finite in-range coordinates), so
every bad file ends as one :class:`~planner.errors.PartError` line. A reader returns a
:class:`~planner.io.records.Drawing`; :meth:`planner.planar.part.Part.from_file` builds
the part (through :mod:`planner.io.registry`).

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "p.wkt").write_text("POLYGON ((0 0, 30 0, 30 20, 0 20, 0 0))")
>>> drawing = read_text(d / "p.wkt")
>>> drawing.name, drawing.units, drawing.vertices.shape
('p', 'mm', (5, 2))
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely

from planner.errors import PartError
from planner.io.records import Drawing
from planner.messages import one_line
from planner.planar.outline import as_vertex_array, signed_area

__all__ = ["read_text", "TEXT_SUFFIXES"]

#: The suffixes read here (``.json`` holds either a plain outline or GeoJSON).
TEXT_SUFFIXES = (".json", ".geojson", ".wkt")
#: GeoJSON geometry types that are valid but have no outline to probe.
_NOT_POLYGONS = ("Point", "MultiPoint", "LineString", "MultiLineString", "GeometryCollection")


def read_text(
    path: Path, units: str | None = None, chord_tolerance: float | None = None
) -> Drawing:
    """The outline in a ``.json`` (``{"name", "units", "vertices"}`` or GeoJSON),
    ``.geojson`` or ``.wkt`` file.

    Parameters
    ----------
    path : Path
        An existing file; the format is chosen by its suffix (``.wkt``, else JSON).
    units : str, optional
        The unit of a file that declares none (default millimetres, with a note); a
        declared unit is kept (the caller converts).
    chord_tolerance : float, optional
        Unused: these formats hold no curves (the readers share one signature).

    Raises
    ------
    PartError
        Unreadable text, malformed content or no usable outline (without the file
        name: the registry adds it).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "wedge.json"
    >>> _ = f.write_text('{"units": "in", "vertices": [[0, 0], [1, 0], [0, 1]]}')
    >>> d = read_text(f)
    >>> d.name, d.units, d.notes
    ('wedge', 'in', ())
    >>> _ = f.write_text('{"vertices": [[0, 0], [1, 0], [0, 1]]}')
    >>> read_text(f).notes
    ('the file gives no units: millimetres assumed',)
    >>> read_text(f, units="in").units
    'in'
    """
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise PartError(f"cannot read ({one_line(exc)})") from None
    return _from_text(text, path.suffix.lower(), path.stem, units)


def _from_text(text: str, suffix: str, name: str, units: str | None = None) -> Drawing:
    if suffix == ".wkt":
        return _from_wkt(text, name, units)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PartError(f"not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise PartError("not valid JSON (nested too deeply)") from None
    except ValueError as exc:  # integers past Python's 4300-digit conversion limit
        raise PartError(f"not valid JSON ({one_line(exc)[:80]})") from None
    if isinstance(data, dict) and "type" in data and "vertices" not in data:
        return _from_geojson(data, name, units)
    if not isinstance(data, dict) or "vertices" not in data:
        got = type(data).__name__ if not isinstance(data, dict) else "an object without them"
        raise PartError(f'expected {{"name", "units", "vertices"}} or GeoJSON, got {got}')
    unit, notes = _units(data, units)
    return Drawing(data["vertices"], _label(data, "name", name), unit, tuple(notes))


def _units(props: dict, units: str | None) -> tuple[str, list[str]]:
    """The part's unit and, when it is a guess, the note that says so.

    A file without units is read in ``--units`` when given (the user said so: nothing
    to note), else in millimetres, noted as an STL's are: a part drawn in inches would
    otherwise be planned 25.4 times too small without a word.
    """
    declared = props.get("units")
    if declared is not None or units is not None:
        return _label(props, "units", units or "mm"), []
    return "mm", ["the file gives no units: millimetres assumed"]


def _label(props: dict, key: str, default: str) -> str:
    """A name or unit: a non-empty one-line string (a number here is a mistake)."""
    value = props.get(key)
    if value is None:
        return default
    if not isinstance(value, str):
        raise PartError(f"{key!r} must be a string, got {type(value).__name__} {value!r:.40}")
    if not value.strip() or len(value.splitlines()) > 1:
        raise PartError(f"{key!r} must be a non-empty single line, got {value!r:.40}")
    return value


def _ring(coords: object, where: str) -> np.ndarray:
    """One ring of positions, checked for type, finiteness and range before any arithmetic."""
    # GeoJSON and WKT positions may carry a third (height) coordinate: drop it.
    if isinstance(coords, np.ndarray) and coords.ndim == 2 and coords.shape[1] in (2, 3):
        pts: object = coords[:, :2]  # from shapely: already numeric, keep it vectorized
    elif isinstance(coords, list):
        pts = [p[:2] if isinstance(p, list) and len(p) == 3 else p for p in coords]
    else:
        raise PartError(f"{where} must be a list of positions, got {type(coords).__name__}")
    try:
        return as_vertex_array(pts)
    except PartError as exc:
        raise PartError(f"{where}: {exc}") from None


def _rings(coords: object, where: str) -> list[np.ndarray]:
    if not isinstance(coords, list):
        raise PartError(
            f"{where}: coordinates must be a list of rings, got {type(coords).__name__}"
        )
    return [_ring(r, f"{where} ring {k}") for k, r in enumerate(coords)]


def _geojson_polygons(geom: object, where: str) -> list[list[np.ndarray]]:
    """A Polygon or MultiPolygon geometry as lists of rings (exterior first)."""
    if geom is None:
        raise PartError(f"{where} has a null geometry")
    if not isinstance(geom, dict):
        raise PartError(f"{where}: a geometry must be an object, got {type(geom).__name__}")
    kind, coords = geom.get("type"), geom.get("coordinates")
    if kind == "Polygon":
        return [_rings(coords, where)]
    if kind == "MultiPolygon":
        if not isinstance(coords, list):
            raise PartError(f"{where}: MultiPolygon coordinates must be a list of polygons")
        return [_rings(c, f"{where} polygon {k}") for k, c in enumerate(coords)]
    if kind in _NOT_POLYGONS:
        raise PartError(f"{where} is a {kind}, not a Polygon or MultiPolygon")
    raise PartError(f"{where}: unknown GeoJSON geometry type {kind!r:.40}")


def _feature(feature: object, where: str) -> tuple[object, dict]:
    """A Feature's geometry (possibly None) and properties, checked for shape."""
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        raise PartError(f"{where} is not a GeoJSON Feature")
    if "geometry" not in feature:
        raise PartError(f"{where} has no 'geometry' member")
    props = feature.get("properties")
    if props is None:
        props = {}
    if not isinstance(props, dict):
        raise PartError(
            f"{where}: properties must be an object or null, got {type(props).__name__}"
        )
    return feature["geometry"], props


def _from_geojson(data: dict, name: str, units: str | None = None) -> Drawing:
    kind = data.get("type")
    if kind == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list):
            raise PartError(f"'features' must be a list, got {type(feats).__name__}")
        if not feats:
            raise PartError("the GeoJSON FeatureCollection has no features")
        found, skipped = [], 0
        for k, f in enumerate(feats):
            geom, props = _feature(f, f"feature {k}")
            if geom is None or (isinstance(geom, dict) and geom.get("type") in _NOT_POLYGONS):
                skipped += 1  # labels, points and unlocated features carry no outline
                continue
            found += [(poly, props) for poly in _geojson_polygons(geom, f"feature {k}")]
        if not found:
            raise PartError("no feature of the FeatureCollection has a Polygon geometry")
        notes = [f"{skipped} feature(s) without a polygon skipped"] if skipped else []
        return _from_polygons(found, name, notes, units)
    if kind == "Feature":
        geom, props = _feature(data, "the Feature")
        polys = [(p, props) for p in _geojson_polygons(geom, "the Feature")]
        return _from_polygons(polys, name, units=units)
    polys = [(p, {}) for p in _geojson_polygons(data, "the geometry")]
    return _from_polygons(polys, name, units=units)


def _from_wkt(text: str, name: str, units: str | None = None) -> Drawing:
    try:
        # NaN coordinates make shapely warn; they are reported below, as one line.
        with np.errstate(all="ignore"):
            geom = shapely.from_wkt(text.strip())
    except (shapely.errors.GEOSException, ValueError, TypeError) as exc:
        raise PartError(f"not valid WKT ({one_line(exc)[:120]})") from None
    if isinstance(geom, shapely.Polygon):
        geoms = [geom]
    elif isinstance(geom, shapely.MultiPolygon):
        geoms = list(geom.geoms)
    else:
        got = "nothing" if geom is None else geom.geom_type
        raise PartError(f"expected a POLYGON or MULTIPOLYGON, got {got}")
    polys = []
    for k, g in enumerate(geoms):
        where = f"polygon {k}" if len(geoms) > 1 else "the polygon"
        rings = [g.exterior, *g.interiors] if not g.is_empty else []
        polys.append(
            ([_ring(np.asarray(r.coords), f"{where} ring {j}") for j, r in enumerate(rings)], {})
        )
    return _from_polygons(polys, name, units=units)


def _from_polygons(
    polys: list[tuple[list[np.ndarray], dict]],
    name: str,
    notes: list[str] | None = None,
    units: str | None = None,
) -> Drawing:
    """The part from the largest non-empty polygon; coordinates are already checked."""
    notes = list(notes or [])
    polys = [(rings, props) for rings, props in polys if rings]
    if not polys:
        raise PartError("the polygon is empty")
    if len(polys) > 1:
        notes.append(f"{len(polys)} polygons in the file; the largest is the part")
    rings, props = max(polys, key=lambda rp: abs(signed_area(rp[0][0])))
    if len(rings) > 1:
        notes.append(f"{len(rings) - 1} hole(s) ignored: a probe from outside never meets a hole")
    unit, unit_notes = _units(props, units)
    return Drawing(rings[0], _label(props, "name", name), unit, (*unit_notes, *notes))
