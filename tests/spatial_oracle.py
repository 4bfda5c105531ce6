"""Independent oracles for the spatial tests: exact ray casting and SE(3) pose sampling.

Nothing here uses the planner's validity or gradient code: rays are cast against every
triangle of the displaced mesh (Moller-Trumbore in float64), so a probe's first hit and
reading are computed from scratch.
"""

from __future__ import annotations

import numpy as np

from planner.spatial.mesh import rotation_matrix

__all__ = ["first_hits", "sample_ball", "displaced_vertices"]


def displaced_vertices(mesh, w: np.ndarray) -> np.ndarray:
    """Vertices at the weighted displacement ``w = (x, y, z, R r)``."""
    w = np.asarray(w, float)
    d = np.concatenate([w[:3], w[3:] / mesh.radius])
    Q = rotation_matrix(d[3:])
    c = mesh.centroid
    return (mesh.vertices - c) @ Q.T + c + d[:3]


def first_hits(vertices, faces, starts, dirs):
    """First hit of each ray on the mesh: (distance, face), inf and -1 for a miss."""
    tri = vertices[faces]
    a = tri[:, 0]
    e1, e2 = tri[:, 1] - a, tri[:, 2] - a
    dist = np.full(len(starts), np.inf)
    face = np.full(len(starts), -1)
    for i, (s, d) in enumerate(zip(starts, dirs, strict=True)):
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = s - a
        u = np.einsum("ij,ij->i", tv, p) * inv
        q = np.cross(tv, e1)
        v = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        if hit.any():
            j = np.flatnonzero(hit)[np.argmin(t[hit])]
            dist[i], face[i] = t[j], j
    return dist, face


def sample_ball(rng, count: int, sigma: float, norm: str = "2", dim: int = 6) -> np.ndarray:
    """Weighted displacements in the sigma-ball: half on its boundary, half inside."""
    if norm == "2":
        x = rng.normal(size=(count, dim))
        x /= np.linalg.norm(x, axis=1)[:, None]
    elif norm == "inf":
        x = rng.uniform(-1, 1, size=(count, dim))
        x /= np.abs(x).max(axis=1)[:, None]
    else:
        x = rng.laplace(size=(count, dim))
        x /= np.abs(x).sum(axis=1)[:, None]
    radius = np.where(np.arange(count) % 2 == 0, 1.0, rng.uniform(0, 1, count) ** (1 / dim))
    return sigma * x * radius[:, None]
