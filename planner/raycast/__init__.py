"""Ray casting behind one interface: ``cast(origins, directions) -> RayHits``.

:class:`RayCaster` is the protocol; the exact backends are :class:`PolygonCaster` (a
planar part's segments and arcs at a pose, and :func:`first_hit` for a bare polygon)
and :class:`TriangleCaster` (a mesh's triangles at a pose); ``sim.physics.raycast``
adds pybullet's ``rayTestBatch``. :func:`sample_ball` draws the poses rays are cast at.

Examples
--------
>>> import numpy as np
>>> from planner.planar.part import Part
>>> casters = [PolygonCaster(Part([[0.0, 0], [2, 0], [2, 2], [0, 2]])),
...            TriangleCaster([[0.0, 0, 0], [2, 0, 0], [0, 2, 0]], [[0, 1, 2]])]
>>> [c.cast(o, d).distance.tolist() for c, o, d in zip(
...     casters, [[[1.0, 5.0]], [[0.5, 0.5, 3.0]]], [[[0.0, -1.0]], [[0.0, 0.0, -1.0]]])]
[[3.0], [3.0]]
"""

from planner.raycast.base import RayCaster, RayHits, as_rays
from planner.raycast.polygon import PolygonCaster, first_hit
from planner.raycast.poses import sample_ball
from planner.raycast.triangles import TriangleCaster

__all__ = [
    "RayCaster",
    "RayHits",
    "as_rays",
    "PolygonCaster",
    "TriangleCaster",
    "first_hit",
    "sample_ball",
]
