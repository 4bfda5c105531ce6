"""Read a part's outline from an SVG drawing (paths with lines, arcs and Béziers).

svgelements parses the document and applies every transform (groups, ``viewBox``);
each shape (path, rect, circle, ellipse, polygon) is sampled on its own segments
within a chord tolerance, and the pieces are joined into loops exactly as DXF pieces
are (:func:`planner.io.dxf_reader.join_loops`, holes reported, arcs fitted as features).

Units: svgelements gives CSS pixels (96 per inch). A document whose ``width`` carries
a physical unit (``100mm``, ``4in``, ``pt``, ``pc``, ``cm``) is read in millimetres; one
without (a bare ``viewBox``, ``px``) declares no physical size and needs ``units``:
its user units are then taken to be that unit. SVG's y axis points down; the outline
is mirrored to the usual y-up frame (noted).

Examples
--------
>>> import tempfile, pathlib
>>> doc = ('<svg xmlns="http://www.w3.org/2000/svg" width="60mm" height="30mm" '
...        'viewBox="0 0 60 30"><rect x="10" y="5" width="40" height="20"/></svg>')
>>> path = pathlib.Path(tempfile.mkdtemp()) / "plate.svg"
>>> _ = path.write_text(doc)
>>> drawing = read_svg(path)
>>> drawing.units, len(drawing.vertices)
('mm', 4)
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from planner.core.units import canonical_unit, convert
from planner.defaults import DXF_CHORD_TOLERANCE
from planner.errors import MissingUnitsError, PartError
from planner.io.dxf_reader import ORIGINAL_FLATTENING, OriginalPiece, _joined, drawing_from_pieces
from planner.io.records import Drawing

__all__ = ["read_svg", "SVG_SUFFIX"]

#: The file suffix read here.
SVG_SUFFIX = ".svg"
#: Millimetres per unit of the physical units an SVG size can carry.
_MM_PER = {"mm": 1.0, "cm": 10.0, "in": 25.4, "pt": 25.4 / 72, "pc": 25.4 / 6, "q": 0.25}
_PHYSICAL = tuple(_MM_PER)
_MAX_SAMPLES = 1 << 16


def _physical_size(path: Path) -> str | None:
    """The physical unit of the root's width (or height), or None."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise PartError(f"not a readable SVG file ({' '.join(str(exc).split())[:120]})") from None
    for key in ("width", "height"):
        value = root.get(key, "")
        m = re.fullmatch(r"\s*[-+]?[\d.eE+-]+\s*([a-zA-Z]*)\s*", value)
        if m and m.group(1).lower() in _PHYSICAL:
            return m.group(1).lower()
    return None


