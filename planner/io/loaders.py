"""Read part outlines from JSON, GeoJSON, WKT and DXF files.

Only the outer boundary matters to a probe that approaches from outside, so holes are
dropped (and said so in ``Part.notes``). DXF drawings as CAD programs export them are
handled by :mod:`planner.io.dxf` (tolerant reading, block references, loops joined within
a tolerance, units from the header).

Content is checked as structure before any library sees it (GeoJSON members and their
types, empty WKT, finite in-range coordinates), so every bad file ends as one
:class:`~planner.errors.PartError` line starting with the file name.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "p.wkt").write_text("POLYGON ((0 0, 30 0, 30 20, 0 20, 0 0))")
>>> load(d / "p.wkt").area
600.0
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely

from planner.core.units import canonical_unit
from planner.defaults import ALL_PART_SUFFIXES as PART_SUFFIXES
from planner.errors import PartError
from planner.io.dxf import join_loops, load_dxf
from planner.messages import one_line, show_path
from planner.planar.outline import as_vertex_array, signed_area
from planner.planar.part import Part

__all__ = ["load", "load_dxf", "chain_loops"]

#: GeoJSON geometry types that are valid but have no outline to probe.
_NOT_POLYGONS = ("Point", "MultiPoint", "LineString", "MultiLineString", "GeometryCollection")


def load(path: str | Path, chord_tolerance: float | None = None, units: str | None = None) -> Part:
    """Load a part from ``path``, choosing the reader by suffix.

    Parameters
    ----------
    path : str or Path
        A ``.json`` part (``{"name", "units", "vertices"}``) or GeoJSON, ``.geojson``,
        ``.wkt``, ``.dxf`` or ``.svg`` file.
    chord_tolerance : float, optional
        For DXF: the largest distance between an arc and its polygonization, in the
        drawing's units (default 0.01 mm converted).
    units : str, optional
        The unit the part should be in. A file that declares units (a JSON or GeoJSON
        ``units``, a DXF header) is converted into it; one that does not is read as
        being in it. Without it, undeclared JSON, GeoJSON and WKT are millimetres, and
        the part's notes say so (as a mesh's do).

    Raises
    ------
    PartError
        One line naming the file and the problem: missing or unreadable file, unknown
        suffix, malformed content, or no usable outline in it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> f = d / "wedge.json"
    >>> _ = f.write_text('{"name": "wedge", "units": "in", "vertices": [[0, 0], [1, 0], [0, 1]]}')
    >>> p = load(f)
    >>> p.name, p.units, p.area
    ('wedge', 'in', 0.5)
    >>> q = load(f, units="mm")  # declared inches, converted
    >>> q.units, round(q.area, 2)
    ('mm', 322.58)
    >>> _ = f.write_text('{"vertices": [[0, 0], [1, 0], [0, 1]]}')  # no units
    >>> load(f).notes
    ['the file gives no units: millimetres assumed']
    >>> load(f, units="in").notes  # --units says what they are
    []
    >>> load(d / "missing.wkt")
    Traceback (most recent call last):
    ...
    planner.errors.PartError: .../missing.wkt: no such file
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in PART_SUFFIXES:
        raise PartError(
            f"{show_path(path)}: unknown part file type {suffix!r} (use {', '.join(PART_SUFFIXES)})"
        )
    try:
        exists, regular = path.exists(), path.is_file()
    except (OSError, ValueError) as exc:  # permissions, OS-specific name limits
        raise PartError(f"{show_path(path)}: not a usable path ({one_line(exc)})") from None
    if not exists:
        raise PartError(f"{show_path(path)}: no such file")
    if not regular:
        raise PartError(f"{show_path(path)}: not a regular file")
    if suffix == ".dxf":
        return load_dxf(path, chord_tolerance, units)
    if suffix == ".svg":
        from planner.io.svg import load_svg

        return load_svg(path, chord_tolerance, units)
    if units is not None and canonical_unit(units) is None:
        raise PartError(f"{show_path(path)}: unknown length unit {units!r:.40}")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise PartError(f"{show_path(path)}: cannot read ({one_line(exc)})") from None
    try:
        part = _from_text(text, suffix, path.stem, units)
        return part if units is None else part.converted(units)
    except PartError as exc:
        raise PartError(f"{show_path(path)}: {exc}") from None


def _from_text(text: str, suffix: str, name: str, units: str | None = None) -> Part:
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
    return Part(data["vertices"], name=_label(data, "name", name), units=unit, notes=notes)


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


def _from_geojson(data: dict, name: str, units: str | None = None) -> Part:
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


def _from_wkt(text: str, name: str, units: str | None = None) -> Part:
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
) -> Part:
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
    return Part(rings[0], name=_label(props, "name", name), units=unit, notes=unit_notes + notes)


def chain_loops(pieces: list[np.ndarray], tolerance: float | None = None) -> list[np.ndarray]:
    """Join polyline pieces end to end into closed loops (see :func:`planner.io.dxf.join_loops`).

    Parameters
    ----------
    pieces : list of (k, 2) arrays
        Open or closed polylines in any order and direction.
    tolerance : float, optional
        Endpoints closer than this are the same point; default 1e-6 of the extent.

    Returns
    -------
    list of (m, 2) arrays
        Each loop's vertices without the closing repeat; pieces in no loop are left out.

    Examples
    --------
    >>> pieces = [np.array([[0.0, 0], [2, 0]]), np.array([[0.0, 2], [0, 0]]),
    ...           np.array([[2.0, 0], [2, 2], [0, 2]])]
    >>> [loop.tolist() for loop in chain_loops(pieces)]
    [[[0.0, 0.0], [0.0, 2.0], [2.0, 2.0], [2.0, 0.0]]]
    """
    extent = float(np.ptp(np.vstack(pieces), axis=0).max()) or 1.0
    return join_loops(pieces, tolerance if tolerance is not None else 1e-6 * extent)[0]
