"""The order of a planar part's rotational symmetry about its centroid.

A part of symmetry n looks the same turned by 2 pi / n about its centroid, so no
readings can tell those poses apart: a global plan reports poses modulo 2 pi / n. The
order is the largest n (dividing the number of boundary features, since rotations map
features onto features) whose turn moves the real boundary, arcs included, onto itself
within a tolerance far below eps; the Hausdorff distance it leaves is returned too, and
the proof widens every reading enclosure by it (a near-symmetric part's turned copy lies
within that distance of the part).

Derivation: docs/theory/identification.md#theory-symmetry

Examples
--------
>>> from planner.planar.part import Part
>>> [symmetry_order(Part.builtin(n))[0] for n in ("rectangle", "gear:12", "l-bracket")]
[2, 12, 1]
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["symmetry_order", "turned_deviation", "DEFAULT_SYMMETRY_TOLERANCE"]

#: Default tolerance of the symmetry, as a fraction of the part radius.
DEFAULT_SYMMETRY_TOLERANCE = 1e-7


def _turn(points: np.ndarray, center: np.ndarray, turn: float) -> np.ndarray:
    co, si = math.cos(turn), math.sin(turn)
    return (np.asarray(points, float) - center) @ np.array([[co, -si], [si, co]]).T + center


def turned_deviation(part, turn: float) -> float:
    """An upper bound on the Hausdorff distance between the boundary and its copy turned
    by ``turn`` radians about the centroid, when the turn maps the outline's vertices
    onto its vertices in order (shifted cyclically); ``inf`` when it maps an arc onto a
    line. A turn that is no symmetry gets a large value (the vertices' mismatch).

    A turn preserves the cyclic order, so if turned vertex i lands within d of vertex
    i + k for every i, every turned edge lies within d of edge i + k (the distance to a
    segment is convex along a segment) and the polygons are within d. Arcs add their
    centers' and radii's differences, and the polygon's distance to the exact boundary
    (:attr:`planner.planar.part.Part.boundary_slack`) on both sides.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> rect = Part.builtin("rectangle")
    >>> turned_deviation(rect, math.pi) < 1e-12, turned_deviation(rect, math.pi / 2) > 5
    (True, True)
    """
    v = part.vertices
    c = np.asarray(part.centroid, float)
    moved = _turn(v, c, turn)
    n = len(v)
    # The shift k: the vertex nearest where vertex 0 went.
    k = int(np.argmin(np.hypot(*(v - moved[0]).T)))
    dev = float(np.hypot(*(moved - np.roll(v, -k, axis=0)).T).max())
    owner = part.edge_feature
    feats = part.boundary
    for e in range(n):
        f, g = feats[owner[e]], feats[owner[(e + k) % n]]
        if f.kind != g.kind:
            return math.inf
        if f.kind == "arc":
            dc = float(np.hypot(*(_turn([f.center], c, turn)[0] - np.asarray(g.center))))
            dev = max(dev, dc + abs(f.radius - g.radius))
    return dev + 2.0 * part.boundary_slack


def symmetry_order(part, tolerance: float | None = None, most: int = 360) -> tuple[int, float]:
    """The order n of the part's rotational symmetry and the deviation it leaves.

    Parameters
    ----------
    part : Part
    tolerance : float, optional
        Largest Hausdorff distance (part units) between the boundary and its turned copy
        for the turn to count; default :data:`DEFAULT_SYMMETRY_TOLERANCE` times R.
    most : int
        Largest order tried (a circle would have any).

    Returns
    -------
    n : int
        The largest order whose turn 2 pi / n passes (1: none).
    deviation : float
        The bound of :func:`turned_deviation` at that turn (0.0 for n = 1).

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> v = Part.builtin("rectangle").vertices.copy()
    >>> n, dev = symmetry_order(Part(v))
    >>> n, dev < 1e-12
    (2, True)
    >>> v[0] += [1e-3, 0.0]  # one corner moved by 1 um: no longer symmetric at 1e-7 R
    >>> symmetry_order(Part(v))[0], symmetry_order(Part(v), tolerance=0.01)[0]
    (1, 2)
    """
    tol = tolerance if tolerance is not None else DEFAULT_SYMMETRY_TOLERANCE * part.radius
    # A turn maps vertices onto vertices and features onto features: n divides both.
    counts = math.gcd(len(part.boundary), part.n_edges)
    for n in range(min(most, counts), 1, -1):
        if counts % n:
            continue
        dev = turned_deviation(part, 2.0 * math.pi / n)
        if dev <= tol:
            return n, dev
    return 1, 0.0
