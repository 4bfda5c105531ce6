"""The exact reading model of spatial probes on a mesh: readings as a function of pose.

A displacement ``o = (x, y, z, rx, ry, rz)`` rotates the part by the rotation vector r
about its volume centroid c, then translates it by t
(:meth:`planner.spatial.mesh.Mesh.transformed`).
A probe's reading is the distance from its start s along its unit direction l to the
first hit of the ray with the displaced mesh. It is computed exactly, without moving
the mesh: the ray is moved into the part's frame by the inverse pose,
``s' = Q^T (s - c - t) + c``, ``l' = Q^T l`` (distances are preserved), and intersected
with the nominal triangles (Moller-Trumbore, vectorized over poses, probes and
triangles).

Candidate triangles
-------------------
Each probe keeps the triangles its ray can reach for every pose of a generous ball
``|t| <= T``, ``|r| <= Theta``, found once. A hit point ``X' = Q^T (X - c - t) + c`` of the
moved ray is a mesh point, so ``|X - c - t| <= R`` and the nominal ray point X lies within
``R + T`` of c; then ``|X' - X| <= Theta |X - c| + T <= Theta (R + T) + T = delta``. A
triangle whose bounding sphere (centre m, radius rho) is farther than ``rho + delta`` from
the nominal half-line is never hit, so the candidates give the exact first hit. Poses
outside the ball are intersected with the whole mesh (also vectorized, in chunks).

Jacobian
--------
With the hit triangle's plane ``n . x = n . a`` in the part frame, its displaced normal
``n' = Q n`` and ``D = n' . l``, the reading at a fixed triangle is
``h = (n . (a - c) + n' . (c + t - s)) / D``. So ``dh/dt = n' / D``; a world-frame
rotation increment omega turns n' by ``omega x n'`` and gives
``dh/domega = ((p - c - t) x n') / D`` with p the hit point. The rotation-vector chart has
``Q(r + dr) = exp([J_l(r) dr]x) Q(r)`` with the left Jacobian of SO(3)
``J_l(r) = I + (1 - cos th) / th^2 [r]x + (th - sin th) / th^3 [r]x^2``, so
``dh/dr = J_l(r)^T dh/domega``. At the nominal pose this is the plan's gradient
``(n, (p x n) / R) / (n . l)`` in weighted coordinates ``(x, y, z, R r)``. On an edge
shared by two triangles (equal ray parameters) the one first in the probe's candidate
order wins, the same way at every pose.

Speed
-----
Each probe's candidates are sorted by their nearest corner along the ray, ``key_j``; a
hit on triangle j at a pose moving the ray's points by at most delta (the pose's own
bound) has ``lambda >= key_j - delta``. Rays scan their candidates in blocks of doubling
width and stop as soon as no later candidate can come first, typically after a few
dozen triangles whatever the mesh's size.

Every batched formula is elementwise or a sum over an axis of length 3, so a pose's
readings do not depend on the batch it is in.

Examples
--------
>>> import numpy as np
>>> from planner.spatial.mesh import Mesh
>>> tet = Mesh.builtin("tetrahedron")
>>> c = tet.centroid
>>> m = MeshReadingModel(tet, [c + [0, 0, -50.0]], [[0, 0, 1.0]])
>>> len(m), m.dim
(1, 6)
>>> h0 = m.readings(np.zeros(6))
>>> h1 = m.readings(np.array([[0, 0, 0.5, 0, 0, 0]]))  # lift the part by 0.5
>>> round(float(h1[0, 0] - h0[0]), 12)
0.5
"""

from __future__ import annotations

import math

import numpy as np

from planner.spatial.mesh import Mesh
from planner.spatial.segment_distance import segment_triangle_distance
from planner.spatial.so3 import _apply, _apply_t, _cross, _dot, left_jacobians, rotation_matrices

__all__ = ["MeshReadingModel", "rotation_matrices", "left_jacobians", "REACH", "CHUNK"]

