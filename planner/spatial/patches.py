"""Smooth surface patches of a mesh, and which triangles come near a probe's tube.

A tessellated curved region (a cylinder, a gear tooth's flank, a fillet) is many small
triangles, each its own planar facet (:mod:`planner.spatial.facets`), often smaller than the
sigma-tube. A *patch* joins neighbouring triangles whose normals turn by at most
:data:`PATCH_ANGLE` across their shared edge, so a patch is a piece of surface without
creases; :mod:`planner.spatial.surface_probes` places probes whose whole tube stays on one patch
facing the beam, and :mod:`planner.certificate.surface` bounds their gradients' drift
over the triangles the tube can reach. Kept slivers belong to no patch (index -1).

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> p = Mesh.builtin("stepped-shaft").patches   # 16-sided: each cylinder side is one patch
>>> int((p.sizes == 32).sum()), int(p.face_patch.min())   # three steps
(3, 0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from trimesh.triangles import closest_point

from planner.spatial.segment_distance import segment_triangle_distance

# A segment is queried in at most this many pieces. Since the line test and the
# separating planes cull cheaply after the k-d tree, one sphere per segment is fastest
# (measured, CPU: pinion candidates 3.9 s with 1, 5.0 s with 8; a 10^4-facet pin plate
# 2.8 s and 4.2 s).
_MAX_PIECES = 1

__all__ = [
    "SurfacePatches",
    "PATCH_ANGLE",
    "bounding_spheres",
    "pairs_near",
    "faces_near",
    "triangle_trees",
]

#: Largest angle (radians) between the normals of neighbours joined into one patch:
#: 25 degrees, beyond the 22.5 degrees of a 16-sided cylinder's panels and below any
#: deliberate crease (chamfers are 45 degrees).
PATCH_ANGLE = math.radians(25.0)


@dataclass(eq=False)
class SurfacePatches:
    """The smooth patches of a mesh as parallel arrays.

    Attributes
    ----------
    face_patch : numpy.ndarray of int, shape (F,)
        Patch of each triangle, -1 for kept slivers.
    members : list of numpy.ndarray
        Triangles of each patch.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> len(SurfacePatches.of(Mesh.builtin("block-pocket")))   # creases everywhere: one per facet
    11
    """

    face_patch: np.ndarray
    members: list

    def __len__(self) -> int:
        return len(self.members)

    @property
    def sizes(self) -> np.ndarray:
        """Triangles per patch."""
        return np.array([len(m) for m in self.members], np.int64)

    @classmethod
    def of(cls, mesh, max_angle: float = PATCH_ANGLE) -> SurfacePatches:
        """Join the neighbours of a :class:`planner.spatial.mesh.Mesh` meeting at a small angle."""
        tm = mesh.trimesh
        normals = mesh.face_normals
        F = mesh.n_faces
        pairs = np.asarray(tm.face_adjacency, np.int64).reshape(-1, 2)
        a, b = pairs[:, 0], pairs[:, 1]
        ok = ~mesh.degenerate[a] & ~mesh.degenerate[b]
        chord = np.linalg.norm(normals[a] - normals[b], axis=1)
        ok &= chord <= 2.0 * math.sin(max_angle / 2.0)
        graph = coo_matrix((np.ones(int(ok.sum())), (a[ok], b[ok])), shape=(F, F))
        _, labels = connected_components(graph, directed=False)
        labels = np.where(mesh.degenerate, -1, labels)
        # Number patches in order of their first triangle, so they are stable.
        kept = np.flatnonzero(labels >= 0)
        uniq, first = np.unique(labels[kept], return_index=True)
        rank = np.empty(int(uniq.max()) + 1 if len(uniq) else 0, np.int64)
        rank[uniq[np.argsort(first, kind="stable")]] = np.arange(len(uniq))
        out = np.full(F, -1, np.int64)
        out[kept] = rank[labels[kept]]
        order = kept[np.argsort(out[kept], kind="stable")]
        splits = np.flatnonzero(np.diff(out[order])) + 1
        members = np.split(order, splits) if len(order) else []
        return cls(out, members)


def bounding_spheres(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding spheres of triangles, shape (F, 3, 3): centres (centroids) and radii.

    Examples
    --------
    >>> c, r = bounding_spheres(np.array([[[0, 0, 0], [2, 0, 0], [0, 2, 0]]], float))
    >>> c.round(6).tolist(), r.round(6).tolist()
    ([[0.666667, 0.666667, 0.0]], [1.490712])
    """
    centers = tri.mean(axis=1)
    return centers, np.linalg.norm(tri - centers[:, None], axis=2).max(axis=1)


