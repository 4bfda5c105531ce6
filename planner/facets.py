"""Planar facets of a mesh: neighbouring triangles merged only where truly coplanar.

Two triangles that share an edge join one facet when their normals agree within
:data:`NORMAL_ATOL` radians and each one's far vertex lies within :data:`OFFSET_RTOL` R of
the other's plane: float noise, nothing more. A tessellated curved region is therefore
left as single-triangle facets, and a probe there must keep its whole sigma-tube on one
triangle (:mod:`planner.spatial_probes`). Kept zero-area slivers are facets of their own
that no probe targets.

Examples
--------
>>> from planner.mesh import Mesh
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

__all__ = ["Facets", "NORMAL_ATOL", "OFFSET_RTOL"]

#: Largest angle (radians) between the normals of two triangles merged into one facet.
NORMAL_ATOL = 1e-6
#: Largest distance (fraction of R) of a triangle's far vertex from its neighbour's plane.
OFFSET_RTOL = 1e-9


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
    """

    mesh: object
    face_facet: np.ndarray
    members: list
    normals: np.ndarray
    offsets: np.ndarray
    areas: np.ndarray
    usable: np.ndarray
    _polygons: dict = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.members)

    @property
    def n_faces(self) -> int:
        """Number of triangles of the mesh."""
        return len(self.face_facet)

    @property
    def sizes(self) -> np.ndarray:
        """Triangles per facet."""
        return np.array([len(m) for m in self.members])

    @classmethod
    def of(cls, mesh) -> Facets:
        """Merge the coplanar neighbours of a :class:`planner.mesh.Mesh`."""
        tm = mesh.trimesh
        normals = mesh.face_normals
        tri = mesh.triangles
        F = len(tri)
        pairs = np.asarray(tm.face_adjacency, np.int64).reshape(-1, 2)
        far = np.asarray(tm.face_adjacency_unshared, np.int64).reshape(-1, 2)
        a, b = pairs[:, 0], pairs[:, 1]
        ok = ~mesh.degenerate[a] & ~mesh.degenerate[b]
        # The angle between unit normals from the chord |n_a - n_b| = 2 sin(angle / 2).
        chord = np.linalg.norm(normals[a] - normals[b], axis=1)
        ok &= chord < 2.0 * np.sin(NORMAL_ATOL / 2.0)
        v = mesh.vertices
        tol = OFFSET_RTOL * mesh.radius
        # Far vertex of b from a's plane, and of a from b's plane.
        ok &= np.abs(np.einsum("ij,ij->i", normals[a], v[far[:, 1]] - tri[a, 0])) <= tol
        ok &= np.abs(np.einsum("ij,ij->i", normals[b], v[far[:, 0]] - tri[b, 0])) <= tol
        graph = coo_matrix((np.ones(int(ok.sum())), (a[ok], b[ok])), shape=(F, F))
        n_facets, labels = connected_components(graph, directed=False)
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
        biggest = np.array([m[np.argmax(areas_f[m])] for m in members])
        fn = normals[biggest]
        usable = ~mesh.degenerate[biggest]
        offsets = np.einsum("ij,ij->i", fn, tri[biggest, 0])
        areas = np.bincount(labels, weights=areas_f, minlength=n_facets)
        return cls(mesh, labels, members, fn, offsets, areas, usable)

    def frame(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """An origin on facet k's plane and an orthonormal in-plane basis, shape (2, 3)."""
        n = self.normals[k]
        helper = np.eye(3)[int(np.argmin(np.abs(n)))]
        u = np.cross(n, helper)
        u /= np.linalg.norm(u)
        origin = n * self.offsets[k]
        return origin, np.stack([u, np.cross(n, u)])

    def polygon(self, k: int) -> shapely.Polygon | shapely.MultiPolygon:
        """Facet k in its plane's coordinates (:meth:`frame`): the union of its triangles."""
        if k not in self._polygons:
            origin, basis = self.frame(k)
            tri = self.mesh.triangles[self.members[k]]
            uv = (tri - origin) @ basis.T
            polys = shapely.polygons(uv)
            self._polygons[k] = shapely.union_all(polys) if len(polys) > 1 else polys[0]
        return self._polygons[k]
