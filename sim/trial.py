"""One Monte Carlo trial: draw a true pose, read the beams in pybullet, estimate, score.

The score is the pose error ``||o_est - o_true||_m`` in the weighted metric, and its
ratio to Gamma at the estimate. A trial violates the bound when the error exceeds
``factor * Gamma``, with the linearization factor derived in
:func:`planner.estimate.linearization_factor` (not tuned).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from planner.estimate import ReadingModel, estimate, linearization_factor, pose_error
from planner.raycast import sample_ball
from sim.beams import Beams, NoiseModel
from sim.scene import Scene

__all__ = ["TrialRecord", "TrialRunner", "CSV_FIELDS"]


@dataclass
class TrialRecord:
    """One row of ``trials.csv`` (pose displacements from nominal; theta in radians)."""

    trial: int
    x_true: float
    y_true: float
    theta_true: float
    x_est: float
    y_est: float
    theta_est: float
    error: float
    gamma: float
    ratio: float
    consistent: bool
    bound_factor: float
    violation: bool
    missing: int
    model_gap: float

    def row(self) -> dict:
        return asdict(self)


#: Columns of ``trials.csv``: the record's fields, in order.
CSV_FIELDS = [f.name for f in fields(TrialRecord)]


class TrialRunner:
    """Runs trials of one strategy in one scene (one per worker process).

    Parameters
    ----------
    strategy : planner.Strategy
    noise : NoiseModel
    mode : {"swept", "binary"}
    estimator : str
    """

    def __init__(
        self, strategy, noise: NoiseModel, mode: str = "swept", estimator: str = "minimax"
    ):
        self.strategy = strategy
        self.noise = noise
        self.mode = mode
        self.estimator = estimator
        self.scene = Scene(strategy.part)
        self.beams = Beams.of(strategy)
        self.model = ReadingModel.of(strategy)

    def draw_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A true pose uniform in the sigma-ball of the strategy's norm."""
        s = self.strategy
        return sample_ball(rng, 1, s.sigma, s.part.radius, s.norm)[0]

    def run(self, index: int, rng: np.random.Generator, pose=None) -> TrialRecord:
        """Run trial ``index`` with its own random stream."""
        s = self.strategy
        o_true = self.draw_pose(rng) if pose is None else np.asarray(pose, float)
        self.scene.set_pose(o_true)
        clean = self.beams.read(self.scene, self.mode)
        gap = (
            float(np.nanmax(np.abs(clean - self.model.readings(o_true))))
            if np.isfinite(clean).any()
            else np.nan
        )
        readings = self.noise.apply(clean, rng)
        est = estimate(self.model, readings, s.eps, s.norm, self.estimator)
        err = pose_error(est.pose, o_true, s.part.radius, s.norm)
        used = self.model.subset(est.used)
        factor = linearization_factor(used, est.pose, est.gamma, s.eps, s.norm, s.sigma + est.gamma)
        ratio = err / est.gamma if np.isfinite(est.gamma) and est.gamma > 0 else np.nan
        return TrialRecord(
            index,
            *map(float, o_true),
            *map(float, est.pose),
            err,
            est.gamma,
            ratio,
            est.consistent,
            factor,
            bool(err > factor * est.gamma),
            int((~est.used).sum()),
            gap,
        )

    def close(self) -> None:
        self.scene.close()
