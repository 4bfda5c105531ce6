"""Boundary features of a part: straight lines and circular arcs.

A part's outline is stored as a counter-clockwise polygon (its polyline approximation)
and, beside it, as an ordered list of features: each a :class:`Line` or an
:class:`Arc` covering a run of consecutive polygon edges. Arcs come from CAD curves
(ARC, CIRCLE, bulges) or are fitted within a tolerance to smooth chains of chords
(splines, ellipses, a cycloid exported as hundreds of short segments): a chain whose
vertices all lie within ``tolerance`` of one circle (chord midpoints included), turning the
same way at every vertex by less than :data:`MAX_TURN`, is one arc.

Arcs are counter-clockwise from ``start_angle`` to ``end_angle`` (radians,
``end_angle > start_angle``) around ``center``. On a counter-clockwise outline a
*convex* arc (the part inside its circle) is traversed counter-clockwise; a concave
one (a fillet into the part) clockwise, which ``convex`` records.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0, np.pi, 17)
>>> half_disc = np.column_stack([np.cos(t), np.sin(t)]) * 10
>>> features, owner = fit_features(half_disc, 0.05)  # its chords sag 0.048
>>> [f.kind for f in features], owner.tolist().count(0)
(['arc', 'line'], 16)
>>> round(features[0].radius, 12), features[0].convex
(10.0, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import PartError

__all__ = ["Line", "Arc", "Feature", "fit_features", "line_features", "feature_from_dict"]

#: Largest turn at one vertex of a chord chain fitted as an arc (radians): a sharper
#: turn is a corner.
MAX_TURN = math.radians(20.0)
#: A chain's chords may sag from its fitted circle by this many tolerances (its vertices
#: by one): an exported curve's vertices lie on it, its chords cut inside. A straight
#: edge tangent to an arc sags far more from any circle through its ends and the arc.
CHORD_SLACK = 3.0
#: A fitted circle larger than this many outline extents is a straight line.
_MAX_RADIUS = 1e4


@dataclass(frozen=True)
class Line:
    """A straight boundary feature from ``start`` to ``end``.

    Attributes
    ----------
    start, end : tuple of float
    edges : tuple of int
        The polygon edges it covers (first, last), inclusive.

    Examples
    --------
    >>> line = Line((0.0, 0.0), (40.0, 0.0), (0, 0))
    >>> line.kind, line.to_dict()
    ('line', {'kind': 'line', 'start': [0.0, 0.0], 'end': [40.0, 0.0]})
    >>> feature_from_dict(line.to_dict()).end  # edges are not serialized
    (40.0, 0.0)
    """

    start: tuple[float, float]
    end: tuple[float, float]
    edges: tuple[int, int] = (0, 0)

    kind = "line"

    def to_dict(self) -> dict:
        """``{"kind": "line", "start", "end"}`` (probe-plan/2)."""
        return {"kind": "line", "start": list(self.start), "end": list(self.end)}


@dataclass(frozen=True)
class Arc:
    """A circular-arc boundary feature.

    Attributes
    ----------
    center : tuple of float
    radius : float
    start_angle, end_angle : float
        Radians, counter-clockwise, ``start_angle < end_angle <= start_angle + 2 pi``.
    convex : bool
        True when the part lies inside the circle (the outline runs counter-clockwise
        along it); False for a concave fillet.
    edges : tuple of int
        The polygon edges it covers (first, last), inclusive.

    Examples
    --------
    The upper half of a circle of radius 10 about the origin:

    >>> arc = Arc((0.0, 0.0), 10.0, 0.0, math.pi, True, (0, 15))
    >>> arc.kind, round(arc.span, 6)
    ('arc', 3.141593)
    >>> (np.round(arc.point([0.0, math.pi / 2]), 6) + 0.0).tolist()
    [[10.0, 0.0], [0.0, 10.0]]
    >>> arc.contains_angle([0.5, 1.5, -0.5], margin=0.2).tolist()
    [True, True, False]
    >>> back = feature_from_dict(arc.to_dict())
    >>> back.radius, back.convex, back.span == arc.span
    (10.0, True, True)
    """

    center: tuple[float, float]
    radius: float
    start_angle: float
    end_angle: float
    convex: bool = True
    edges: tuple[int, int] = (0, 0)

    kind = "arc"

    @property
    def span(self) -> float:
        """The arc's angle (radians)."""
        return self.end_angle - self.start_angle

    def point(self, angle) -> np.ndarray:
        """Points of the circle at ``angle`` (radians), shape (..., 2)."""
        a = np.asarray(angle, float)
        return np.stack([np.cos(a), np.sin(a)], -1) * self.radius + np.asarray(self.center)

    def contains_angle(self, angle, margin: float = 0.0) -> np.ndarray:
        """True where ``angle`` lies on the arc at least ``margin`` from both ends."""
        rel = np.mod(np.asarray(angle, float) - self.start_angle, 2 * math.pi)
        return (rel >= margin) & (rel <= self.span - margin)

    def to_dict(self) -> dict:
        """``{"kind": "arc", "center", "radius", "start_angle", "end_angle"}`` (probe-plan/2)."""
        return {
            "kind": "arc",
            "center": list(self.center),
            "radius": self.radius,
            "start_angle": self.start_angle,
            "end_angle": self.end_angle,
            "convex": self.convex,
        }