#: The candidate ball is this many times the sigma-ball's translation and rotation bounds.
REACH = 2.0
#: Elements (poses x probes x triangles) per vectorized block: keeps temporaries in cache.
CHUNK = 1 << 17
# Barycentric slack: a ray through a shared edge meets at least one of its triangles
# despite rounding (the reading of the extended plane differs by this much at most).
_BARY_TOL = 1e-12
# Candidates scanned first per ray (then blocks of doubling width, while they can win).
_FIRST_BLOCK = 16


class MeshReadingModel:
    """Exact readings of spatial probes on a mesh, as a function of pose displacement.

    Parameters
    ----------
    mesh : Mesh
    starts, directions : array_like, shape (k, 3)
        Probe starts and unit travel directions (normalized here), in the user's frame.
    sigma : float, optional
        Radius of the pose ball the candidate triangles are found for (REACH times its
        bounds). Default: 1% of R. Poses outside still read exactly, from every triangle.
    norm : {"1", "2", "inf"}
        Norm of that ball.

    Attributes
    ----------
    part : Mesh
    starts, dirs : numpy.ndarray, shape (k, 3)
    dim : int
        6: the pose coordinates (x, y, z, rx, ry, rz).

    Examples
    --------
    A ray up the z axis, 1 off the centroid, meets the tetrahedron's base (normal
    ``n = -z``); its weighted gradient is ``(n, (p - c) x n / R) / (n . l)``:

    >>> from planner.spatial.mesh import Mesh
    >>> tet = Mesh.builtin("tetrahedron")
    >>> m = MeshReadingModel(tet, [tet.centroid + [1.0, 0, -50]], [[0, 0, 1.0]])
    >>> m.readings(np.zeros(6)).round(12).tolist()
    [45.0]
    >>> g = m.weighted_jacobian(np.zeros(6))[0]
    >>> np.round(g[:3], 12).tolist(), np.round(g[3:] * tet.radius, 12).tolist()
    ([0.0, 0.0, 1.0], [0.0, -1.0, 0.0])
    >>> h = m.readings(np.array([[0, 0, 0, 0, 1e-6, 0]]))[0, 0]  # a finite difference
    >>> round(float(h - 45.0) / 1e-6, 4)
    -1.0
    """

    dim = 6

    def __init__(self, mesh: Mesh, starts, directions, sigma: float | None = None, norm="2"):
        self.part = mesh
        self.starts = np.asarray(starts, float).reshape(-1, 3).copy()
        d = np.asarray(directions, float).reshape(-1, 3)
        if len(d) != len(self.starts):
            raise ValueError(f"{len(self.starts)} probe starts but {len(d)} directions")
        lengths = np.sqrt(_dot(d, d))
        if not (np.isfinite(self.starts).all() and np.isfinite(d).all() and (lengths > 0).all()):
            raise ValueError("probe starts and directions must be finite, directions nonzero")
        self.dirs = d / lengths[:, None]
        R = mesh.radius
        s = 0.01 * R if sigma is None else float(sigma)
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"sigma must be positive and finite, got {sigma}")
        scale = math.sqrt(3.0) if str(norm) == "inf" else 1.0
        self.reach_t = REACH * scale * s
        self.reach_r = REACH * scale * s / R
        self._tri = mesh.triangles
        self._a = self._tri[:, 0]
        self._e1, self._e2 = self._tri[:, 1] - self._a, self._tri[:, 2] - self._a
        self._normals = mesh.face_normals
        self._ok = ~mesh.degenerate
        self._cache: dict = {}
        self._cand = self._find_candidates()

    @classmethod
    def of(cls, strategy) -> MeshReadingModel:
        """The model of a :class:`planner.spatial.strategy.SpatialStrategy`'s probes (a plan
        on exact faces gives its own: ``BrepStrategy.exact_model``, :mod:`planner.brep`)."""
        own = getattr(strategy, "exact_model", None)
        if own is not None and cls is MeshReadingModel:
            return own()
        P = strategy.probes
        return cls(
            strategy.part,
            [p.start for p in P],
            [p.direction for p in P],
            sigma=strategy.sigma,
            norm=strategy.norm,
        )

    def __len__(self) -> int:
        return len(self.starts)

    def subset(self, mask) -> MeshReadingModel:
        """The model of the probes selected by a boolean mask or index array."""
        out = object.__new__(MeshReadingModel)
        out.__dict__.update(self.__dict__)
        out.starts, out.dirs = self.starts[mask], self.dirs[mask]
        out._cache = {}
        cand, keys = self._cand[0][mask], self._cand[1][mask]
        # Drop padding columns no remaining probe needs.
        width = max(1, int((cand >= 0).sum(axis=1).max(initial=0)))
        out._cand = (cand[:, :width], keys[:, :width])
        out._dist = self._dist[mask][:, :width]
        return out

    @property
    def candidates(self) -> np.ndarray:
        """Per probe, the triangles its ray can reach over the ball, (k, C), -1 padded."""
        return self._cand[0]

    # -- candidates --------------------------------------------------------------------
    def _order(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per probe, every triangle by its nearest point along the ray: order, keys, gaps.

        The key of triangle j is ``min_v (v - s) . l`` over its corners: a hit on it at a
        pose moving the ray's points by at most delta has ``lambda >= key_j - delta``,
        whatever delta, so one order serves every pose. The gap is the distance from its
        bounding sphere to the ray (a lower bound on the triangle's distance).
        """
        if "order" not in self._cache:
            tri = self._tri
            m = tri.mean(axis=1)
            d = tri - m[:, None]
            rho = np.sqrt(_dot(d, d)).max(axis=1)
            v = m[None] - self.starts[:, None]  # (k, F, 3)
            along = _dot(v, self.dirs[:, None])
            off = v - np.maximum(along, 0.0)[..., None] * self.dirs[:, None]
            gap = np.sqrt(_dot(off, off)) - rho
            corner = [
                _dot(tri[None, :, q] - self.starts[:, None], self.dirs[:, None]) for q in range(3)
            ]
            key = np.minimum(np.minimum(corner[0], corner[1]), corner[2])
            key = np.where(self._ok, key, np.inf)  # slivers are never hit
            order = np.argsort(key, axis=1, kind="stable")
            take = np.take_along_axis
            self._cache["order"] = (order, take(key, order, 1), take(gap, order, 1))
        return self._cache["order"]

    def _find_candidates(self) -> tuple[np.ndarray, np.ndarray]:
        """Per probe, the triangles reachable over the ball, in key order: (k, C) indices
        padded with -1 and their keys padded with inf.

        A triangle is kept when its exact distance to the nominal ray's segment that
        can meet the part (points within ``R + T`` of the centroid) is at most delta;
        bounding spheres prune the pairs first.
        """
        R = self.part.radius
        T = self.reach_t
        delta = self.reach_r * (R + T) + T
        order, key, gap = self._order()
        near = (gap <= delta + 1e-9 * R) & np.isfinite(key)
        probe, col = np.nonzero(near)
        dist = np.full(near.shape, np.inf)
        if probe.size:
            far = _dot(self.part.centroid - self.starts, self.dirs) + R + T
            ends = self.starts + np.maximum(far, 0.0)[:, None] * self.dirs
            seg = np.stack([self.starts[probe], ends[probe]], axis=1)
            dist[probe, col] = segment_triangle_distance(seg, self._tri[order[probe, col]])
            near[probe, col] = dist[probe, col] <= delta * (1 + 1e-9) + 1e-9 * R
        width = max(1, int(near.sum(axis=1).max(initial=0)))
        # A stable sort of "not near" keeps the near ones first, still in key order.
        pick = np.argsort(~near, axis=1, kind="stable")[:, :width]
        keep = np.take_along_axis(near, pick, 1)
        cand = np.where(keep, np.take_along_axis(order, pick, 1), -1)
        keys = np.where(keep, np.take_along_axis(key, pick, 1), np.inf)
        # Each candidate's distance to the nominal ray's segment: a pose moving the ray's
        # points by at most delta' can only hit the candidates within delta' (_near_hits).
        self._dist = np.where(keep, np.take_along_axis(dist, pick, 1), np.inf)
        return cand, keys

    # -- intersection ------------------------------------------------------------------
    def _moved_rays(self, o: np.ndarray):
        """Rays in the part's frame at poses o (B, 6): starts, directions (B, k, 3), and Q."""
        Q = rotation_matrices(o[:, 3:])
        c = self.part.centroid
        u = self.starts[None] - (c + o[:, None, :3])
        return _apply_t(Q, u) + c, _apply_t(Q, np.broadcast_to(self.dirs, u.shape)), Q

    def _intersect(self, s: np.ndarray, ld: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """Moller-Trumbore: ray parameters (P, w) (inf for a miss) of rays (P, 3) against
        faces (P, w) (-1: padding)."""
        f = np.maximum(faces, 0)
        a, e1, e2 = self._a[f], self._e1[f], self._e2[f]
        s, ld = s[:, None], ld[:, None]
        p = _cross(ld, e2)
        det = _dot(e1, p)
        good = (faces >= 0) & self._ok[f] & (det != 0)
        inv = 1.0 / np.where(good, det, 1.0)
        tv = s - a
        u = _dot(tv, p) * inv
        q = _cross(tv, e1)
        v = _dot(ld, q) * inv
        t = _dot(e2, q) * inv
        hit = good & (u >= -_BARY_TOL) & (v >= -_BARY_TOL) & (u + v <= 1 + _BARY_TOL) & (t > 0)
        return np.where(hit, t, np.inf)

    def _scan(self, s, ld, probe, delta, cand, keys, t_out, f_out) -> None:
        """First hits of rays (P, 3) of the given probes over their candidate lists.

        Candidates come in blocks of doubling width, in key order; a ray stops once its
        best hit is no farther than the next block's lower bound ``key - delta``. What a
        ray scans depends on that ray alone, so results do not depend on the batch.
        """
        C = cand.shape[1]
        active = np.arange(len(s))
        lo, width = 0, _FIRST_BLOCK
        while active.size and lo < C:
            hi = min(lo + width, C)
            step = max(1, CHUNK // (hi - lo))
            for c0 in range(0, active.size, step):
                r = active[c0 : c0 + step]
                faces = cand[probe[r], lo:hi]
                t = self._intersect(s[r], ld[r], faces)
                j = np.argmin(t, axis=1)
                tb = t[np.arange(r.size), j]
                better = tb < t_out[r]
                t_out[r[better]] = tb[better]
                f_out[r[better]] = faces[better, j[better]]
            if hi == C:
                break
            bound = keys[probe[active], hi] - delta[active]
            active = active[t_out[active] > bound]
            lo, width = hi, 2 * width

    def _warm_columns(self) -> tuple[np.ndarray, np.ndarray]:
        """Per probe, the candidate column its ray hits at the nominal pose (-1: a miss)
        and that reading (inf)."""
        if "warm" not in self._cache:
            k = len(self)
            t = np.full(k, np.inf)
            f = np.full(k, -1, np.int64)
            cand, keys = self._cand
            self._scan(self.starts, self.dirs, np.arange(k), np.zeros(k), cand, keys, t, f)
            hit = f >= 0
            col = np.full(k, -1, np.int64)
            col[hit] = np.argmax(cand[hit] == f[hit, None], axis=1)
            self._cache["warm"] = col, t
        return self._cache["warm"]

    def _near_hits(self, s, ld, probe, delta) -> tuple[np.ndarray, np.ndarray]:
        """First hits (ray parameters, faces) of rays (P, 3) at poses of the candidate ball,
        each moving its ray's points by at most ``delta`` (P,).

        The same hits as :meth:`_scan` over the whole candidate list (the first candidate
        in key order at the least ray parameter), from a few triangles per ray. A hit on
        candidate j has ``lambda >= key_j - delta``, and its nominal ray point lies within
        delta of the hit point, so within delta of the triangle: given an upper bound t0
        on the ray's reading, the candidates with ``key_j - delta <= t0`` (a prefix in key
        order) and a distance to the nominal ray's segment of at most delta are all that
        can win. t0 is the ray's parameter on the triangle it hits at the nominal pose (a
        warm start); where that misses (a neighbouring triangle of a curved face), the
        nominal reading plus 4 delta is a guess, proven when the best hit found is no
        farther, and otherwise the ray is cut with every candidate near enough.
        Every ray parameter is computed by the same elementwise formula as in the scan.
        """
        cand = self._cand[0]
        warm, h0 = self._warm_columns()
        n = len(s)
        t0 = np.full(n, np.inf)
        w = warm[probe]
        has = np.flatnonzero(w >= 0)
        if has.size:
            t0[has] = self._intersect(s[has], ld[has], cand[probe[has], w[has], None])[:, 0]
        warmed = np.isfinite(t0)
        limit = np.where(warmed, t0, h0[probe] + 4.0 * delta)
        t_out, f_out = self._best_below(s, ld, probe, delta, limit, np.where(warmed, w, -1))
        again = np.flatnonzero(~warmed & ~(t_out <= limit))
        if again.size:
            inf = np.full(again.size, np.inf)
            none = np.full(again.size, -1)
            t_out[again], f_out[again] = self._best_below(
                s[again], ld[again], probe[again], delta[again], inf, none
            )
        return t_out, f_out

    def _best_below(self, s, ld, probe, delta, limit, forced):
        """Per ray, the first hit among the candidates within delta of it whose key is at
        most ``limit + delta`` (and the column ``forced``, -1: none): (t, face)."""
        cand, keys = self._cand
        R = self.part.radius
        n = len(s)
        reach = delta * (1 + 1e-9) + 1e-9 * R
        # Per ray, the prefix of candidates that can come no later than the limit (keys
        # ascend along each probe's row): one search per probe.
        ends = np.zeros(n, np.int64)
        by_probe = np.argsort(probe, kind="stable")
        cuts = np.searchsorted(probe[by_probe], np.arange(len(self) + 1))
        for p in np.flatnonzero(np.diff(cuts)):
            r = by_probe[cuts[p] : cuts[p + 1]]
            ends[r] = np.searchsorted(keys[p], limit[r] + delta[r], side="right")
        width = max(int(ends.max(initial=0)), int(forced.max(initial=-1)) + 1)
        t_out = np.full(n, np.inf)
        f_out = np.full(n, -1, np.int64)
        if width == 0:
            return t_out, f_out
        ok = (np.arange(width) < ends[:, None]) & (self._dist[probe, :width] <= reach[:, None])
        # The warm start's own hit, whatever rounding did to its key.
        ok[forced >= 0, forced[forced >= 0]] = True
        idx = np.flatnonzero(ok)  # ray-major, columns ascending within a ray
        ray = idx // width
        col = idx - ray * width
        face = cand[probe[ray], col]
        t = self._intersect(s[ray], ld[ray], face[:, None])[:, 0]
        # Per ray, the least parameter, ties to the first column in key order.
        first = np.r_[0, np.flatnonzero(ray[1:] != ray[:-1]) + 1]
        least = np.minimum.reduceat(t, first) if t.size else t
        at = np.flatnonzero((t == np.repeat(least, np.diff(np.r_[first, t.size]))) & np.isfinite(t))
        at = at[np.r_[True, ray[at[1:]] != ray[at[:-1]]]] if at.size else at
        t_out[ray[at]] = t[at]
        f_out[ray[at]] = face[at]
        return t_out, f_out

    def _first_hits(self, o: np.ndarray):
        """Readings (B, k) (NaN for a miss), hit faces (B, k) (-1), and Q (B, 3, 3)."""
        s, ld, Q = self._moved_rays(o)
        B, k = s.shape[:2]
        s, ld = s.reshape(-1, 3), ld.reshape(-1, 3)
        probe = np.tile(np.arange(k), B)
        t_out = np.full(B * k, np.inf)
        f_out = np.full(B * k, -1, np.int64)
        tn = np.sqrt(_dot(o[:, :3], o[:, :3]))
        th = np.sqrt(_dot(o[:, 3:], o[:, 3:]))
        inside = np.repeat((tn <= self.reach_t) & (th <= self.reach_r), k)
        R = self.part.radius
        # Each ray's own motion bound (a rotation by th moves a point at distance rho by
        # at most min(th, 2) rho): the tighter it is, the sooner the scan stops.
        own = np.repeat(np.minimum(th, 2.0) * (R + tn) + tn, k)
        rows = np.flatnonzero(inside)
        if rows.size:
            t_out[rows], f_out[rows] = self._near_hits(s[rows], ld[rows], probe[rows], own[rows])
        rows = np.flatnonzero(~inside)
        if rows.size:
            # Outside the ball: every triangle, in the same order.
            order, key, _ = self._order()
            t_r, f_r = t_out[rows], f_out[rows]
            self._scan(s[rows], ld[rows], probe[rows], own[rows], order, key, t_r, f_r)
            t_out[rows], f_out[rows] = t_r, f_r
        miss = ~np.isfinite(t_out)
        f_out[miss] = -1
        h = np.where(miss, np.nan, t_out).reshape(B, k)
        return h, f_out.reshape(B, k), Q

    @staticmethod
    def _poses(o) -> tuple[np.ndarray, bool]:
        o = np.asarray(o, float)
        if o.shape[-1:] != (6,) or o.ndim not in (1, 2):
            raise ValueError(f"spatial poses have 6 coordinates, got shape {o.shape}")
        return np.atleast_2d(o), o.ndim == 1

    def readings(self, o) -> np.ndarray:
        """Exact readings at pose(s) ``o``: (k,) for one pose (6,), (B, k) for (B, 6).

        NaN where a ray misses the displaced part.
        """
        o2, single = self._poses(o)
        h = self._first_hits(o2)[0]
        return h[0] if single else h

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, z, rx, ry, rz): (k, 6) for one pose, (B, k, 6) for B.

        Exact at the hit triangle (NaN rows where a ray misses).
        """
        return self._both(o)[1]

    def readings_and_weighted_jacobian(self, o) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`readings` and :meth:`weighted_jacobian` from one intersection pass."""
        h, J = self._both(o)
        J[..., 3:] /= self.part.radius
        return h, J

    def _both(self, o) -> tuple[np.ndarray, np.ndarray]:
        o2, single = self._poses(o)
        h, face, Q = self._first_hits(o2)
        n = _apply(Q, self._normals[np.maximum(face, 0)])  # displaced normals n' (B, k, 3)
        D = _dot(n, self.dirs)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(face >= 0, 1.0 / np.where(D != 0, D, np.nan), np.nan)
        # Hit point relative to the displaced centroid, world frame.
        arm = self.starts + h[..., None] * self.dirs - (self.part.centroid + o2[:, None, :3])
        m = _cross(arm, n) * inv[..., None]
        JL = left_jacobians(o2[:, 3:])
        dr = sum(JL[:, None, j, :] * m[..., j, None] for j in range(3))  # J_l^T m
        J = np.concatenate([n * inv[..., None], dr], axis=-1)
        return (h[0], J[0]) if single else (h, J)

    def weighted_jacobian(self, o) -> np.ndarray:
        """Jacobian in weighted coordinates (x, y, z, R rx, R ry, R rz): the gradients g."""
        J = self.jacobian(o)
        J[..., 3:] /= self.part.radius
        return J
