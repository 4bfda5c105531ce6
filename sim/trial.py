"""One Monte Carlo trial: draw a true pose, read the beams in pybullet, estimate, score.

The score is the pose error ``||o_est - o_true||_m`` in the weighted metric, and its
ratio to Gamma at the estimate. A trial violates the bound when the error exceeds
``factor * Gamma``, with the linearization factor derived in
:func:`planner.estimate.linearization_factor` (not tuned).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from planner.displacement import norm_values
from planner.estimate import ReadingModel, estimate_many, linearization_factors
from planner.raycast import sample_ball
from sim.beams import Beams, NoiseModel
from sim.scene import Scene

__all__ = ["TrialRecord", "TrialRunner", "CSV_FIELDS", "POSE_MODES"]

POSE_MODES = ("uniform", "settle")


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
    engine : {"pybullet", "model"}
        Where readings come from: ray tests in the pybullet scene, or the exact numpy
        reading model (no scene; the baseline the simulation is checked against).
    pose : {"uniform", "settle"}
        True poses uniform in the sigma-ball, or dropped by a feeder and settled by
        pybullet (:mod:`sim.settle`), redrawn until inside the ball.
    """

    def __init__(
        self,
        strategy,
        noise: NoiseModel,
        mode: str = "swept",
        estimator: str = "consistent",
        engine: str = "pybullet",
        pose: str = "uniform",
    ):
        if engine not in ("pybullet", "model"):
            raise ValueError(f"engine must be 'pybullet' or 'model', got {engine!r}")
        if pose not in POSE_MODES:
            raise ValueError(f"pose must be one of {', '.join(POSE_MODES)}, got {pose!r}")
        self.pose_mode = pose
        self.strategy = strategy
        self.noise = noise
        self.mode = mode
        self.estimator = estimator
        self.engine = engine
        self.scene = Scene(strategy.part) if engine == "pybullet" else None
        self.beams = Beams.of(strategy)
        self.model = ReadingModel.of(strategy)
        self._settler = None

    def draw_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A true pose: uniform in the sigma-ball, or settled by physics inside it."""
        s = self.strategy
        if self.pose_mode == "uniform":
            return sample_ball(rng, 1, s.sigma, s.part.radius, s.norm)[0]
        if self._settler is None:
            from sim.settle import Settler

            thickness = self.scene.thickness if self.scene is not None else 0.2 * s.part.radius
            self._settler = Settler(s.part, thickness)
        return self._settler.settled_pose(rng, s.sigma, s.norm)

    def run(self, index: int, rng: np.random.Generator, pose=None) -> TrialRecord:
        """Run trial ``index`` with its own random stream (``pose``: force the true pose)."""
        return self.run_many([index], [rng], None if pose is None else [pose])[0]

    def run_many(self, indices, rngs, poses=None) -> list[TrialRecord]:
        """Run several trials, each on its own stream; estimation is batched across them.

        Each trial draws its true pose and then its noise from its own generator, in that
        order, so a trial's result does not depend on which others share its batch.
        """
        s = self.strategy
        truths, clean, noisy = [], [], []
        for j, rng in enumerate(rngs):
            o_true = self.draw_pose(rng) if poses is None else np.asarray(poses[j], float)
            if self.scene is None:
                r = self.model.readings(o_true)
            else:
                self.scene.set_pose(o_true)
                r = self.beams.read(self.scene, self.mode)
            truths.append(o_true)
            clean.append(r)
            noisy.append(self.noise.apply(r, rng))
        truths, clean = np.array(truths), np.array(clean)
        gaps = np.nanmax(np.abs(clean - self.model.readings(truths)), axis=1, initial=0.0)
        estimates = estimate_many(self.model, np.array(noisy), s.eps, s.norm, self.estimator)
        est_poses = np.array([e.pose for e in estimates])
        gammas = np.array([e.gamma for e in estimates])
        factors = linearization_factors(
            self.model,
            est_poses,
            gammas,
            np.array([e.used for e in estimates]),
            s.eps,
            s.norm,
            s.sigma + gammas,
        )
        w = np.array([1.0, 1.0, s.part.radius])
        errors = norm_values((est_poses - truths) * w, s.norm)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(np.isfinite(gammas) & (gammas > 0), errors / gammas, np.nan)
        out = []
        for j, (index, est) in enumerate(zip(indices, estimates, strict=True)):
            out.append(
                TrialRecord(
                    int(index),
                    *map(float, truths[j]),
                    *map(float, est.pose),
                    float(errors[j]),
                    est.gamma,
                    float(ratios[j]),
                    est.consistent,
                    float(factors[j]),
                    bool(errors[j] > factors[j] * est.gamma),
                    int((~est.used).sum()),
                    float(gaps[j]),
                )
            )
        return out

    def close(self) -> None:
        if self.scene is not None:
            self.scene.close()
        if self._settler is not None:
            self._settler.close()