Feature = Line | Arc


def feature_from_dict(data: object) -> Feature:
    """A feature from its probe-plan/2 object (the inverse of ``to_dict``).

    Raises
    ------
    PartError
        Not a line or arc object with finite numbers.

    Examples
    --------
    >>> feature_from_dict({"kind": "line", "start": [0, 0], "end": [1, 0]}).end
    (1.0, 0.0)
    """
    if not isinstance(data, dict) or data.get("kind") not in ("line", "arc"):
        raise PartError('a boundary feature must be {"kind": "line" or "arc", ...}')

    def num(key: str) -> float:
        v = data.get(key)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise PartError(f"a boundary {data['kind']}'s {key} must be a finite number")
        return float(v)

    def pair(key: str) -> tuple[float, float]:
        v = data.get(key)
        if not isinstance(v, list) or len(v) != 2:
            raise PartError(f"a boundary {data['kind']}'s {key} must be 2 numbers")
        out = tuple(float(c) for c in v if isinstance(c, int | float) and not isinstance(c, bool))
        if len(out) != 2 or not all(math.isfinite(c) for c in out):
            raise PartError(f"a boundary {data['kind']}'s {key} must be 2 finite numbers")
        return out  # type: ignore[return-value]

    if data["kind"] == "line":
        return Line(pair("start"), pair("end"))
    radius, a0, a1 = num("radius"), num("start_angle"), num("end_angle")
    if not (radius > 0 and a0 < a1 <= a0 + 2 * math.pi + 1e-9):
        raise PartError("a boundary arc needs radius > 0 and start_angle < end_angle")
    return Arc(pair("center"), radius, a0, a1, bool(data.get("convex", True)))


def line_features(vertices: np.ndarray) -> tuple[list[Feature], np.ndarray]:
    """Every polygon edge its own line feature.

    Parameters
    ----------
    vertices : (N, 2) array
        A clean counter-clockwise outline.

    Returns
    -------
    features : list of Line
        Edge k is ``Line(vertices[k], vertices[k + 1], (k, k))``.
    owner : (N,) int array
        ``arange(N)``: each edge is its own feature.

    Examples
    --------
    >>> feats, owner = line_features(np.array([[0.0, 0.0], [50.0, 0.0], [15.0, 35.0]]))
    >>> [(f.start, f.end, f.edges) for f in feats][1], owner.tolist()
    (((50.0, 0.0), (15.0, 35.0), (1, 1)), [0, 1, 2])
    """
    v = np.asarray(vertices, float)
    nxt = np.roll(v, -1, axis=0)
    feats: list[Feature] = [
        Line(tuple(map(float, a)), tuple(map(float, b)), (k, k))
        for k, (a, b) in enumerate(zip(v, nxt, strict=True))
    ]
    return feats, np.arange(len(v))


def _circle(p: np.ndarray, q: np.ndarray, r: np.ndarray):
    """Center and radius of the circle through three points (None when collinear)."""
    b, c = q - p, r - p
    d = 2.0 * (b[0] * c[1] - b[1] * c[0])
    if abs(d) <= 1e-300:
        return None
    bb, cc = b @ b, c @ c
    ux = (c[1] * bb - b[1] * cc) / d
    uy = (b[0] * cc - c[0] * bb) / d
    return p + np.array([ux, uy]), math.hypot(ux, uy)


