"""Settled true poses for spatial parts: the mesh dropped onto a table by pybullet.

The planar ``settle`` (:mod:`sim.physics.settle`) drops the extruded part from a feeder with a
random horizontal push and spin, lets it come to rest on the table, and keeps the
settled pose when it lies in the sigma-ball (redrawing otherwise). This is the same
experiment in 6-DOF, and what it means for a plan made at the nominal pose is:

- the user's frame has z up, and the nominal pose is a *resting* pose: the table is
  the plane ``z = min z`` of the part's vertices at nominal, gravity along ``-z``;
- each trial releases the part at its nominal orientation a feeder height above that
  pose, with a horizontal push and a spin about z scaled to sigma (as in the plane),
  and lets it come to rest; the true pose is the settled displacement
  ``(x, y, z, rx, ry, rz)`` from nominal, whatever pybullet made of it (sliding in x,
  y and spin in rz, and whatever rocking, bounce and contact penetration leave in z,
  rx, ry);
- a settled pose outside the sigma-ball is redrawn; if the part does not rest near
  its nominal pose at all (the nominal pose is not stable, so it tips onto another
  face), every drop lands outside and the trial is refused with a :class:`SimError`
  saying so: plan such a part at one of its resting poses.

Resting on a plane, a rigid body touches it only at points of its convex hull, and the
pose it rests in depends only on the hull and the centre of mass. So the dynamic body is
the convex hull of the mesh (pybullet's ``GEOM_MESH`` without indices), with its frame at
the volume centroid, which is where pybullet puts the centre of mass: the resting pose is
that of the real part; only the transient (hull inertia) differs. The collision margin is
set to a millionth of R, since Bullet's default margin is a length in whatever units the
mesh is in (0.04, the size of a part in metres).

Examples
--------
>>> import numpy as np
>>> from planner.spatial.mesh import Mesh
>>> with MeshSettler(Mesh.builtin("tetrahedron")) as st:
...     o = st.settled_pose(np.random.default_rng(0), sigma=0.5)
>>> o.shape, bool(np.linalg.norm(o[:3]) <= 0.5)
((6,), True)
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from planner.core.displacement import norm_values
from planner.spatial.mesh import Mesh
from sim.defaults import gravity
from sim.errors import SimError
from sim.physics.scene import BulletWorld

__all__ = ["MeshSettler", "DROP_HEIGHT_FACTOR", "MARGIN_FACTOR"]

#: The feeder releases the part this many radii R above its resting pose.
DROP_HEIGHT_FACTOR = 0.02
#: Collision margin of the dynamic hull and the table, as a fraction of R.
MARGIN_FACTOR = 1e-6


class MeshSettler(BulletWorld):
    """A dynamic pybullet world that drops a mesh part and reports where it rests.

    Parameters
    ----------
    mesh : planner.spatial.mesh.Mesh
    height : float, optional
        Feeder drop height above the resting pose; default ``DROP_HEIGHT_FACTOR * R``.
    friction : float
        Coulomb friction of part and table.

    Examples
    --------
    The tetrahedron rests on its base z = 0, so a drop lands back near its nominal
    pose; the 6-D pose metric weights the rotation vector by R:

    >>> import numpy as np
    >>> from planner.spatial.mesh import Mesh
    >>> mesh = Mesh.builtin("tetrahedron")
    >>> with MeshSettler(mesh) as settler:
    ...     pose = settler.settled_pose(np.random.default_rng(1), sigma=0.5)
    >>> w = np.array([1, 1, 1, mesh.radius, mesh.radius, mesh.radius])
    >>> pose.shape, bool(np.linalg.norm(pose * w) <= 0.5), round(settler.height, 4)
    ((6,), True, 0.3317)
    """

    def __init__(self, mesh: Mesh, height: float | None = None, friction: float = 0.5) -> None:
        super().__init__()
        pybullet = self._pb
        self.mesh = mesh
        R = mesh.radius
        self.height = float(height) if height else DROP_HEIGHT_FACTOR * R
        self.friction = friction
        self.gravity = gravity(mesh.units)
        c = self.client
        c.setGravity(0, 0, -self.gravity)
        c.setTimeStep(1.0 / 480.0)
        self._centroid = mesh.centroid
        z_table = float(mesh.vertices[:, 2].min())
        plane = c.createCollisionShape(pybullet.GEOM_PLANE)
        self.table = c.createMultiBody(0, plane, basePosition=[0.0, 0.0, z_table])
        hull = np.asarray(mesh.trimesh.convex_hull.vertices, float) - self._centroid
        shape = c.createCollisionShape(pybullet.GEOM_MESH, vertices=hull.tolist())
        self.body = c.createMultiBody(1.0, shape, basePosition=self._centroid.tolist())
        margin = MARGIN_FACTOR * R
        for body in (self.table, self.body):
            c.changeDynamics(body, -1, lateralFriction=friction, collisionMargin=margin)

    def drop(self, rng: np.random.Generator, push: float, spin: float, steps: int = 720):
        """Drop from the feeder with a random push; return the settled 6-D displacement."""
        c = self.client
        c.resetBasePositionAndOrientation(
            self.body, (self._centroid + [0.0, 0.0, self.height]).tolist(), [0, 0, 0, 1]
        )
        angle = rng.uniform(0, 2 * math.pi)
        speed = push * math.sqrt(rng.random())
        c.resetBaseVelocity(
            self.body,
            [speed * math.cos(angle), speed * math.sin(angle), 0.0],
            [0.0, 0.0, rng.uniform(-spin, spin)],
        )
        for _ in range(steps):
            c.stepSimulation()
        pos, quat = c.getBasePositionAndOrientation(self.body)
        r = Rotation.from_quat(quat).as_rotvec()
        return np.concatenate([np.asarray(pos) - self._centroid, r])

    def settled_pose(
        self, rng: np.random.Generator, sigma: float, norm: str = "2", tries: int = 50
    ) -> np.ndarray:
        """A settled pose inside the 6-D sigma-ball (poses outside are redrawn).

        The push and spin scale with sigma as in :meth:`sim.physics.settle.Settler.settled_pose`.

        Raises
        ------
        SimError
            No drop of ``tries`` came to rest within sigma of the nominal pose.
        """
        R = self.mesh.radius
        g = self.gravity
        t_fall = math.sqrt(2 * self.height / g)
        mu_g = self.friction * g
        push = mu_g * (-t_fall + math.sqrt(t_fall**2 + sigma / mu_g))
        spin = push / R
        w = np.array([1.0, 1.0, 1.0, R, R, R])
        worst = math.inf
        for _ in range(tries):
            o = self.drop(rng, push, spin)
            size = float(norm_values(o * w, norm))
            if size <= sigma:
                return o
            worst = min(worst, size)
        raise SimError(
            f"no drop of {tries} came to rest within sigma={sigma:g} of the nominal pose "
            f"(closest {worst:.3g} {self.mesh.units}): the nominal pose is not a resting "
            "pose on a table z = min z; plan the part at one of its resting poses"
        )
