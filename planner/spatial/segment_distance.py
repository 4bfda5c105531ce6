"""Exact distances between segments and triangles in space, vectorized over pairs.

The distance between a segment and a triangle that do not meet is attained at a
segment end or on a triangle edge (both sets are convex, and the closest pair can be
slid to the boundary of one of them), so it is the smallest of two point-triangle and
three segment-segment distances; it is zero when the segment crosses the triangle.

Examples
--------
>>> import numpy as np
>>> tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], float)
>>> seg = np.array([[[0.2, 0.2, 1.0], [0.2, 0.2, 3.0]]])
>>> segment_triangle_distance(seg, tri).round(12).tolist()
[1.0]
>>> seg_through = np.array([[[0.2, 0.2, -1.0], [0.2, 0.2, 3.0]]])
>>> segment_triangle_distance(seg_through, tri).tolist()
[0.0]
"""

from __future__ import annotations

import numpy as np
from trimesh.triangles import closest_point

__all__ = ["segment_triangle_distance", "segment_segment_distance"]

_TINY = 1e-300


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def segment_segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distances between segments ``[p0, p1]`` and ``[q0, q1]`` (arrays of shape (n, 3)).

    Ericson's clamped closest-point method (Real-Time Collision Detection, 5.1.9),
    with zero-length segments handled as points.

    Examples
    --------
    >>> a0, a1 = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]])
    >>> segment_segment_distance(a0, a1, a0 + [0, 1, 0], a1 + [0, 1, 0]).tolist()
    [1.0]
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-14 * a * e, np.clip((b * f - c * e) / denom, 0, 1), 0.0)
        s = np.where(a > _TINY, s, 0.0)
        t = np.where(e > _TINY, (b * s + f) / e, 0.0)
        # t outside [0, 1]: clamp it and recompute s for the clamped t.
        t_lo, t_hi = t < 0, t > 1
        s = np.where(t_lo & (a > _TINY), np.clip(-c / a, 0, 1), s)
        s = np.where(t_hi & (a > _TINY), np.clip((b - c) / a, 0, 1), s)
    t = np.clip(t, 0, 1)
    return np.linalg.norm((p0 + s[:, None] * d1) - (q0 + t[:, None] * d2), axis=1)


def _crosses(p0, p1, tri) -> np.ndarray:
    """True where the segment meets the triangle's interior (Moller-Trumbore)."""
    d = p1 - p0
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    pv = np.cross(d, e2)
    det = _dot(e1, pv)
    ok = np.abs(det) > 1e-14 * np.linalg.norm(d, axis=1) * np.linalg.norm(e1, axis=1) * (
        np.linalg.norm(e2, axis=1)
    )
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = p0 - tri[:, 0]
    u = _dot(tv, pv) * inv
    qv = np.cross(tv, e1)
    v = _dot(d, qv) * inv
    t = _dot(e2, qv) * inv
    return ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)


def segment_triangle_distance(segments: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Distances between segments, shape (n, 2, 3), and triangles, shape (n, 3, 3).

    Examples
    --------
    >>> tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], float)
    >>> seg = np.array([[[0.2, 0.2, 1.0], [0.2, 0.2, 3.0]]])
    >>> segment_triangle_distance(seg, tri).round(12).tolist()
    [1.0]
    """
    seg = np.asarray(segments, float)
    tri = np.asarray(triangles, float)
    if not len(seg):
        return np.zeros(0)
    p0, p1 = seg[:, 0], seg[:, 1]
    best = np.minimum(
        np.linalg.norm(closest_point(tri, p0) - p0, axis=1),
        np.linalg.norm(closest_point(tri, p1) - p1, axis=1),
    )
    for i, j in ((0, 1), (1, 2), (2, 0)):
        best = np.minimum(best, segment_segment_distance(p0, p1, tri[:, i], tri[:, j]))
    return np.where(_crosses(p0, p1, tri), 0.0, best)
