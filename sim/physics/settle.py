"""True poses from physics: the part dropped onto the table by a feeder and let settle.

The beams need the exact concave mesh of :class:`sim.physics.scene.Scene`, but a static mesh
cannot move; dynamics need convex pieces. So a second, dynamic world holds a convex
decomposition of the same prism (triangles of the outline merged while they stay
convex, Hertel-Mehlhorn), is dropped from a feeder height with a random horizontal push
and spin, and its settled planar pose is read back and handed to the beam scene.

Compound shapes cannot help here: ``createCollisionShapeArray`` takes no mesh vertices
and silently keeps only 16 children. Each convex piece is its own link on a fixed joint
to the base, whose frame is the part's centroid.

Units are the part's (millimetres for the built-ins): gravity is
:func:`sim.defaults.gravity` of the part's units, 9806.65 mm/s^2 for millimetres.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from planner.core.displacement import norm_values
from planner.planar.part import Part
from sim.defaults import gravity
from sim.physics.scene import _quiet_stdout, import_pybullet

__all__ = ["convex_pieces", "Settler"]


def convex_pieces(part: Part) -> list[np.ndarray]:
    """Convex polygons (centroid frame, CCW) covering the outline exactly.

    Constrained Delaunay triangles are merged across shared diagonals while the union
    stays convex; the result has at most 4x the minimum number of convex pieces.

    Parameters
    ----------
    part : Part

    Returns
    -------
    list of numpy.ndarray, each (n_i, 2)
        The pieces' vertices relative to the part's centroid, counter-clockwise, no
        closing repeat.

    Examples
    --------
    The L-bracket splits into two convex pieces that tile it:

    >>> import shapely
    >>> from planner import Part
    >>> part = Part.builtin("l-bracket")
    >>> pieces = convex_pieces(part)
    >>> len(pieces), round(sum(shapely.Polygon(p).area for p in pieces), 9) == part.area
    (2, True)
    >>> all(shapely.Polygon(p).convex_hull.area <= shapely.Polygon(p).area + 1e-9 for p in pieces)
    True
    """
    v2 = part.vertices - part.centroid
    pieces = [
        shapely.Polygon(t.exterior.coords)
        for t in shapely.constrained_delaunay_triangles(shapely.Polygon(v2)).geoms
    ]
    merged = True
    while merged:
        merged = False
        tree = shapely.STRtree(pieces)
        for i, j in zip(*tree.query(pieces, predicate="touches"), strict=True):
            if i >= j:
                continue
            shared = pieces[i].intersection(pieces[j])
            if shared.geom_type != "LineString":
                continue  # touching at a point only
            union = shapely.union(pieces[i], pieces[j]).simplify(0)
            if union.geom_type == "Polygon" and union.convex_hull.area <= union.area * (1 + 1e-9):
                pieces = [p for k, p in enumerate(pieces) if k not in (i, j)] + [union]
                merged = True
                break
    out = []
    for p in pieces:
        p = shapely.orient_polygons(p)
        out.append(np.asarray(p.exterior.coords)[:-1])
    return out


class Settler:
    """A dynamic pybullet world that drops the part and reports where it comes to rest.

    Parameters
    ----------
    part : Part
    thickness : float
        Prism height (the beam scene's).
    height : float, optional
        Feeder drop height above the table; default one thickness.
    friction : float
        Coulomb friction of part and table.

    Examples
    --------
    The L-bracket dropped by the feeder settles inside the sigma-ball, and flat (a
    planar pose):

    >>> import numpy as np
    >>> from planner import Part
    >>> from sim.defaults import thickness
    >>> part = Part.builtin("l-bracket")
    >>> settler = Settler(part, thickness(part.radius))
    >>> pose = settler.settled_pose(np.random.default_rng(0), sigma=0.5)
    >>> settler.close()
    >>> settler.n_pieces, pose.shape, bool(np.linalg.norm(pose * [1, 1, part.radius]) <= 0.5)
    (2, (3,), True)
    """

    def __init__(
        self, part: Part, thickness: float, height: float | None = None, friction: float = 0.5
    ):
        pybullet, bullet_client = import_pybullet()

        self.part = part
        self.thickness = float(thickness)
        self.height = float(height) if height else self.thickness
        self.friction = friction
        with _quiet_stdout():
            self.client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self._closed = False
        c = self.client
        self.gravity = gravity(part.units)
        c.setGravity(0, 0, -self.gravity)
        c.setTimeStep(1.0 / 480.0)
        plane = c.createCollisionShape(pybullet.GEOM_PLANE)
        self.table = c.createMultiBody(0, plane)
        c.changeDynamics(self.table, -1, lateralFriction=friction)
        self.body = self._build(pybullet)

    def _build(self, pybullet) -> int:
        c = self.client
        pieces = convex_pieces(self.part)
        h = self.thickness

        def shape(piece: np.ndarray) -> int:
            # A mesh without indices is its convex hull: exactly right for a convex piece.
            k = len(piece)
            prism = np.vstack(
                [np.column_stack([piece, np.zeros(k)]), np.column_stack([piece, np.full(k, h)])]
            )
            return c.createCollisionShape(pybullet.GEOM_MESH, vertices=prism.tolist())

        density = 1e-3  # any uniform density will do: only the settled pose is read
        masses = [density * h * shapely.Polygon(p).area for p in pieces]
        shapes = [shape(p) for p in pieces]
        # The base frame is the centroid (pose conventions); one fixed link per piece
        # after the first, since compound shapes cannot hold convex meshes here.
        n_links = len(pieces) - 1
        body = c.createMultiBody(
            baseMass=masses[0],
            baseCollisionShapeIndex=shapes[0],
            basePosition=[*self.part.centroid, self.height],
            linkMasses=masses[1:],
            linkCollisionShapeIndices=shapes[1:],
            linkVisualShapeIndices=[-1] * n_links,
            linkPositions=[[0, 0, 0]] * n_links,
            linkOrientations=[[0, 0, 0, 1]] * n_links,
            linkInertialFramePositions=[
                [*shapely.Polygon(p).centroid.coords[0], h / 2] for p in pieces[1:]
            ],
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n_links,
            linkParentIndices=[0] * n_links,
            linkJointTypes=[pybullet.JOINT_FIXED] * n_links,
            linkJointAxis=[[0, 0, 1]] * n_links,
        )
        for link in range(-1, n_links):
            c.changeDynamics(body, link, lateralFriction=self.friction)
        return body

    @property
    def n_pieces(self) -> int:
        """Convex pieces in the dynamic body."""
        return len(convex_pieces(self.part))

    def drop(
        self, rng: np.random.Generator, push: float, spin: float, steps: int = 720
    ) -> np.ndarray:
        """Drop from the feeder with a random push; return the settled (x, y, theta).

        Parameters
        ----------
        rng : numpy.random.Generator
        push : float
            Largest horizontal speed (part units per second) given at release.
        spin : float
            Largest yaw rate (radians per second) at release.
        steps : int
            Simulation steps (1/480 s each) before the pose is read.

        Examples
        --------
        Without a push the rectangle lands where it was released; with a push of
        50 mm/s it slides, then friction stops it:

        >>> import numpy as np
        >>> from planner import Part
        >>> from sim.defaults import thickness
        >>> part = Part.builtin("rectangle")
        >>> settler = Settler(part, thickness(part.radius))
        >>> still = settler.drop(np.random.default_rng(0), push=0.0, spin=0.0)
        >>> pushed = settler.drop(np.random.default_rng(0), push=50.0, spin=0.0)
        >>> settler.close()
        >>> bool(np.abs(still).max() < 1e-3), bool(np.hypot(*pushed[:2]) > 0.1)
        (True, True)
        """
        c = self.client
        yaw0 = 0.0
        c.resetBasePositionAndOrientation(
            self.body,
            [*self.part.centroid, self.height],
            [0, 0, math.sin(yaw0 / 2), math.cos(yaw0 / 2)],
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
        # Planar pose: yaw about z (the part lies flat; roll and pitch are ~0).
        yaw = math.atan2(
            2 * (quat[3] * quat[2] + quat[0] * quat[1]), 1 - 2 * (quat[1] ** 2 + quat[2] ** 2)
        )
        return np.array([pos[0] - self.part.centroid[0], pos[1] - self.part.centroid[1], yaw])

    def settled_pose(
        self, rng: np.random.Generator, sigma: float, norm: str = "2", tries: int = 50
    ) -> np.ndarray:
        """A settled pose inside the sigma-ball (poses outside are rejected and redrawn).

        The push and spin scale with sigma so that most drops land inside the ball.

        Raises
        ------
        RuntimeError
            No drop out of ``tries`` landed within sigma.

        Examples
        --------
        >>> import numpy as np
        >>> from planner import Part
        >>> part = Part.builtin("rectangle")
        >>> settler = Settler(part, 5.0)
        >>> pose = settler.settled_pose(np.random.default_rng(0), sigma=0.3, norm="inf")
        >>> bool(np.abs(pose * [1, 1, part.radius]).max() <= 0.3)
        True
        >>> settler.settled_pose(np.random.default_rng(0), sigma=1e-9, tries=2)
        Traceback (most recent call last):
        ...
        RuntimeError: no drop of 2 landed within sigma=1e-09
        >>> settler.close()
        """
        R = self.part.radius
        g = self.gravity
        # At the largest push the part travels v t_fall in the air, then slides
        # v^2 / (2 mu g): set that to sigma / 2 and solve the quadratic for v.
        t_fall = math.sqrt(2 * self.height / g)
        mu_g = self.friction * g
        push = mu_g * (-t_fall + math.sqrt(t_fall**2 + sigma / mu_g))
        spin = push / R
        for _ in range(tries):
            o = self.drop(rng, push, spin)
            if norm_values(o * np.array([1, 1, R]), norm) <= sigma:
                return o
        raise RuntimeError(f"no drop of {tries} landed within sigma={sigma:g}")

    def close(self) -> None:
        """Disconnect; calling it again is harmless."""
        if not self._closed:
            self._closed = True
            self.client.disconnect()
