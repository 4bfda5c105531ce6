"""Planar facets of a mesh: neighbouring triangles merged only where truly coplanar.

Two triangles that share an edge join one facet when their normals agree within
:data:`NORMAL_ATOL` radians and each one's far vertex lies within the other's plane up to
float noise: :data:`OFFSET_RTOL` R, or the rounding of coordinates stored in single
precision (:data:`STORED_RTOL` of the largest coordinate: STL files hold float32), if
larger. The noise floor follows the numbers in the file, so the same part drawn in mm, in
or m gives the same facets. A facet whose triangles together leave its plane by more
than that (a fine tessellation of a curve, chained hinge by hinge) is split back to the
strict float64 test. A tessellated curved region is therefore left as single-triangle
facets, and a probe there must keep its whole sigma-tube on one triangle
(:mod:`planner.spatial.probes`); what merged triangles leave of the plane is bounded in
the certificate (:mod:`planner.certificate.surface`). Kept zero-area slivers are facets
of their own that no probe targets.

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> f = Mesh.builtin("block-pocket").facets
>>> len(f), f.n_faces                 # 11 planar faces: 6 sides, 4 pocket walls and its floor
(11, 92)
>>> shaft = Mesh.builtin("stepped-shaft").facets   # 16-sided: each side panel is a facet
>>> len(shaft), int((shaft.sizes == 2).sum())
(35, 32)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["Facets", "NORMAL_ATOL", "OFFSET_RTOL", "STORED_RTOL", "RING_ABOVE"]

#: Largest angle (radians) between the normals of two triangles merged into one facet.
NORMAL_ATOL = 1e-6
#: Largest distance (fraction of R) of a triangle's far vertex from its neighbour's plane.
OFFSET_RTOL = 1e-9
#: The same, as a fraction of the largest coordinate: a few roundings of float32 storage
#: (2**-24 each), the precision binary STL files keep their vertices in.
STORED_RTOL = 8 * 2.0**-24
#: Facets of more triangles than this are built from their boundary rings, not a union.
RING_ABOVE = 1000


@dataclass(eq=False)
class Facets:
    """The facets of a mesh as parallel arrays.

    Attributes
    ----------
    face_facet : numpy.ndarray of int, shape (F,)
        Facet of each triangle.
    members : list of numpy.ndarray
        Triangles of each facet.
    normals : numpy.ndarray, shape (K, 3)
        Outward unit normal of each facet (zero for slivers).
    offsets : numpy.ndarray, shape (K,)
        ``n . x`` on the facet's plane.
    areas : numpy.ndarray, shape (K,)
    usable : numpy.ndarray of bool, shape (K,)
        False for sliver facets.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> f = Mesh.builtin("tetrahedron").facets
    >>> len(f), f.n_faces, f.sizes.tolist()
    (4, 4, [1, 1, 1, 1])
    """

    mesh: object
    face_facet: np.ndarray
    members: list
    normals: np.ndarray
    offsets: np.ndarray
    areas: np.ndarray
    usable: np.ndarray
    _polygons: dict = field(default_factory=dict, repr=False)
    _cache: dict = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.members)

    @property
    def n_faces(self) -> int:
        """Number of triangles of the mesh."""
        return len(self.face_facet)

    @property
    def sizes(self) -> np.ndarray:
        """Triangles per facet."""
        if "sizes" not in self._cache:
            self._cache["sizes"] = np.array([len(m) for m in self.members])
        return self._cache["sizes"]

    @classmethod
    def of(cls, mesh) -> Facets:
        """Merge the coplanar neighbours of a :class:`planner.spatial.mesh.Mesh`."""
        tm = mesh.trimesh
        normals = mesh.face_normals
        tri = mesh.triangles
        F = len(tri)
        pairs = np.asarray(tm.face_adjacency, np.int64).reshape(-1, 2)
        far = np.asarray(tm.face_adjacency_unshared, np.int64).reshape(-1, 2)
        a, b = pairs[:, 0], pairs[:, 1]
        ok = ~mesh.degenerate[a] & ~mesh.degenerate[b]
        v = mesh.vertices
        strict = OFFSET_RTOL * mesh.radius
        tol = max(strict, STORED_RTOL * float(np.abs(v).max(initial=0.0)))
        # Far vertex of b from a's plane, and of a from b's plane.
        off = np.maximum(
            np.abs(np.einsum("ij,ij->i", normals[a], v[far[:, 1]] - tri[a, 0])),
            np.abs(np.einsum("ij,ij->i", normals[b], v[far[:, 0]] - tri[b, 0])),
        )
        # The angle between unit normals from the chord |n_a - n_b| = 2 sin(angle / 2); a
        # far vertex d from the hinge moved by the noise floor tilts a normal by tol / d.
        chord = np.linalg.norm(normals[a] - normals[b], axis=1)
        hinge = _hinge_distance(v, tm.faces, far, a, b)
        turn = NORMAL_ATOL + 2.0 * (tol - strict) / np.maximum(hinge, 1e-300)
        loose = ok & (chord < 2.0 * np.sin(np.minimum(turn, np.pi) / 2.0)) & (off <= tol)
        labels = _components(F, a, b, loose)
        if tol > strict:
            # Flat within the noise floor as a whole, or split back to the strict test.
            areas_f = np.asarray(tm.area_faces, float)
            flat = _flatness(v, tm.faces, labels, normals, areas_f) <= tol
            tight = ok & (chord < 2.0 * np.sin(NORMAL_ATOL / 2.0)) & (off <= strict)
            labels = _components(F, a, b, np.where(flat[labels[a]], loose, tight))
        n_facets = int(labels.max(initial=-1)) + 1
        # Number facets in order of their first triangle, so they are stable.
        first = np.full(n_facets, F)
        np.minimum.at(first, labels, np.arange(F))
        rank = np.empty(n_facets, np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(n_facets)
        labels = rank[labels]
        order = np.argsort(labels, kind="stable")
        splits = np.flatnonzero(np.diff(labels[order])) + 1
        members = np.split(order, splits)
        areas_f = np.asarray(tm.area_faces, float)
        # The largest triangle of each facet (the first of equals, as argmax picks).
        by_area = np.lexsort((-areas_f[order], labels[order]))
        first_of = np.concatenate([[0], splits])
        biggest = order[by_area[first_of]]
        fn = normals[biggest]
        usable = ~mesh.degenerate[biggest]
        offsets = np.einsum("ij,ij->i", fn, tri[biggest, 0])
        areas = np.bincount(labels, weights=areas_f, minlength=n_facets)
        return cls(mesh, labels, members, fn, offsets, areas, usable)

    def frames(self) -> tuple[np.ndarray, np.ndarray]:
        """Origins (K, 3) on the facets' planes and orthonormal in-plane bases (K, 2, 3)
        with ``basis[0] x basis[1] = n`` (computed once, for every facet at once)."""
        if "frames" not in self._cache:
            n = self.normals
            # The axis most across n, ties (to 6 digits) to the first: rounding noise in
            # a normal such as (1e-8, -1, 3e-8) must not turn the frame (and with it
            # where the buffered outlines' arc points fall) from one unit to another.
            helper = np.eye(3)[np.argmin(np.round(np.abs(n), 6), axis=1)]
            u = np.cross(n, helper)
            length = np.linalg.norm(u, axis=1)
            # Slivers have a zero normal: any basis (no probe targets them).
            u = np.where(
                length[:, None] > 0, u / np.where(length > 0, length, 1.0)[:, None], helper
            )
            self._cache["frames"] = (n * self.offsets[:, None], np.stack([u, np.cross(n, u)], 1))
        return self._cache["frames"]

    def frame(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """An origin on facet k's plane and an orthonormal in-plane basis, shape (2, 3)."""
        origins, bases = self.frames()
        return origins[k].copy(), bases[k].copy()

    def polygon(self, k: int) -> shapely.Polygon | shapely.MultiPolygon:
        """Facet k in its plane's coordinates (:meth:`frame`): the union of its triangles."""
        return self.polygons([k])[0]

    def polygons(self, ks) -> np.ndarray:
        """:meth:`polygon` of each facet in ``ks``, as an array of shapely geometries.

        A facet of two triangles (sharing an edge, as facets are connected) is the quad
        of their four vertices, built directly; one of more than :data:`RING_ABOVE`
        from its boundary rings (:meth:`_from_rings`); the others are the union of their
        triangles. All are cached.
        """
        ks = np.asarray(ks, np.int64).reshape(-1)
        todo = np.array([k for k in dict.fromkeys(ks.tolist()) if k not in self._polygons])
        if len(todo):
            origins, bases = self.frames()
            sizes = self.sizes[todo]
            quads = todo[sizes == 2]
            if len(quads):
                self._polygons.update(zip(quads.tolist(), self._quads(quads), strict=True))
            # Unions keep their (old) vertex order, on which shapely's choice among tied
            # nearest points depends; only big facets, where a union costs seconds, are
            # built from their rings.
            rest = todo[sizes > RING_ABOVE]
            built = self._from_rings(rest) if len(rest) else {}
            self._polygons.update(built)
            for k in todo[sizes != 2].tolist():
                if k in built:
                    continue
                tri = self.mesh.triangles[self.members[k]]
                uv = (tri - origins[k]) @ bases[k].T
                polys = shapely.polygons(uv)
                self._polygons[k] = shapely.union_all(polys) if len(polys) > 1 else polys[0]
        out = np.empty(len(ks), object)
        out[:] = [self._polygons[k] for k in ks.tolist()]
        return out

    def _from_rings(self, ks: np.ndarray) -> dict:
        """Facets of three or more triangles from their boundary rings, without a union.

        A facet's boundary is its triangles' edges that no other triangle of the facet
        shares, each directed as its triangle winds; chained end to start they are its
        rings (every vertex kept, as the union keeps them), counter-clockwise for the
        outer one in the facet's frame (``basis[0] x basis[1] = n``), clockwise for
        holes. A facet whose boundary passes a vertex twice, or with more than one outer
        ring, is left out (the caller unions its triangles).
        """
        origins, bases = self.frames()
        faces = self.mesh.faces
        n_v = len(self.mesh.vertices)
        members = [self.members[k] for k in ks.tolist()]
        tri_owner = np.repeat(np.arange(len(ks)), [len(m) for m in members])
        f = faces[np.concatenate(members)]
        start = f.reshape(-1)
        end = f[:, [1, 2, 0]].reshape(-1)
        owner = np.repeat(tri_owner, 3)
        key = (owner * n_v + start) * n_v + end
        rev = (owner * n_v + end) * n_v + start
        edge = ~np.isin(key, rev)
        start, end, owner = start[edge], end[edge], owner[edge]
        # The edge leaving each (facet, vertex): one per pair unless the ring pinches.
        head = owner * n_v + start
        order = np.argsort(head, kind="stable")
        head_sorted = head[order]
        dup = np.zeros(len(ks), bool)
        twice = head_sorted[1:] == head_sorted[:-1]
        dup[owner[order[1:][twice]]] = True
        nxt = order[np.searchsorted(head_sorted, owner * n_v + end)]
        seen = np.zeros(len(start), bool)
        rings: dict[int, list] = {}
        for e0 in range(len(start)):
            if seen[e0] or dup[owner[e0]]:
                continue
            ring, e = [], e0
            while not seen[e]:
                seen[e] = True
                ring.append(start[e])
                e = nxt[e]
            rings.setdefault(int(owner[e0]), []).append(ring)
        out = {}
        for i, loops in rings.items():
            k = int(ks[i])
            uv = [(self.mesh.vertices[r] - origins[k]) @ bases[k].T for r in loops]
            area = [
                np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(np.roll(p[:, 0], -1), p[:, 1])
                for p in uv
            ]
            outer = [j for j, a in enumerate(area) if a > 0]
            if len(outer) != 1:
                continue
            holes = [p for j, p in enumerate(uv) if j != outer[0]]
            out[k] = shapely.Polygon(uv[outer[0]], holes)
        return out

    def _quads(self, ks: np.ndarray) -> np.ndarray:
        """Two-triangle facets as quads in their planes' coordinates."""
        origins, bases = self.frames()
        faces = self.mesh.faces
        pair = np.array([self.members[k] for k in ks.tolist()], np.int64)
        fa, fb = faces[pair[:, 0]], faces[pair[:, 1]]
        # The vertex of a that b lacks, and of b that a lacks; a's triangle rolled so
        # that its lone vertex comes first: the ring is a0, a1, b_far, a2 (a's winding).
        a_lone = ~(fa[:, :, None] == fb[:, None, :]).any(axis=2)
        b_lone = ~(fb[:, :, None] == fa[:, None, :]).any(axis=2)
        shift = np.argmax(a_lone, axis=1)
        rows = np.arange(len(ks))[:, None]
        fa = fa[rows, (shift[:, None] + np.arange(3)) % 3]
        far = fb[np.arange(len(ks)), np.argmax(b_lone, axis=1)]
        ring = np.stack([fa[:, 0], fa[:, 1], far, fa[:, 2]], axis=1)
        xyz = self.mesh.vertices[ring] - origins[ks][:, None]
        uv = np.einsum("qij,qkj->qik", xyz, bases[ks])
        return shapely.polygons(uv)


