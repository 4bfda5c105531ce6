"""How far pybullet's readings on a STEP solid's tessellation are from the exact model.

The simulation's body is the B-rep's tessellation (within its deflection of the faces);
the planner reads planes and cylinders exactly. :func:`measured_gap` casts the plan's
beams in pybullet at poses drawn in the sigma-ball and returns the largest difference
from the exact readings (measured, not assumed), for the run to say and to hold to
eps / 20.
"""

from __future__ import annotations

import numpy as np

from planner.kinds import SPATIAL
from sim.physics.mesh_scene import MeshScene
from sim.physics.spatial_beams import SpatialBeams

__all__ = ["measured_gap", "GAP_FRACTION"]

#: pybullet's readings must be within this fraction of eps of the exact model.
GAP_FRACTION = 1.0 / 20.0


def measured_gap(plan, n_poses: int = 200, seed: int = 0) -> float:
    """Largest |pybullet reading - exact reading| over the plan's probes at the nominal
    pose and ``n_poses`` poses uniform in the plan's sigma-ball (the 2-norm ball of the
    weighted coordinates, scaled for other norms by their largest rotation/translation).

    Parameters
    ----------
    plan : BrepStrategy (or any spatial plan: then the gap is 0 up to rounding)
    n_poses : int
    seed : int
    """
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n_poses, 6))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d *= rng.uniform(0, 1, size=(n_poses, 1)) ** (1 / 6) * plan.sigma
    d[:, 3:] /= plan.part.radius
    poses = np.vstack([np.zeros((1, 6)), d])
    exact = SPATIAL.reading_model(plan).readings(poses)
    with MeshScene(plan.part) as scene:
        bullet = SpatialBeams.of(plan).read_many(scene, poses)
    return float(np.nanmax(np.abs(bullet - exact)))
