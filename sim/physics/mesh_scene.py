"""The pybullet scene of a spatial part: the mesh as a static concave body at an SE(3) pose.

:class:`MeshScene` holds the part's triangles *with their indices*
(``GEOM_MESH`` + ``GEOM_FORCE_CONCAVE_TRIMESH``): a mesh given without indices silently
becomes its convex hull, which would read pockets and re-entrant faces as solid. The
body's frame is the volume centroid, so a displacement ``(x, y, z, rx, ry, rz)`` rotates
about the centroid by the rotation vector, then translates, exactly as
:meth:`planner.spatial.mesh.Mesh.transformed` does.

Kept zero-area slivers (``slivers="keep"``) are left out of the pybullet mesh: they add
no surface, and a triangle without a normal is not something to hand a ray test.

There is no table in this scene: a spatial probe may come from below the part, and a
plane under it would break that beam first. Settled poses come from
:mod:`sim.physics.spatial_settle`, which has its own table.

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> with MeshScene(Mesh.builtin("tetrahedron")) as scene:
...     scene.set_pose([0.1, 0.0, 0.0, 0.0, 0.0, 0.02])
...     scene.pose().round(12).tolist()
[0.1, 0.0, 0.0, 0.0, 0.0, 0.02]
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from planner.spatial.mesh import Mesh
from sim.physics.scene import BulletWorld

__all__ = ["MeshScene", "scene_mesh"]


def scene_mesh(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, str]:
    """Vertices (centroid frame), triangle indices and a note of what the scene holds.

    Examples
    --------
    >>> v, f, note = scene_mesh(Mesh.builtin("tetrahedron"))
    >>> v.shape, f.shape, note
    ((4, 3), (4, 3), 'the mesh as it is: 4 triangles, 4 vertices')
    """
    verts = mesh.vertices - mesh.centroid
    keep = ~np.asarray(mesh.degenerate, bool)
    faces = mesh.faces[keep]
    note = f"the mesh as it is: {len(faces)} triangles, {len(verts)} vertices"
    if not keep.all():
        note += f" ({int((~keep).sum())} zero-area slivers left out)"
    return verts, faces, note


class MeshScene(BulletWorld):
    """A headless pybullet world holding one mesh part as a static concave body.

    Parameters
    ----------
    mesh : planner.spatial.mesh.Mesh
    gui : bool
        Open a window (needs a display); DIRECT mode otherwise.

    Attributes
    ----------
    mesh_note : str
        What mesh the scene used (for the summary).

    Examples
    --------
    A ray up the tetrahedron's centroid line (x = y = 5 mm) enters through the base
    z = 0 and leaves through the slanted face x + y + z = 20, at z = 10; lifting the
    part by 1 mm moves the entry by 1 mm:

    >>> import numpy as np
    >>> from planner.spatial.mesh import Mesh
    >>> from sim.physics.spatial_beams import SpatialBeams
    >>> beam = SpatialBeams([[5.0, 5.0, -50.0]], [[0.0, 0.0, 1.0]], 100.0)
    >>> with MeshScene(Mesh.builtin("tetrahedron")) as scene:
    ...     crossings = beam.read_crossings(scene)[0]
    ...     scene.set_pose([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    ...     lifted = beam.read(scene)
    ...     note = scene.mesh_note
    >>> np.round(crossings, 9).tolist(), round(float(lifted[0]), 9), note
    ([50.0, 60.0], 51.0, 'the mesh as it is: 4 triangles, 4 vertices')
    """

    def __init__(self, mesh: Mesh, gui: bool = False) -> None:
        super().__init__(gui)
        pybullet = self._pb
        self.mesh = mesh
        self.part = mesh  # what the beams ask for (units, radius), as for planar scenes
        verts, faces, self.mesh_note = scene_mesh(mesh)
        shape = self.client.createCollisionShape(
            pybullet.GEOM_MESH,
            vertices=verts.tolist(),
            indices=faces.ravel().astype(int).tolist(),
            flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
        )
        self._centroid = mesh.centroid
        self.part_id = self.client.createMultiBody(0, shape, basePosition=self._centroid.tolist())
        self._pose = np.zeros(6)

    def set_pose(self, displacement) -> None:
        """Place the part at ``(x, y, z, rx, ry, rz)`` from nominal (rotation vector, rad).

        Raises
        ------
        ValueError
            Not 6 numbers.

        Examples
        --------
        >>> from planner.spatial.mesh import Mesh
        >>> with MeshScene(Mesh.builtin("tetrahedron")) as scene:
        ...     scene.set_pose([0.0, 0.0, 0.1])
        Traceback (most recent call last):
        ...
        ValueError: a spatial displacement has 6 numbers, got 3
        """
        d = np.asarray(displacement, float).ravel()
        if d.shape != (6,):
            raise ValueError(f"a spatial displacement has 6 numbers, got {d.size}")
        quat = Rotation.from_rotvec(d[3:]).as_quat()  # (x, y, z, w), pybullet's order
        self.client.resetBasePositionAndOrientation(
            self.part_id, (self._centroid + d[:3]).tolist(), quat.tolist()
        )
        self._pose = d.copy()

    def pose(self) -> np.ndarray:
        """The part's displacement from nominal, read back from pybullet."""
        pos, quat = self.client.getBasePositionAndOrientation(self.part_id)
        r = Rotation.from_quat(quat).as_rotvec()
        return np.concatenate([np.asarray(pos) - self._centroid, r])
