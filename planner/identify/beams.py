"""Beams fixed in the world, read as a function of the part's pose: exactly at a pose,
and enclosed over a box of poses.

A beam is a start point and a unit direction in the world; its reading is the distance
to the first point of the part at pose ``(x, y, theta)`` (rotated about the centroid,
then translated), ``inf`` when it misses. :class:`BeamModel` reads it exactly by moving
the ray into the part's frame and casting it on the real boundary, arcs included
(:class:`planner.raycast.PolygonCaster`). :class:`BeamEnclosure` bounds the readings
over a box of poses: every pose of the box moves the part at the box's center pose by
at most ``rho`` at any point, so the part lies between the center part eroded and
dilated by ``rho`` and the reading between the ray's hits on those two.

Derivation: docs/theory/identification.md#theory-beam-readings and
docs/theory/identification.md#theory-enclosure

Examples
--------
>>> from planner.planar.part import Part
>>> box = Part([[0.0, 0], [4, 0], [4, 2], [0, 2]])
>>> m = BeamModel(box, [[-10.0, 1.0]], [[1.0, 0.0]])
>>> m.readings(np.array([[0.0, 0, 0], [1.0, 0, 0], [0, 5.0, 0]])).tolist()
[[10.0], [11.0], [inf]]
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import shapely

from planner.raycast.polygon import PolygonCaster, first_hit

__all__ = ["BeamModel", "BeamEnclosure", "beam_candidates", "BIG"]

#: A finite stand-in for ``inf`` where readings are indexed (k-d trees need numbers).
BIG = 1e9
# Chord factor of the buffers (quad_segs 4) and GEOS's offset simplification (1 %).
_QUAD_SEGS = 4
_INFLATE = 1.0 / math.cos(math.pi / (4 * _QUAD_SEGS)) + 0.02


def _part_frame(part, starts, dirs, poses):
    """Rays (B, m, 2) in the part's nominal frame for the part at each pose."""
    poses = np.atleast_2d(np.asarray(poses, float))
    c = np.asarray(part.centroid, float)
    th = poses[:, 2:3]
    co, si = np.cos(th), np.sin(th)
    ux = starts[None, :, 0] - c[0] - poses[:, 0:1]
    uy = starts[None, :, 1] - c[1] - poses[:, 1:2]
    # Rot(-theta) of the start (relative to the moved centroid) and of the direction.
    S = np.stack([co * ux + si * uy + c[0], -si * ux + co * uy + c[1]], axis=-1)
    L = np.stack(
        [
            co * dirs[None, :, 0] + si * dirs[None, :, 1],
            -si * dirs[None, :, 0] + co * dirs[None, :, 1],
        ],
        axis=-1,
    )
    return S, L


