"""Exact 2-D ray casting: a polygon's edges, or a planar part's segments and arcs at a pose.

Both solve the ray against each segment by Cramer's rule (one vectorized block of rays
by segments) and against each arc as its circle restricted to its angles; the first hit
is the smallest distance, the lowest index winning a tie. :func:`first_hit` casts
against a bare vertex array (a ray starting on an edge reads 0);
:class:`PolygonCaster` against the boundary features of a
:class:`planner.planar.part.Part` moved rigidly to a pose (a ray starting on a feature
reads what lies beyond it).

Examples
--------
>>> import numpy as np
>>> square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
>>> t, edge = first_hit(square, np.array([[1.0, 5.0]]), np.array([[0.0, -1.0]]))
>>> float(t[0]), int(edge[0])
(3.0, 2)
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from planner.errors import PartError, PlanError
from planner.raycast.base import RayHits, as_rays

__all__ = ["first_hit", "PolygonCaster"]

#: Rays per vectorized block (memory is CHUNK x segments).
CHUNK = 4096


def _finite_rows(a: object, what: str) -> np.ndarray:
    """A finite float (k, 2) array: NaN or inf would only surface as numpy warnings later."""
    try:
        arr = np.atleast_2d(np.asarray(a, float))
    except (TypeError, ValueError):
        raise PlanError(f"{what} must be numbers in a k x 2 array") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise PlanError(f"{what} must be a k x 2 array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise PlanError(f"{what} must be finite")
    return arr


def _segment_distances(S, L, a, e, from_zero: bool) -> np.ndarray:
    """(k, m) distances from rays ``S + t L`` to segments ``a + u e`` (inf for a miss).

    ``from_zero`` counts a hit at t = 0 (a ray starting on the segment).
    """
    # Solve s + t d = a + u e for (t, u) by Cramer's rule.
    denom = L[:, None, 0] * e[None, :, 1] - L[:, None, 1] * e[None, :, 0]
    w = a[None] - S[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / denom
        u = (w[..., 0] * L[:, None, 1] - w[..., 1] * L[:, None, 0]) / denom
    ahead = t >= 0 if from_zero else t > 0
    return np.where((denom != 0) & ahead & (u >= 0) & (u <= 1), t, np.inf)


def first_hit(
    vertices: np.ndarray, starts: np.ndarray, directions: np.ndarray, chunk: int = CHUNK
) -> tuple[np.ndarray, np.ndarray]:
    """Distance along each ray to the first polygon edge it meets, and that edge.

    Parameters
    ----------
    vertices : (N, 2) array
        Polygon vertices; edge i joins vertex i to i + 1.
    starts, directions : (k, 2) arrays
        Ray origins and unit directions.
    chunk : int
        Rays per vectorized block (memory is chunk x N).

    Returns
    -------
    t : (k,) array
        Distance to the first hit, ``inf`` where the ray misses.
    edge : (k,) int array
        Index of the edge hit, -1 where it misses.

    Raises
    ------
    PartError
        Vertices that are not a finite (N, 2) array with N >= 2.
    PlanError
        Rays that are not finite (k, 2) arrays of equal length, or chunk below 1.

    Examples
    --------
    >>> square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    >>> t, edge = first_hit(square, np.array([[1.0, 5.0]]), np.array([[0.0, -1.0]]))
    >>> float(t[0]), int(edge[0])
    (3.0, 2)
    """
    try:
        v = _finite_rows(vertices, "vertices")
    except PlanError as exc:
        raise PartError(str(exc)) from None
    if len(v) < 2:
        raise PartError(f"vertices must have at least 2 rows, got {len(v)}")
    e = np.roll(v, -1, axis=0) - v
    starts = _finite_rows(starts, "ray starts")
    dirs = _finite_rows(directions, "ray directions")
    if len(starts) != len(dirs):
        raise PlanError(f"{len(starts)} ray starts but {len(dirs)} directions")
    if not isinstance(chunk, numbers.Integral) or chunk < 1:
        raise PlanError(f"chunk must be a positive integer, got {chunk!r}")
    t_out = np.full(len(starts), np.inf)
    e_out = np.full(len(starts), -1, int)
    for lo in range(0, len(starts), chunk):
        sl = slice(lo, lo + chunk)
        h = RayHits.nearest(_segment_distances(starts[sl], dirs[sl], v, e, True))
        t_out[sl], e_out[sl] = h.distance, h.feature
    return t_out, e_out


class PolygonCaster:
    """Exact first hits on a planar part's boundary features at a pose.

    Every feature of :attr:`planner.planar.part.Part.boundary` is moved rigidly
    (rotation by theta about the centroid, then translation): a line feature is cast
    against as its segment, an arc as its circle restricted to its angles.

    Parameters
    ----------
    part : Part
    pose : sequence of 3 floats
        The displacement ``(x, y, theta)`` from nominal, theta in radians.

    Examples
    --------
    A half disc of radius 10 (an arc and its diameter) read from above and from below,
    then moved up by 0.5: the arc's reading shrinks by 0.5, the diameter's grows by 0.5:

    >>> from planner.planar.part import Part
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> [f.kind for f in half_disc.boundary]
    ['arc', 'line']
    >>> hits = PolygonCaster(half_disc, [0.0, 0.5, 0.0]).cast(
    ...     [[0.0, 20.0], [6.0, -5.0]], [[0.0, -1.0], [0.0, 1.0]])
    >>> np.round(hits.distance, 9).tolist(), hits.feature.tolist()
    ([9.5, 5.5], [0, 1])
    """

    def __init__(self, part, pose=(0.0, 0.0, 0.0)) -> None:
        x, y, th = (float(v) for v in pose)
        c, s = math.cos(th), math.sin(th)
        rot = np.array([[c, -s], [s, c]])
        cen = np.asarray(part.centroid, float)
        shift = np.array([x, y])

        def move(p):
            return (np.asarray(p, float) - cen) @ rot.T + cen + shift

        features = list(part.boundary)
        lines = [k for k, f in enumerate(features) if f.kind == "line"]
        ends = [(move(features[k].start), move(features[k].end)) for k in lines]
        self._lines = np.array(lines, int)
        self._a = np.array([a for a, _ in ends], float).reshape(-1, 2)
        self._e = np.array([b - a for a, b in ends], float).reshape(-1, 2)
        #: Arcs as (feature index, moved center, the feature): its angles are the part's.
        self._arcs = [(k, move(f.center), f) for k, f in enumerate(features) if f.kind != "line"]
        self._theta = th
        self._count = len(features)

    def _arc_distances(self, S, L, center, arc) -> np.ndarray:
        rel = S - center
        bq = np.einsum("ij,ij->i", rel, L)
        disc = bq * bq - (np.einsum("ij,ij->i", rel, rel) - arc.radius**2)
        with np.errstate(invalid="ignore"):
            root = np.sqrt(np.where(disc >= 0, disc, np.nan))
        t = np.full(len(S), np.inf)
        for sign in (1.0, -1.0):  # the far root first, so the near one wins
            tr = -bq + sign * root
            p = rel + tr[:, None] * L
            on = arc.contains_angle(np.arctan2(p[:, 1], p[:, 0]) - self._theta)
            with np.errstate(invalid="ignore"):
                t = np.where((disc >= 0) & (tr > 0) & on, np.minimum(t, tr), t)
        return t

    def cast(self, origins, directions, reach=None) -> RayHits:
        """First hit of each ray (origins and unit directions (n, 2)) on the boundary.

        Returns
        -------
        RayHits
            Distances (``inf`` for a miss or past ``reach``) and the boundary feature
            hit (its index in ``part.boundary``, -1 for a miss).

        Examples
        --------
        >>> from planner.planar.part import Part
        >>> box = PolygonCaster(Part([[0.0, 0], [4, 0], [4, 2], [0, 2]]), [1.0, 0.0, 0.0])
        >>> hits = box.cast([[-5.0, 1.0], [-5.0, 3.0]], [[1.0, 0.0], [1.0, 0.0]])
        >>> hits.distance.tolist(), hits.feature.tolist()
        ([6.0, inf], [3, -1])
        >>> box.cast([[-5.0, 1.0]], [[1.0, 0.0]], reach=3.0).hit.tolist()  # 6 away: too far
        [False]
        """
        S, L = as_rays(origins, directions)
        t_out = np.full(len(S), np.inf)
        f_out = np.full(len(S), -1)
        for lo in range(0, len(S), CHUNK):
            s, d = S[lo : lo + CHUNK], L[lo : lo + CHUNK]
            T = np.full((len(s), self._count), np.inf)
            if len(self._lines):
                T[:, self._lines] = _segment_distances(s, d, self._a, self._e, False)
            for k, center, arc in self._arcs:
                T[:, k] = self._arc_distances(s, d, center, arc)
            if self._count:
                h = RayHits.nearest(T)
                t_out[lo : lo + CHUNK], f_out[lo : lo + CHUNK] = h.distance, h.feature
        return RayHits(t_out, f_out).within(reach)