def _components(n: int, a: np.ndarray, b: np.ndarray, join: np.ndarray) -> np.ndarray:
    """Connected-component label of each of ``n`` triangles over the joined hinges."""
    graph = coo_matrix((np.ones(int(join.sum())), (a[join], b[join])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def _hinge_distance(v, faces, far, a, b) -> np.ndarray:
    """The smaller distance of the two far vertices of each hinge from its shared edge."""
    fa, fb = np.asarray(faces)[a], np.asarray(faces)[b]
    shared = (fa[:, :, None] == fb[:, None, :]).any(axis=2)
    # The two vertices of a that b shares too: the hinge's ends.
    ends = np.where(shared, fa, -1)
    ends = np.sort(ends, axis=1)[:, 1:]
    p, q = v[ends[:, 0]], v[ends[:, 1]]
    e = q - p
    e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
    out = []
    for k in (0, 1):
        w = v[far[:, k]] - p
        out.append(np.linalg.norm(w - np.einsum("ij,ij->i", w, e)[:, None] * e, axis=1))
    return np.minimum(out[0], out[1])


def _flatness(v, faces, labels: np.ndarray, normals: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """How far each facet's vertices leave the plane of its largest triangle (the plane
    the facet is modelled by: its normal is the least disturbed by rounding)."""
    n = int(labels.max(initial=-1)) + 1
    order = np.lexsort((-areas, labels))
    starts = np.flatnonzero(np.r_[True, np.diff(labels[order]) != 0])
    ref = np.empty(n, np.int64)
    ref[labels[order[starts]]] = order[starts]
    tri = v[np.asarray(faces)]
    r = ref[labels]
    dev = np.abs(np.einsum("ij,ikj->ik", normals[r], tri - tri[r][:, :1, :])).max(axis=1)
    worst = np.zeros(n)
    np.maximum.at(worst, labels, dev)
    return worst