class BeamModel:
    """Exact readings of world-fixed beams as a function of the part's pose.

    Parameters
    ----------
    part : Part
    starts, directions : array_like, shape (m, 2)
        The beams in the world (the part's frame at its nominal pose); unit directions.

    Examples
    --------
    A beam across the middle of a 4 x 2 box, and one missing it; the gradient of the
    first in (x, y, theta):

    >>> from planner.planar.part import Part
    >>> box = Part([[0.0, 0], [4, 0], [4, 2], [0, 2]])
    >>> m = BeamModel(box, [[-10.0, 1.0], [-10.0, 9.0]], [[1.0, 0.0], [1.0, 0.0]])
    >>> m.readings(np.zeros(3)).tolist(), len(m)
    ([10.0, inf], 2)
    >>> (np.round(m.jacobian(np.zeros(3))[0], 9) + 0.0).tolist()
    [1.0, 0.0, 0.0]
    """

    #: Pose coordinates (x, y, theta).
    dim = 3

    def __init__(self, part, starts, directions) -> None:
        self.part = part
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self._caster = PolygonCaster(part)

    def __len__(self) -> int:
        return len(self.starts)

    def subset(self, mask) -> BeamModel:
        """The model of the beams selected by a boolean mask or index array."""
        return BeamModel(self.part, self.starts[mask], self.dirs[mask])

    def _cast(self, o):
        o = np.asarray(o, float)
        S, L = _part_frame(self.part, self.starts, self.dirs, o.reshape(-1, 3))
        hits = self._caster.cast(S.reshape(-1, 2), L.reshape(-1, 2))
        B = S.shape[0]
        m = len(self.starts)
        return o, S, L, hits.distance.reshape(B, m), hits.feature.reshape(B, m)

    def readings(self, o) -> np.ndarray:
        """Exact readings at pose(s) ``o``: (m,) for one pose, (B, m) for B; inf: a miss."""
        o, _, _, t, _ = self._cast(o)
        return t[0] if o.ndim == 1 else t

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, theta) at pose(s) ``o``: (m, 3) or (B, m, 3); NaN rows
        for beams that miss.

        A hit on a surface with outward normal N moving by dp changes the reading by
        ``N . dp / (N . l)``; a pose change moves the contact by
        ``dt + dtheta J (p - centroid)``.
        """
        o, S, L, t, f = self._cast(o)
        c = np.asarray(self.part.centroid, float)
        P = S + np.where(np.isfinite(t), t, 0.0)[..., None] * L  # contacts, part frame
        n = np.full(P.shape, np.nan)
        feats = self.part.boundary
        for k, feat in enumerate(feats):
            sel = f == k
            if not sel.any():
                continue
            if feat.kind == "line":
                tang = np.asarray(feat.end, float) - np.asarray(feat.start, float)
                n[sel] = np.array([tang[1], -tang[0]]) / math.hypot(*tang)
            else:
                rel = P[sel] - np.asarray(feat.center, float)
                n[sel] = rel / feat.radius * (1.0 if feat.convex else -1.0)
        # Everything in the part frame: the world is turned by -theta, dot products keep.
        dn = n[..., 0] * L[..., 0] + n[..., 1] * L[..., 1]
        rel = P - c
        turn = n[..., 0] * -rel[..., 1] + n[..., 1] * rel[..., 0]
        th = o.reshape(-1, 3)[:, 2:3]
        co, si = np.cos(th), np.sin(th)
        nwx, nwy = co * n[..., 0] - si * n[..., 1], si * n[..., 0] + co * n[..., 1]
        J = np.stack([nwx / dn, nwy / dn, turn / dn], axis=-1)
        return J[0] if o.ndim == 1 else J

    def weighted_jacobian(self, o) -> np.ndarray:
        """Jacobian in weighted coordinates (x, y, R theta)."""
        J = self.jacobian(o)
        J[..., 2] /= self.part.radius
        return J


def beam_candidates(part, window: float, directions: int = 24, offsets: int = 13):
    """Candidate beams across the window: ``directions`` travel directions around the
    circle, each with ``offsets`` parallel beams spread across the part's reach.

    Every start lies outside the disc the part can reach (centroid within ``window``),
    so a beam never starts inside the part.

    Returns
    -------
    starts, dirs : numpy.ndarray, shape (directions * offsets, 2)

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> s, d = beam_candidates(Part.builtin("rectangle"), 10.0, 8, 5)
    >>> s.shape, bool(np.allclose(np.hypot(*d.T), 1))
    ((40, 2), True)
    """
    c = np.asarray(part.centroid, float)
    reach = float(window) + _reach(part)
    start_radius = reach * 1.1 + 0.05 * part.radius
    a = 2.0 * math.pi * np.arange(directions) / directions
    d = np.column_stack([np.cos(a), np.sin(a)])
    perp = np.column_stack([-d[:, 1], d[:, 0]])
    u = np.linspace(-0.9, 0.9, offsets) * reach
    starts = c + (u[None, :, None] * perp[:, None, :]) - start_radius * d[:, None, :]
    dirs = np.broadcast_to(d[:, None, :], starts.shape)
    return starts.reshape(-1, 2), np.ascontiguousarray(dirs.reshape(-1, 2))


def _reach(part) -> float:
    """Largest distance from the centroid to a point of the real boundary."""
    far = float(np.hypot(*(part.vertices - part.centroid).T).max())
    for f in part.boundary:
        if f.kind == "arc":
            far = max(far, float(np.hypot(*(np.asarray(f.center) - part.centroid))) + f.radius)
    return far


class BeamEnclosure:
    """Intervals holding each beam's reading over boxes of poses (a reading may be inf).

    For a box with center pose ``p0`` and half-widths ``(hx, hy, htheta)``, every pose of
    it moves each point of the part at ``p0`` by at most
    ``rho = |dt| + (R' + |dt|) htheta + extra`` (``|dt| = hypot(hx, hy)``, R' the reach
    of the real boundary, ``extra`` the symmetry deviation and the polygon's distance to
    the real boundary), so the part lies inside the dilation of the part at ``p0`` by rho
    and contains its erosion by rho. A beam's reading lies between its first hits on
    those two (inf: it may miss).

    Parameters
    ----------
    part : Part
    starts, directions : array_like, shape (m, 2)
    extra : float
        Added to every rho (a near-symmetric part's deviation).

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> box = Part([[0.0, 0], [4, 0], [4, 2], [0, 2]])
    >>> enc = BeamEnclosure(box, [[-10.0, 1.0]], [[1.0, 0.0]])
    >>> lo, hi = enc.enclose(np.zeros((1, 3)), np.array([0.1, 0.1, 0.001]))
    >>> bool(lo[0, 0] < 10.0 < hi[0, 0] < 10.3), bool(lo[0, 0] > 9.7)
    (True, True)
    """

    def __init__(self, part, starts, directions, extra: float = 0.0) -> None:
        self.part = part
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        sag = 1e-4 * part.radius if part.has_arcs else 0.0
        outline = part.fine_vertices(sag) if part.has_arcs else part.vertices
        self._poly = shapely.Polygon(outline)
        self.reach = _reach(part)
        self.slack = float(extra) + sag + part.boundary_slack + 1e-9 * part.radius
        self._rings = lru_cache(maxsize=64)(self._rings_at)

    def rho(self, h) -> float:
        """The largest motion of a part point over a box of half-widths ``h``."""
        dt = math.hypot(h[0], h[1])
        return dt + (self.reach + dt) * h[2] + self.slack

    def _rings_at(self, rho: float):
        r = rho * _INFLATE
        dil = self._poly.buffer(r, quad_segs=_QUAD_SEGS)
        ero = self._poly.buffer(-r, quad_segs=_QUAD_SEGS)
        outer = [np.asarray(g.exterior.coords)[:-1] for g in getattr(dil, "geoms", [dil])]
        inner = [
            np.asarray(g.exterior.coords)[:-1]
            for g in getattr(ero, "geoms", [ero])
            if not g.is_empty and g.area > 0
        ]
        return dil, outer, inner

    def enclose(self, centers: np.ndarray, h) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds (K, m) on the readings over the boxes ``centers`` (K, 3)
        of half-widths ``h`` (3,)."""
        centers = np.atleast_2d(np.asarray(centers, float))
        K, m = len(centers), len(self.starts)
        rho = self.rho(h)
        if rho >= 0.5 * self.reach:  # boxes this coarse say nothing
            return np.zeros((K, m)), np.full((K, m), np.inf)
        dil, outer, inner = self._rings(round(rho, 15))
        S, L = _part_frame(self.part, self.starts, self.dirs, centers)
        S, L = S.reshape(-1, 2), L.reshape(-1, 2)
        lo = np.full(len(S), np.inf)
        for ring in outer:
            lo = np.minimum(lo, first_hit(ring, S, L)[0])
        c = np.asarray(self.part.centroid, float)
        near = np.hypot(*(S - c).T) <= self.reach + 2.0 * rho * _INFLATE
        if near.any():  # a start inside the dilation: the reading may be anything >= 0
            inside = shapely.contains_xy(dil, S[near, 0], S[near, 1])
            lo[np.flatnonzero(near)[inside]] = 0.0
        hi = np.full(len(S), np.inf)
        for ring in inner:
            hi = np.minimum(hi, first_hit(ring, S, L)[0])
        return lo.reshape(K, m), hi.reshape(K, m)