def pairs_near(centers, radii, mid, half, h, trees=None):
    """Query-triangle pairs whose bounding spheres come within h of the balls (mid, half).

    Triangles are bucketed by radius and queries by half-length (factors of 2), each
    pair of buckets searched with two k-d trees at once (``trees``: the triangles'
    buckets and trees from :func:`triangle_trees`, built when not given), so one
    large triangle or one long segment does not widen the search for all the others.
    Every pair whose triangle comes within h of a query segment (centre mid,
    half-length half) is returned, and some more.

    Examples
    --------
    >>> c, r = bounding_spheres(np.array([[[0, 0, 0], [2, 0, 0], [0, 2, 0]]], float))
    >>> ci, tj = pairs_near(c, r, [[0.5, 0.5, 1.0], [9, 9, 9]], [0.0, 0.0], 1.0)
    >>> ci.tolist(), tj.tolist()
    ([0], [0])
    """
    mid = np.asarray(mid, float).reshape(-1, 3)
    half = np.asarray(half, float).reshape(-1)
    if not len(mid) or not len(centers):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ci_all, tj_all = [], []
    q_scale = np.log2(np.maximum(half, 1e-3 * max(h, 1e-300)) + h)
    q_bucket = np.floor(q_scale - q_scale.min()).astype(np.int64)
    if trees is None:
        trees = triangle_trees(centers, radii)
    t_groups, t_trees = trees
    for qb in np.unique(q_bucket):
        qi = np.flatnonzero(q_bucket == qb)
        q_tree = cKDTree(mid[qi])
        for idx, tree in zip(t_groups, t_trees, strict=True):
            reach = float(half[qi].max() + h + radii[idx].max())
            m = q_tree.sparse_distance_matrix(tree, reach, output_type="ndarray")
            if not len(m):
                continue
            ci, tj, dist = qi[m["i"]], idx[m["j"]], m["v"]
            near = dist <= half[ci] + h + radii[tj]
            ci_all.append(ci[near])
            tj_all.append(tj[near])
    if not ci_all:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(ci_all).astype(np.int64), np.concatenate(tj_all).astype(np.int64)


def triangle_trees(centers, radii):
    """Triangles bucketed by bounding radius (factors of 2) and a k-d tree per bucket.

    Examples
    --------
    >>> c, r = bounding_spheres(np.array([[[0, 0, 0], [2, 0, 0], [0, 2, 0]]], float))
    >>> groups, trees = triangle_trees(c, r)
    >>> [g.tolist() for g in groups], len(trees)
    ([[0]], 1)
    """
    scale = np.log2(np.maximum(radii, 1e-300))
    t_bucket = np.floor(scale - scale.min()).astype(np.int64)
    groups = [np.flatnonzero(t_bucket == b) for b in np.unique(t_bucket)]
    return groups, [cKDTree(centers[idx]) for idx in groups]


