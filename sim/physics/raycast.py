"""The pybullet backend of :mod:`planner.raycast`: rays cast by a scene's ``rayTestBatch``.

:class:`BulletCaster` answers the same ``cast(origins, directions, reach) -> RayHits``
as the exact backends. pybullet casts finite segments, so every ray needs a finite
reach; its batches go through :meth:`sim.physics.scene.BulletWorld.ray_test`, which keeps each
``rayTestBatch`` at :data:`sim.physics.scene.MAX_RAYS_PER_BATCH` (16383) rays: a batch of
exactly 16384 silently returns nothing. Only the scene's part counts as a hit: a ray
whose first hit is another body (the table) is a miss, as for a break-beam.

What pybullet gives that the exact backends do not: Bullet accepts hits about 1e-4 of
a triangle's size past its edges, a ray that starts inside the part reports the wall it
leaves through, and the feature reported is the body (pybullet names no triangle).

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> from sim.physics.mesh_scene import MeshScene
>>> with MeshScene(Mesh.builtin("tetrahedron")) as scene:
...     hits = BulletCaster(scene, reach=100.0).cast([[5.0, 5.0, -50.0]], [[0.0, 0.0, 1.0]])
...     on_part = bool(hits.feature[0] == scene.part_id)
>>> hits.distance.round(9).tolist(), on_part
([50.0], True)
"""

from __future__ import annotations

import math

import numpy as np

from planner.raycast.base import RayHits, as_rays
from sim.errors import SimError

__all__ = ["BulletCaster"]


class BulletCaster:
    """Rays cast in a pybullet world (:class:`sim.physics.scene.BulletWorld`) as it stands.

    Parameters
    ----------
    world : BulletWorld
        A scene: its part is placed by the scene (``set_pose``), not by the caster.
    reach : float, optional
        How far rays go when :meth:`cast` is given no reach.
    body : int, optional
        The body that counts as a hit; the world's part by default.

    Examples
    --------
    A ray down beside the rectangle meets the table first: a miss. A ray across it at
    mid-thickness meets the part 10 mm on:

    >>> from planner import Part
    >>> from sim.physics.scene import Scene
    >>> with Scene(Part.builtin("rectangle")) as scene:
    ...     z = scene.thickness / 2
    ...     hits = BulletCaster(scene, reach=60.0).cast(
    ...         [[-5.0, 5.0, z], [-10.0, 12.5, z]], [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    >>> hits.distance.round(9).tolist()
    [inf, 10.0]
    """

    def __init__(self, world, reach: float | None = None, body: int | None = None) -> None:
        self.world = world
        self.reach = reach
        self.body = world.part_id if body is None else body

    def cast(self, origins, directions, reach=None) -> RayHits:
        """First hit of each ray (origins and unit directions (n, 3)) on the body.

        Parameters
        ----------
        origins, directions : array_like, shape (n, 3)
        reach : float or array_like of shape (n,), optional
            How far each ray goes; the caster's own reach by default.

        Raises
        ------
        SimError
            No finite reach: pybullet casts segments.

        Examples
        --------
        >>> from planner.spatial.mesh import Mesh
        >>> from sim.physics.mesh_scene import MeshScene
        >>> with MeshScene(Mesh.builtin("tetrahedron")) as scene:
        ...     BulletCaster(scene).cast([[5.0, 5.0, -50.0]], [[0.0, 0.0, 1.0]])
        Traceback (most recent call last):
        ...
        sim.errors.SimError: pybullet casts segments: give the rays a finite reach
        """
        o, d = as_rays(origins, directions)
        reach = self.reach if reach is None else reach
        r = np.broadcast_to(np.asarray(math.inf if reach is None else reach, float), (len(o),))
        if not np.isfinite(r).all():
            raise SimError("pybullet casts segments: give the rays a finite reach")
        return self.cast_segments(o, o + d * r[:, None], r)

    def cast_segments(self, froms, tos, lengths=None) -> RayHits:
        """First hit on the body along each segment from ``froms`` to ``tos`` (n, 3).

        The distance is the hit fraction times ``lengths`` (the segments' lengths by
        default): a caller that knows them exactly passes them, so a reading is
        ``fraction * travel`` to the last bit.

        Examples
        --------
        >>> from planner.spatial.mesh import Mesh
        >>> from sim.physics.mesh_scene import MeshScene
        >>> with MeshScene(Mesh.builtin("tetrahedron")) as scene:
        ...     hits = BulletCaster(scene).cast_segments([[5.0, 5.0, -50.0]], [[5.0, 5.0, 50.0]])
        >>> hits.distance.round(9).tolist()
        [50.0]
        """
        froms = np.asarray(froms, float).reshape(-1, 3)
        tos = np.asarray(tos, float).reshape(-1, 3)
        if lengths is None:
            lengths = np.linalg.norm(tos - froms, axis=1)
        frac, ids = self.world.ray_test(froms, tos)
        on = ids == self.body
        dist = np.where(on, frac * np.asarray(lengths, float), np.inf)
        return RayHits(dist, np.where(on, ids, -1))

    def crossings(self, starts, dirs, travel, step: float, max_changes: int = 256):
        """Every change of state along each beam: the distances of its walls, ascending.

        Each beam ``start + t dir`` (n, 3), ``0 <= t <= travel``, is cast again from just
        past (``step``) each wall it meets, until it meets none or ``max_changes`` is
        reached (planar and spatial beams both walk their crossings this way).

        Examples
        --------
        >>> from planner.spatial.mesh import Mesh
        >>> from sim.physics.mesh_scene import MeshScene
        >>> with MeshScene(Mesh.builtin("l-bracket")) as scene:
        ...     walls = BulletCaster(scene).crossings([[-50.0, 5.0, 5.0]], [[1.0, 0, 0]],
        ...                                           [200.0], 1e-6)
        >>> [np.round(w, 6).tolist() for w in walls]
        [[50.0, 90.0]]
        """
        starts = np.asarray(starts, float).reshape(-1, 3)
        dirs = np.asarray(dirs, float).reshape(-1, 3)
        travel = np.asarray(travel, float).ravel()
        out: list[list[float]] = [[] for _ in range(len(starts))]
        offset = np.zeros(len(starts))
        live = np.arange(len(starts))
        for _ in range(max_changes):
            if not live.size:
                break
            left = travel[live] - offset[live]
            froms = starts[live] + dirs[live] * offset[live, None]
            tos = starts[live] + dirs[live] * travel[live, None]
            dist = self.cast_segments(froms, tos, left).distance
            hit = np.isfinite(dist) & (left > 0)
            for j in np.flatnonzero(hit):
                out[live[j]].append(offset[live[j]] + dist[j])
            offset[live[hit]] += dist[hit] + step
            live = live[hit]
        return [np.array(v) for v in out]
