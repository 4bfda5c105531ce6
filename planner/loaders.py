"""Read part outlines from JSON, GeoJSON, WKT and DXF files.

Only the outer boundary matters to a probe that approaches from outside, so holes are
dropped (and said so in ``Part.notes``). DXF drawings as CAD programs export them are
handled: closed polylines, and LINE / ARC / CIRCLE / open polyline pieces in any order
and direction, chained end to end into closed loops; the largest loop is the outline.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "p.wkt").write_text("POLYGON ((0 0, 30 0, 30 20, 0 20, 0 0))")
>>> load(d / "p.wkt").area
600.0
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely
import shapely.geometry

from planner.part import DXF_CHORD_TOLERANCE, Part, PartError, load_json_text

__all__ = ["load", "load_dxf", "chain_loops"]


def load(path: Path, chord_tolerance: float = DXF_CHORD_TOLERANCE) -> Part:
    """Load a part from ``path``, choosing the reader by suffix."""
    suffix = path.suffix.lower()
    if suffix not in (".json", ".geojson", ".wkt", ".dxf"):
        raise PartError(
            f"{path}: unknown part file type {suffix!r} (use .json, .geojson, .wkt, .dxf)"
        )
    if not path.exists():
        raise PartError(f"{path}: no such file")
    if not path.is_file():
        raise PartError(f"{path}: not a regular file")
    if suffix == ".dxf":
        return load_dxf(path, chord_tolerance)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PartError(f"{path}: cannot read ({exc})") from None
    name = path.stem
    if suffix == ".wkt":
        try:
            geom = shapely.from_wkt(text.strip())
        except shapely.errors.GEOSException as exc:
            raise PartError(f"{path}: not valid WKT ({exc})") from None
        return _from_geometry(geom, name, "mm", str(path))
    data = load_json_text(text, str(path))
    if isinstance(data, dict) and "type" in data and "vertices" not in data:
        return _from_geojson(data, name, str(path))
    if not isinstance(data, dict) or "vertices" not in data:
        raise PartError(f'{path}: expected {{"name", "units", "vertices"}} or GeoJSON')
    try:
        return Part(
            data["vertices"],
            name=data.get("name", name),
            units=data.get("units", "mm"),
        )
    except PartError as exc:
        raise PartError(f"{path}: {exc}") from None


def _from_geojson(data: dict, name: str, source: str) -> Part:
    kind = data.get("type")
    props = {}
    if kind == "FeatureCollection":
        feats = data.get("features") or []
        if not feats:
            raise PartError(f"{source}: the GeoJSON FeatureCollection has no features")
        geoms = [shapely.geometry.shape(f["geometry"]) for f in feats if f.get("geometry")]
        geom = max(geoms, key=lambda g: g.area)
        props = next((f.get("properties") or {} for f in feats), {})
    elif kind == "Feature":
        geom = shapely.geometry.shape(data["geometry"])
        props = data.get("properties") or {}
    else:
        try:
            geom = shapely.geometry.shape(data)
        except (KeyError, ValueError, TypeError, shapely.errors.GEOSException) as exc:
            raise PartError(f"{source}: not a GeoJSON geometry ({exc})") from None
    return _from_geometry(geom, props.get("name", name), props.get("units", "mm"), source)


def _from_geometry(geom, name: str, units: str, source: str) -> Part:
    notes = []
    if isinstance(geom, shapely.MultiPolygon):
        parts = sorted(geom.geoms, key=lambda g: g.area, reverse=True)
        notes.append(f"{len(parts)} polygons in the file; the largest is the part")
        geom = parts[0]
    if not isinstance(geom, shapely.Polygon) or geom.is_empty:
        raise PartError(f"{source}: expected a polygon, got {geom.geom_type}")
    if len(geom.interiors):
        notes.append(
            f"{len(geom.interiors)} hole(s) ignored: a probe from outside never meets a hole"
        )
    try:
        return Part(np.asarray(geom.exterior.coords), name=name, units=units, notes=notes)
    except PartError as exc:
        raise PartError(f"{source}: {exc}") from None


def load_dxf(path: Path, chord_tolerance: float = DXF_CHORD_TOLERANCE) -> Part:
    """Load the largest closed loop of a DXF drawing's model space.

    Parameters
    ----------
    path : Path
        The drawing.
    chord_tolerance : float
        Largest distance between an arc (or bulge, circle) and its chords.
    """
    import ezdxf
    from ezdxf import path as dxfpath

    if not chord_tolerance > 0:
        raise PartError(f"chord tolerance must be positive, got {chord_tolerance}")
    try:
        doc = ezdxf.readfile(str(path))
    except (OSError, ezdxf.DXFStructureError, UnicodeDecodeError) as exc:
        raise PartError(f"{path}: not a readable DXF file ({exc})") from None
    pieces: list[np.ndarray] = []
    kinds = ("LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "ELLIPSE", "SPLINE")
    for entity in doc.modelspace():
        if entity.dxftype() not in kinds:
            continue
        try:
            p = dxfpath.make_path(entity)
        except (TypeError, ValueError):
            continue
        pts = np.array([(v.x, v.y) for v in p.flattening(chord_tolerance)], dtype=float)
        if len(pts) >= 2:
            pieces.append(pts)
    if not pieces:
        raise PartError(f"{path}: no LINE, ARC, CIRCLE or polyline entities in model space")
    loops = chain_loops(pieces)
    if not loops:
        raise PartError(
            f"{path}: no closed loop: {len(pieces)} segments do not join end to end into an outline"
        )
    areas = [abs(shapely.Polygon(lp).area) for lp in loops]
    best = int(np.argmax(areas))
    notes = [f"arcs polygonized to a chord tolerance of {chord_tolerance:g}"]
    if len(loops) > 1:
        notes.append(f"{len(loops)} closed loops in the drawing; the largest is the outline")
    try:
        return Part(loops[best], name=path.stem, units=_dxf_units(doc), notes=notes)
    except PartError as exc:
        raise PartError(f"{path}: {exc}") from None


def _dxf_units(doc) -> str:
    code = doc.header.get("$INSUNITS", 4)
    return {1: "in", 2: "ft", 4: "mm", 5: "cm", 6: "m", 13: "um"}.get(code, "mm")


def chain_loops(pieces: list[np.ndarray], tolerance: float | None = None) -> list[np.ndarray]:
    """Join polyline pieces end to end into closed loops.

    Parameters
    ----------
    pieces : list of (k, 2) arrays
        Open or closed polylines in any order and direction.
    tolerance : float, optional
        Endpoints closer than this are the same point; default 1e-6 of the extent.

    Returns
    -------
    list of (m, 2) arrays
        Each loop's vertices without the closing repeat. Pieces that do not close
        into a loop are left out.
    """
    allpts = np.vstack(pieces)
    extent = float(np.ptp(allpts, axis=0).max()) or 1.0
    tol = tolerance if tolerance is not None else 1e-6 * extent
    loops: list[np.ndarray] = []
    open_pieces = []
    for p in pieces:
        if np.linalg.norm(p[0] - p[-1]) <= tol and len(p) >= 4:
            loops.append(p[:-1])
        else:
            open_pieces.append(p)
    # Snap endpoints to a grid of cell `tol`; look in neighbouring cells too.
    ends: dict[tuple[int, int], list[tuple[int, int]]] = {}

    def key(pt: np.ndarray) -> tuple[int, int]:
        return (math.floor(pt[0] / tol), math.floor(pt[1] / tol))

    for i, p in enumerate(open_pieces):
        for side, pt in ((0, p[0]), (1, p[-1])):
            ends.setdefault(key(pt), []).append((i, side))

    def partners(pt: np.ndarray, used: list[bool]):
        kx, ky = key(pt)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for i, side in ends.get((kx + dx, ky + dy), ()):
                    if not used[i]:
                        q = open_pieces[i][0 if side == 0 else -1]
                        if np.linalg.norm(q - pt) <= tol:
                            yield i, side

    used = [False] * len(open_pieces)
    for start in range(len(open_pieces)):
        if used[start]:
            continue
        used[start] = True
        chain = [open_pieces[start]]
        first = open_pieces[start][0]
        closed = False
        while True:
            tail = chain[-1][-1]
            if len(chain) > 1 and np.linalg.norm(tail - first) <= tol:
                closed = True
                break
            nxt = next(partners(tail, used), None)
            if nxt is None:
                break
            i, side = nxt
            used[i] = True
            chain.append(open_pieces[i] if side == 0 else open_pieces[i][::-1])
        if closed:
            pts = np.vstack([chain[0]] + [c[1:] for c in chain[1:]])
            loops.append(pts[:-1])
    return loops