def _fits(v: np.ndarray, i: int, j: int, turns: np.ndarray, tol: float, extent: float):
    """The circle through vertices i..j (indices mod N) within ``tol``, or None."""
    n = len(v)
    idx = np.arange(i, j + 1) % n
    inner = turns[idx[1:-1]]
    if not len(inner) or not ((inner > 0).all() or (inner < 0).all()):
        return None
    if (np.abs(inner) > MAX_TURN).any():
        return None
    pts = v[idx]
    fit = _circle(pts[0], pts[len(pts) // 2], pts[-1])
    if fit is None or fit[1] > _MAX_RADIUS * extent:
        return None
    center, radius = fit
    dev = np.abs(np.hypot(*(pts - center).T) - radius).max()
    # The chords must hug the circle too: a long straight edge tangent to an arc has
    # its ends near a huge circle, but its middle far from it.
    half = np.hypot(*np.diff(pts, axis=0).T).max() / 2.0
    sagitta = radius - math.sqrt(max(radius * radius - half * half, 0.0))
    return (center, radius) if dev <= tol and sagitta <= CHORD_SLACK * tol else None


def _whole_circle(v: np.ndarray, turns: np.ndarray, tol: float, extent: float):
    """The circle through the whole closed outline within ``tol``, or None."""
    n = len(v)
    if n < 4 or not (turns > 0).all():
        return None
    fit = _circle(v[0], v[n // 3], v[(2 * n) // 3])
    if fit is None or fit[1] > _MAX_RADIUS * extent:
        return None
    center, radius = fit
    dev = np.abs(np.hypot(*(v - center).T) - radius).max()
    half = np.hypot(*(np.roll(v, -1, axis=0) - v).T).max() / 2.0
    sagitta = radius - math.sqrt(max(radius * radius - half * half, 0.0))
    return (center, radius) if dev <= tol and sagitta <= CHORD_SLACK * tol else None


def fit_features(vertices: np.ndarray, tolerance: float) -> tuple[list[Feature], np.ndarray]:
    """Lines and arcs along a counter-clockwise polygon; arcs fitted within ``tolerance``.

    Parameters
    ----------
    vertices : (N, 2) array
        A clean counter-clockwise outline.
    tolerance : float
        Largest distance of a chain's vertices from its fitted circle.

    Returns
    -------
    features : list of Line and Arc
        In boundary order, starting at a corner (or at vertex 0 of a smooth outline).
    owner : (N,) int array
        The feature each polygon edge belongs to.

    Examples
    --------
    A 40-gon inscribed in a circle of radius 10 is one whole-circle arc; a square stays
    four lines:

    >>> t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    >>> feats, owner = fit_features(np.column_stack([np.cos(t), np.sin(t)]) * 10, 0.05)
    >>> len(feats), feats[0].kind, round(feats[0].radius, 9), round(feats[0].span, 6)
    (1, 'arc', 10.0, 6.283185)
    >>> set(owner.tolist())
    {0}
    >>> square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> [f.kind for f in fit_features(square, 0.05)[0]]
    ['line', 'line', 'line', 'line']
    """
    v = np.asarray(vertices, float)
    n = len(v)
    t = np.roll(v, -1, axis=0) - v
    tp = np.roll(t, 1, axis=0)  # the edge arriving at each vertex
    turns = np.arctan2(tp[:, 0] * t[:, 1] - tp[:, 1] * t[:, 0], np.einsum("ij,ij->i", tp, t))
    extent = float(np.ptp(v, axis=0).max()) or 1.0
    corners = np.flatnonzero(np.abs(turns) > MAX_TURN)
    start = int(corners[0]) if len(corners) else 0
    whole = None if len(corners) else _whole_circle(v, turns, tolerance, extent)
    feats: list[Feature] = []
    owner = np.empty(n, int)
    if whole is not None:  # a full circle drawn as a polygon
        center, radius = whole
        a0 = math.atan2(*(v[0] - center)[::-1])
        feats.append(
            Arc(tuple(map(float, center)), float(radius), a0, a0 + 2 * math.pi, True, (0, n - 1))
        )
        owner[:] = 0
        return feats, owner
    i = start
    done = 0
    while done < n:
        # Longest chain from vertex i: grow by doubling, then bisect the last step.
        left = n - done
        best, best_fit = 1, None
        step = 2
        while step <= left:
            fit = _fits(v, i, i + step, turns, tolerance, extent)
            if fit is None:
                break
            best, best_fit = step, fit
            step *= 2
        hi = min(step, left + 1)
        lo = best
        while hi - lo > 1:
            mid = (lo + hi) // 2
            fit = _fits(v, i, i + mid, turns, tolerance, extent) if mid <= left else None
            if fit is None:
                hi = mid
            else:
                lo, best_fit = mid, fit
        count = lo if best_fit is not None else 1
        if count < 3:  # three points always lie on a circle: a real arc needs a fourth
            count, best_fit = 1, None
        edges = (i % n, (i + count - 1) % n)
        for k in range(count):
            owner[(i + k) % n] = len(feats)
        a, b = v[i % n], v[(i + count) % n]
        if best_fit is None:
            feats.append(Line(tuple(map(float, a)), tuple(map(float, b)), edges))
        else:
            center, radius = best_fit
            convex = bool(turns[(i + 1) % n] > 0)
            pa = math.atan2(a[1] - center[1], a[0] - center[0])
            pb = math.atan2(b[1] - center[1], b[0] - center[0])
            lo_a, hi_a = (pa, pb) if convex else (pb, pa)
            hi_a = lo_a + (hi_a - lo_a) % (2 * math.pi)
            c = (float(center[0]), float(center[1]))
            feats.append(Arc(c, float(radius), lo_a, hi_a, convex, edges))
        i += count
        done += count
    return feats, owner