def read_svg(
    path: Path,
    units: str | None = None,
    chord_tolerance: float | None = None,
    loop: int | None = None,
) -> Drawing:
    """The outline of an SVG drawing.

    Parameters
    ----------
    path : Path
    units : str, optional
        For a drawing without a physical size, the unit of its user coordinates (a
        physically sized drawing is read in millimetres; the caller converts).
    chord_tolerance : float, optional
        Largest sagitta of the sampled curves, in the drawing's units (default 0.01 mm).
    loop : int, optional
        Which outline to take (1, the largest, by default; see
        :func:`planner.io.dxf_reader.drawing_from_pieces`).

    Raises
    ------
    PartError
        Without the file name (the registry adds it): unreadable, no physical size and no
        ``units``, no shapes, or no closed loop.

    Examples
    --------
    A 40 x 20 mm rectangle (SVG's y-down frame is mirrored to y-up):

    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "plate.svg"
    >>> _ = f.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="40mm" height="20mm" '
    ...                  'viewBox="0 0 40 20"><rect width="40" height="20"/></svg>')
    >>> d = read_svg(f)
    >>> d.units, d.vertices.shape
    ('mm', (4, 2))
    >>> d.notes[-1]
    "SVG's y-down frame mirrored to y-up"
    """
    from svgelements import SVG, Close, Move, Shape
    from svgelements import Path as SvgPath

    sized = _physical_size(path)
    if sized:
        from svgelements import Length

        # Millimetres per pixel as svgelements converts this unit (it rounds mm/in).
        file_units = "mm"
        scale = _MM_PER[sized] / float(Length(f"1{sized}").value(ppi=96.0))
    elif units is None:
        raise MissingUnitsError(
            "the SVG declares no physical size (width/height in mm, cm, in, pt or pc)"
        )
    else:
        file_units, scale = canonical_unit(units), 1.0
    tol = (
        convert(DXF_CHORD_TOLERANCE, "mm", file_units)
        if chord_tolerance is None
        else float(chord_tolerance)
    )
    if not (math.isfinite(tol) and tol > 0):
        raise PartError(f"chord tolerance must be a positive finite number, got {tol:g}")
    try:
        doc = SVG.parse(str(path), reify=True)
    except Exception as exc:  # noqa: BLE001 - svgelements raises many kinds on bad input
        raise PartError(f"not a readable SVG file ({type(exc).__name__})") from None
    if not sized:
        # Without a physical size, user units are what the viewBox maps to pixels.
        vb = getattr(doc, "viewbox", None)
        w = getattr(doc, "width", None)
        if vb is not None and w and getattr(vb, "width", None):
            scale = float(vb.width) / float(w)
    pieces: list[np.ndarray] = []
    originals: list[OriginalPiece] = []  # each piece's curves sampled far finer
    for element in doc.elements():
        if not isinstance(element, Shape):
            continue
        try:
            segs = list(SvgPath(element))
        except Exception:  # noqa: BLE001 - a degenerate shape draws nothing
            continue
        current: list[np.ndarray] = []
        current_o: list[OriginalPiece] = []
        for seg in segs:
            if isinstance(seg, Move):
                if current:
                    pieces.append(np.vstack(current))
                    originals.append(_joined(current_o))
                current, current_o = [], []
                continue
            pts = _sample(seg, tol / scale)
            if pts is None:
                continue
            current.append(pts if not current else pts[1:])
            current_o.append(_original_segment(seg, pts, tol * ORIGINAL_FLATTENING / scale))
            if isinstance(seg, Close):
                pieces.append(np.vstack(current))
                originals.append(_joined(current_o))
                current, current_o = [], []
        if current:
            pieces.append(np.vstack(current))
            originals.append(_joined(current_o))
    flip = np.array([scale, -scale])
    keep = [
        k
        for k, p in enumerate(pieces)
        if len(p) >= 2 and np.isfinite(p).all() and np.isfinite(originals[k].points).all()
    ]
    pieces = [pieces[k] * flip for k in keep]
    originals = [
        OriginalPiece(originals[k].points * flip, originals[k].kinds, originals[k].circles)
        for k in keep
    ]
    if not pieces:
        raise PartError("no path, rect, circle, ellipse or polygon with an outline")
    drawing = drawing_from_pieces(
        pieces, path.stem, file_units, tol, "svgelements", originals, loop=loop
    )
    return Drawing(
        drawing.vertices,
        drawing.name,
        drawing.units,
        (*drawing.notes, "SVG's y-down frame mirrored to y-up"),
        curves=drawing.curves,
        holes=drawing.holes,
        original=drawing.original,
    )


def _original_segment(seg, pts: np.ndarray, tol: float) -> OriginalPiece:
    """A segment's own geometry: a line as it is, a curve sampled within ``tol``."""
    if type(seg).__name__ in ("Line", "Close"):
        return OriginalPiece.straight(pts)
    fine = _sample(seg, tol)
    if fine is None or len(fine) < 2:
        return OriginalPiece.straight(pts)
    fine[0], fine[-1] = pts[0], pts[-1]  # the same ends as the sampled piece
    k = len(fine) - 1
    return OriginalPiece(fine, np.full(k, 2, int), np.full((k, 3), np.nan))


def _sample(seg, tol: float) -> np.ndarray | None:
    """Points along one segment, chords sagging about ``tol`` at most."""
    try:
        length = float(seg.length(error=1e-9))
    except Exception:  # noqa: BLE001 - a zero-length or degenerate segment
        return None
    start, end = seg.start, seg.end
    if start is None or end is None or not math.isfinite(length):
        return None
    kind = type(seg).__name__
    if kind in ("Line", "Close"):
        n = 1
    else:
        # A chord c on curvature k sags c^2 k / 8; k <= 2 pi / L bounds a closed-ish curve
        # poorly, so sample generously: chords of sqrt(8 tol L / (2 pi)) or shorter.
        chord = math.sqrt(max(8.0 * tol * max(length, tol) / (2 * math.pi), 1e-300))
        n = min(_MAX_SAMPLES, max(16, math.ceil(length / chord)))
    t = np.linspace(0.0, 1.0, n + 1)
    if hasattr(seg, "npoint"):
        return np.asarray(seg.npoint(t), dtype=float).reshape(-1, 2)
    return np.array([[p[0], p[1]] for p in (seg.point(float(x)) for x in t)], dtype=float)