def faces_near(mesh, starts, ends, h: float, select=None, chunk: int = 200_000):
    """All (segment, triangle) pairs at exact distance <= h, for segments [start, end].

    The search is exact: bounding spheres of triangle pieces near pieces of the segment
    (k-d trees), then pieces whose sphere stays more than h from the segment's line, and
    pairs a separating plane proves farther than h (:func:`_surely_far`), are dropped
    unmeasured (each a proven lower bound on the distance); the rest are measured
    (:func:`planner.spatial.segment_distance.segment_triangle_distance`).

    Parameters
    ----------
    mesh : Mesh
    starts, ends : numpy.ndarray, shape (k, 3)
        Segment ends (equal ends make a point).
    h : float
    select : callable, optional
        ``select(ci, tj) -> bool mask``: only the pairs it keeps are measured (the
        others are dropped unmeasured; a cheap way to skip pairs that cannot matter).

    Returns
    -------
    (ci, tj) : numpy.ndarray of int
        Segment and triangle indices, sorted by segment.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> m = Mesh.builtin("block-pocket")   # the pocket's floor is at z = 10
    >>> ci, tj = faces_near(m, np.array([[30.0, 20, 25]]), np.array([[30.0, 20, 9]]), 1.5)
    >>> ci.tolist(), m.face_normals[tj].round(6).tolist()
    ([0, 0], [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    """
    starts = np.asarray(starts, float).reshape(-1, 3)
    ends = np.asarray(ends, float).reshape(-1, 3)
    tri = mesh.triangles
    centers, radii = mesh_spheres(mesh)
    # Query along up to _MAX_PIECES pieces of about 2 h (their spheres hug the corridor
    # more closely than one sphere about the whole segment; see _MAX_PIECES).
    length = np.linalg.norm(ends - starts, axis=1)
    ratio = length / (2.0 * h) if h > 0 else np.ones_like(length)
    pieces = np.clip(np.ceil(ratio), 1, _MAX_PIECES).astype(np.int64)
    owner = np.repeat(np.arange(len(starts)), pieces)
    j = np.arange(len(owner)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    frac = (j + 0.5) / pieces[owner]
    mid = starts[owner] + frac[:, None] * (ends - starts)[owner]
    half = 0.5 * length[owner] / pieces[owner]
    cache = mesh._cache  # noqa: SLF001 - the mesh's own per-instance cache
    if "piece_trees" not in cache:
        # Long triangles are searched as pieces of bounded size (each names its triangle),
        # so a corridor near one does not pair with every long triangle around.
        p_centers, p_radii, parent = _split_spheres(tri, radii)
        cache["piece_trees"] = (p_centers, p_radii, parent, triangle_trees(p_centers, p_radii))
    p_centers, p_radii, parent, trees = cache["piece_trees"]
    pi, pj = pairs_near(p_centers, p_radii, mid, half, h, trees)
    # A piece whose sphere stays more than h from the segment's whole line (distance of
    # its centre minus its radius, an exact lower bound) cannot bring its triangle near.
    axis = ends - starts
    length = np.linalg.norm(axis, axis=1)
    unit = axis / np.where(length > 0, length, 1.0)[:, None]
    for lo in range(0, len(pi), chunk):
        sl = slice(lo, lo + chunk)
        d = p_centers[pj[sl]] - starts[owner[pi[sl]]]
        off = np.linalg.norm(np.cross(d, unit[owner[pi[sl]]]), axis=1)
        # The zero-length segments' "line" is their point: use the whole distance.
        off = np.where(length[owner[pi[sl]]] > 0, off, np.linalg.norm(d, axis=1))
        pj[sl] = np.where(off > (h + p_radii[pj[sl]]) * (1.0 + 1e-9), -1, pj[sl])
    keep = pj >= 0
    ci, tj = owner[pi[keep]], parent[pj[keep]]
    if len(ci):
        # Neighbouring pieces find the same triangles: measure each pair once.
        key = np.sort(ci * mesh.n_faces + tj)
        key = key[np.concatenate([[True], key[1:] != key[:-1]])]
        ci, tj = key // mesh.n_faces, key % mesh.n_faces
    if select is not None and len(ci):
        keep = select(ci, tj)
        ci, tj = ci[keep], tj[keep]
    if len(ci):
        keep = ~_surely_far(mesh, starts, ends, ci, tj, h)
        ci, tj = ci[keep], tj[keep]
    hit = np.zeros(len(ci), bool)
    point = np.all(starts == ends, axis=1)
    for lo in range(0, len(ci), chunk):
        c, t = ci[lo : lo + chunk], tj[lo : lo + chunk]
        dist = np.empty(len(c))
        pt = point[c]
        if pt.any():
            q = starts[c[pt]]
            dist[pt] = np.linalg.norm(closest_point(tri[t[pt]], q) - q, axis=1)
        if (~pt).any():
            seg = np.stack([starts[c[~pt]], ends[c[~pt]]], axis=1)
            dist[~pt] = segment_triangle_distance(seg, tri[t[~pt]])
        hit[lo : lo + chunk] = dist <= h
    ci, tj = ci[hit], tj[hit]
    order = np.argsort(ci, kind="stable")
    return ci[order], tj[order]


def _split_spheres(tri: np.ndarray, radii: np.ndarray, levels: int = 5):
    """Bounding spheres of triangle pieces: a triangle much larger than the median is cut
    in four (midpoints) up to ``levels`` times; returns centres, radii and each piece's
    triangle. The pieces cover their triangle, so the search misses no pair."""
    cap = 2.0 * float(np.median(radii)) if len(radii) else 0.0
    parent = np.arange(len(tri))
    done_c, done_r, done_p = [], [], []
    for _ in range(levels):
        centers, r = bounding_spheres(tri)
        big = r > cap
        done_c.append(centers[~big])
        done_r.append(r[~big])
        done_p.append(parent[~big])
        if not big.any():
            tri = tri[:0]
            break
        t, parent = tri[big], parent[big]
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        tri = np.concatenate(
            [np.stack(x, axis=1) for x in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
        )
        parent = np.tile(parent, 4)
    if len(tri):
        centers, r = bounding_spheres(tri)
        done_c.append(centers)
        done_r.append(r)
        done_p.append(parent)
    return np.concatenate(done_c), np.concatenate(done_r), np.concatenate(done_p)


def _surely_far(mesh, starts, ends, ci, tj, h: float, chunk: int = 100_000) -> np.ndarray:
    """Pairs proven farther than h apart by a separating plane (exact lower bounds):

    - the segment wholly more than h to one side of the triangle's plane (slivers, whose
      normal means nothing, are never proven far this way);
    - the triangle wholly more than h beyond one end of the segment along its axis;
    - the triangle wholly more than h to one side of one of four planes through the
      segment's line (normals e1, e2, (e1 +- e2) / sqrt 2, perpendicular to the axis):
      every point of the segment is at 0 along such a normal, so the gap is a distance
      bound. What is left is an octagonal prism about the corridor, 1.08 h wide,
      instead of the bounding spheres' balls.
    """
    axis = ends - starts
    length = np.linalg.norm(axis, axis=1)
    unit = axis / np.where(length > 0, length, 1.0)[:, None]
    e1, e2 = _perpendiculars(unit)
    axes = [e1, e2, (e1 + e2) * _HALF_SQRT2, (e1 - e2) * _HALF_SQRT2]
    far = np.zeros(len(ci), bool)
    # In chunks, each test only on the pairs the earlier ones left (the perpendicular
    # planes first: about a thin corridor they drop most pairs).
    for lo in range(0, len(ci), chunk):
        idx = np.arange(lo, min(lo + chunk, len(ci)))
        for e in axes:
            rel = mesh.triangles[tj[idx]] - starts[ci[idx]][:, None]
            side = np.einsum("ijk,ik->ij", rel, e[ci[idx]])
            gone = (side.min(axis=1) > h) | (side.max(axis=1) < -h)
            far[idx[gone]] = True
            idx = idx[~gone]
        c, t = ci[idx], tj[idx]
        rel = mesh.triangles[t] - starts[c][:, None]
        along = np.einsum("ijk,ik->ij", rel, unit[c])
        gone = (along.min(axis=1) > length[c] + h) | (along.max(axis=1) < -h)
        n, a = mesh.face_normals[t], mesh.triangles[t, 0]
        d0 = np.einsum("ij,ij->i", n, starts[c] - a)
        d1 = np.einsum("ij,ij->i", n, ends[c] - a)
        plane = ((d0 > h) & (d1 > h)) | ((d0 < -h) & (d1 < -h))
        gone |= plane & ~mesh.degenerate[t]
        far[idx[gone]] = True
    return far


_HALF_SQRT2 = math.sqrt(0.5)


def _perpendiculars(unit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to each unit row of ``unit`` and to each other (for
    a zero row, those of the x axis: a point is at 0 along every direction)."""
    unit = np.where((unit == 0).all(axis=1)[:, None], np.array([1.0, 0.0, 0.0]), unit)
    helper = np.eye(3)[np.argmin(np.abs(unit), axis=1)]
    e1 = np.cross(unit, helper)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    return e1, np.cross(unit, e1)


def mesh_spheres(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The triangles' bounding spheres, computed once per mesh."""
    cache = mesh._cache  # noqa: SLF001 - the mesh's own per-instance cache
    if "spheres" not in cache:
        cache["spheres"] = bounding_spheres(mesh.triangles)
    return cache["spheres"]
