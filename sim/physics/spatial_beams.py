"""Line probes of a spatial plan read in a :class:`sim.physics.mesh_scene.MeshScene`.

A spatial probe is a start point and a unit direction; its reading is the distance the
beam travels until it first meets the part, a single ray test (the ``swept`` mode of the
planar beams: there is no extrusion to sample across). A beam that never meets the part
within its travel gives a missing reading (NaN), never a number. As in the planar
scene, Bullet accepts a hit about 1e-4 of a triangle's size past its edges (a ray of
your own that passes that close outside an edge of the part reads a number), and a ray
that starts inside the part reports the wall it leaves through; planned probes meet
neither (their validity keeps them off edges and outside the part over the ball).

Many poses at once (:meth:`SpatialBeams.read_many`): each pose's beams are moved by the
inverse displacement into the frame of the part at its nominal pose, and every beam of
every pose is cast in one batch. A rigid motion keeps the fraction of a ray at which it
first hits, so the readings are those of the part moved instead.

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> from sim.physics.mesh_scene import MeshScene
>>> mesh = Mesh.builtin("tetrahedron")
>>> c = mesh.centroid
>>> b = SpatialBeams([c + [0.0, 0.0, -50.0]], [[0.0, 0.0, 1.0]], 100.0)
>>> with MeshScene(mesh) as scene:
...     r = b.read_many(scene, [[0.0] * 6, [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]])
>>> bool(abs(r[1, 0] - r[0, 0] - 0.5) < 1e-9)
True
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from sim.defaults import beam_travel
from sim.errors import SimError
from sim.physics.raycast import BulletCaster

__all__ = ["SpatialBeams", "SPATIAL_MODES"]

#: Beam fidelities for spatial plans: the one ray per probe.
SPATIAL_MODES = ("swept",)


class SpatialBeams:
    """The line probes of a spatial strategy.

    Parameters
    ----------
    starts, directions : (k, 3) arrays
    travel : (k,) array or float
        How far each beam travels before it gives up (a miss).

    Examples
    --------
    The probes of a plan for the tetrahedron read, at the nominal pose, what the
    planner predicts; a mode other than ``swept`` is refused:

    >>> import numpy as np
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.strategy import plan_mesh
    >>> from sim.physics.mesh_scene import MeshScene
    >>> strategy = plan_mesh(Mesh.builtin("tetrahedron"), method="greedy")
    >>> beams = SpatialBeams.of(strategy)
    >>> predicted = [p.nominal_reading for p in strategy.probes]
    >>> with MeshScene(strategy.part) as scene:
    ...     readings = beams.read(scene)
    ...     beams.read(scene, "binary")
    Traceback (most recent call last):
    ...
    sim.errors.SimError: mode 'binary' is for planar parts; a spatial probe is one ray: use swept
    >>> len(beams), bool(np.allclose(readings, predicted, atol=1e-9))
    (12, True)
    """

    def __init__(self, starts, directions, travel) -> None:
        self.starts = np.asarray(starts, float).reshape(-1, 3)
        self.dirs = np.asarray(directions, float).reshape(-1, 3)
        self.travel = np.broadcast_to(np.asarray(travel, float), (len(self.starts),)).copy()

    @classmethod
    def of(cls, strategy) -> SpatialBeams:
        """Beams for a spatial strategy's probes: standoff plus twice the part's radius."""
        P = strategy.probes
        radius = strategy.part.radius
        return cls(
            [p.start for p in P],
            [p.direction for p in P],
            [beam_travel(p.nominal_reading, radius) for p in P],
        )

    def __len__(self) -> int:
        return len(self.starts)

    def in_part_frame(self, mesh, poses) -> SpatialBeams:
        """These beams for each pose, moved into the frame of ``mesh`` at its nominal pose.

        The part at ``(t, r)`` maps a nominal point ``q`` to ``c + t + Q(r)(q - c)``; the
        inverse maps a beam start ``p`` to ``c + Q^T (p - c - t)`` and a direction ``d``
        to ``Q^T d``.

        Returns
        -------
        SpatialBeams
            ``len(poses) * len(self)`` beams, pose-major.

        Examples
        --------
        Lifting the tetrahedron by 1 mm moves an upward beam 1 mm down in the part's
        frame; a quarter turn about z through the centroid (5, 5, 5) leaves a beam on
        the centroid's vertical unchanged:

        >>> import math
        >>> from planner.spatial.mesh import Mesh
        >>> beam = SpatialBeams([[5.0, 5.0, -50.0]], [[0.0, 0.0, 1.0]], 100.0)
        >>> poses = [[0, 0, 1.0, 0, 0, 0], [0, 0, 0, 0, 0, math.pi / 2]]
        >>> moved = beam.in_part_frame(Mesh.builtin("tetrahedron"), poses)
        >>> np.round(moved.starts, 9).tolist(), np.round(moved.dirs, 9).tolist()
        ([[5.0, 5.0, -51.0], [5.0, 5.0, -50.0]], [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
        """
        o = np.asarray(poses, float).reshape(-1, 6)
        c = np.asarray(mesh.centroid, float)
        Q = Rotation.from_rotvec(o[:, 3:]).as_matrix() if len(o) else np.zeros((0, 3, 3))
        rel = self.starts[None, :, :] - c - o[:, None, :3]
        # Q^T v for each pose: v @ Q (row vectors).
        starts = c + np.einsum("bki,bij->bkj", rel, Q)
        dirs = np.einsum("ki,bij->bkj", self.dirs, Q)
        travel = np.broadcast_to(self.travel, (len(o), len(self)))
        return SpatialBeams(starts.reshape(-1, 3), dirs.reshape(-1, 3), travel.reshape(-1))

    def read(self, scene, mode: str = "swept") -> np.ndarray:
        """Noise-free readings in ``scene`` as it stands: distance to the first hit."""
        if mode not in SPATIAL_MODES:
            raise SimError(
                f"mode {mode!r} is for planar parts; a spatial probe is one ray: use swept"
            )
        return BulletCaster(scene).cast(self.starts, self.dirs, self.travel).readings

    def read_many(self, scene, poses, mode: str = "swept") -> np.ndarray:
        """Noise-free readings (B, k) with the part at each of B poses (6-D displacements).

        The scene's part is put (and left) at its nominal pose.

        Examples
        --------
        >>> from planner.spatial.mesh import Mesh
        >>> from sim.physics.mesh_scene import MeshScene
        >>> beam = SpatialBeams([[5.0, 5.0, -50.0]], [[0.0, 0.0, 1.0]], 100.0)
        >>> with MeshScene(Mesh.builtin("tetrahedron")) as scene:
        ...     r = beam.read_many(scene, [[0.0] * 6, [0, 0, 1.0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0]])
        >>> np.round(r, 9).tolist()  # lifted: 1 further; slid along x: the base still
        [[50.0], [51.0], [50.0]]
        """
        o = np.asarray(poses, float).reshape(-1, 6)
        scene.set_pose(np.zeros(6))
        if not len(o):
            return np.zeros((0, len(self)))
        return self.in_part_frame(scene.mesh, o).read(scene, mode).reshape(len(o), len(self))

    def read_crossings(self, scene, max_changes: int = 256) -> list[np.ndarray]:
        """Every entry and exit along each beam's travel (the scene as it stands).

        A ray that starts inside the part reports the wall it leaves through, so each
        beam is cast again from just past its last change until it runs out of travel.

        Returns
        -------
        list of numpy.ndarray
            Per beam, the distances of its state changes from the start, ascending.
        """
        step = 1e-7 * scene.mesh.radius  # past the wall just hit, far below any eps
        return BulletCaster(scene).crossings(self.starts, self.dirs, self.travel, step, max_changes)
