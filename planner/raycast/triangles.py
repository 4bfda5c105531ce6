"""Exact first hits on a triangle mesh: Moller-Trumbore in float64 over every triangle.

No tolerance widens or narrows a triangle (trimesh's own intersector tests its
barycentric coordinates against a tolerance, and Bullet accepts hits about 1e-4 of a
triangle's size past its edges): a hit is ``u, v >= 0``, ``u + v <= 1`` and ``t > 0``
as computed, so this is the reference the others are held to.

Examples
--------
>>> import numpy as np
>>> tri = TriangleCaster([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
>>> tri.cast([[0.2, 0.2, 3.0]], [[0.0, 0.0, -1.0]]).distance.tolist()
[3.0]
"""

from __future__ import annotations

import numpy as np

from planner.raycast.base import RayHits, as_rays

__all__ = ["TriangleCaster"]

#: Ray-triangle pairs per vectorized block (each of its arrays is CHUNK x 3 floats).
CHUNK = 1 << 16


class TriangleCaster:
    """Exact first hits on triangles given as vertices and faces.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
    faces : array_like of int, shape (F, 3)

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> hits = TriangleCaster(v, [[0, 1, 2]]).cast([[0.2, 0.2, 3.0], [5, 5, 3]],
    ...                                             [[0, 0, -1.0], [0, 0, -1]])
    >>> hits.distance.tolist(), hits.feature.tolist()
    ([3.0, inf], [0, -1])
    """

    def __init__(self, vertices, faces) -> None:
        tri = np.asarray(vertices, float)[np.asarray(faces, int)]
        self._a = tri[:, 0]
        self._e1, self._e2 = tri[:, 1] - self._a, tri[:, 2] - self._a

    @classmethod
    def of(cls, mesh, pose=None) -> TriangleCaster:
        """The triangles of a :class:`planner.spatial.mesh.Mesh`, displaced to ``pose``.

        ``pose`` is ``(x, y, z, rx, ry, rz)`` (:meth:`Mesh.transformed`); None keeps
        the mesh where it is.

        Examples
        --------
        >>> from planner.spatial.mesh import Mesh
        >>> tet = Mesh.builtin("tetrahedron")
        >>> up = [[5.0, 5.0, -50.0]], [[0.0, 0.0, 1.0]]
        >>> [TriangleCaster.of(tet, p).cast(*up).distance.round(9).tolist()
        ...  for p in (None, [0, 0, 1.0, 0, 0, 0])]
        [[50.0], [51.0]]
        """
        vertices = mesh.vertices if pose is None else mesh.transformed(pose)
        return cls(vertices, mesh.faces)

    def cast(self, origins, directions, reach=None) -> RayHits:
        """First hit of each ray (origins and unit directions (n, 3)) on the triangles.

        Returns
        -------
        RayHits
            Distances (``inf`` for a miss or past ``reach``) and the triangle hit (its
            row in ``faces``, -1 for a miss).

        Examples
        --------
        >>> tri = TriangleCaster([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
        >>> tri.cast([[0.2, 0.2, 3.0]], [[0.0, 0.0, -1.0]], reach=2.0).feature.tolist()
        [-1]
        """
        starts, dirs = as_rays(origins, directions)
        a, e1, e2 = self._a, self._e1, self._e2
        dist = np.full(len(starts), np.inf)
        face = np.full(len(starts), -1)
        step = max(1, CHUNK // max(1, len(a)))
        for lo in range(0, len(starts), step):
            s, d = starts[lo : lo + step, None, :], dirs[lo : lo + step, None, :]
            p = np.cross(d, e2[None])
            det = np.einsum("rfi,rfi->rf", np.broadcast_to(e1, p.shape), p)
            ok = np.abs(det) > 1e-300
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            tv = s - a[None]
            u = np.einsum("rfi,rfi->rf", tv, p) * inv
            q = np.cross(tv, e1[None])
            v = (q @ d[:, 0, :, None])[..., 0] * inv
            t = np.einsum("rfi,rfi->rf", np.broadcast_to(e2, q.shape), q) * inv
            hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
            h = RayHits.nearest(np.where(hit, t, np.inf))
            dist[lo : lo + step], face[lo : lo + step] = h.distance, h.feature
        return RayHits(dist, face).within(reach)
