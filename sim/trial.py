"""Monte Carlo trials: draw true poses, read the beams in pybullet, estimate, score.

The score is the pose error ``||o_est - o_true||_m`` in the weighted metric, and its
ratio to Gamma. Whether a trial breaks the bound is decided in one place,
:func:`bound_check`: the finite-sigma certificate of the probes read.

The ``gamma`` column is Gamma of the probes the trial read *at the nominal gradients*
(the plan's ``gamma`` when every probe is read), one value per distinct set of probes
read, computed once (:meth:`TrialRunner.nominal_gammas`); ``ratio`` is the error over
it. Before this, both were taken at each trial's estimate, which re-enumerated S per
trial for a number that differs from the nominal one only at first order in the pose
(a few percent at most on the built-ins) and that no verdict used.

Trials run in blocks (:meth:`TrialRunner.run_block`): each trial draws its pose and
then its noise from its own generator, the beams of every trial in the block go to
pybullet in one ray batch, and estimation is batched; the result is a
:class:`TrialBlock` of columns, the shape ``trials.csv`` is written from.

Examples
--------
>>> import numpy as np
>>> from planner import Part, plan
>>> from sim.beams import NoiseModel
>>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
>>> runner = TrialRunner(s, NoiseModel(s.eps))
>>> rngs = [np.random.default_rng(np.random.SeedSequence(0, spawn_key=(i,))) for i in range(3)]
>>> block = runner.run_block([0, 1, 2], rngs)
>>> len(block), block["trial"].tolist(), bool(block["violation"].any())
(3, [0, 1, 2], False)
>>> runner.close()
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np

from planner.adversary import adversary
from planner.certificate import certified_for_subsets
from planner.displacement import gamma, norm_values, parse_norm
from planner.estimate import ReadingModel, estimate_batch
from planner.raycast import sample_ball
from sim.beams import MODES, Beams, NoiseModel
from sim.defaults import POSE_MODES, thickness
from sim.errors import SimError
from sim.scene import Scene
from sim.subsets import PerSubset, distinct_sets

__all__ = [
    "TrialRecord",
    "TrialBlock",
    "TrialRunner",
    "CSV_FIELDS",
    "INT_FIELDS",
    "BOOL_FIELDS",
    "POSE_MODES",
    "ENGINES",
    "bound_check",
    "held_to",
    "nominal_gammas",
    "uniform_poses",
]

#: Where readings come from: pybullet ray tests, or the exact numpy reading model.
ENGINES = ("pybullet", "model")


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
    gamma_certified: float
    outside_noise: bool
    violation: bool
    missing: int
    model_gap: float

    def row(self) -> dict:
        """The record as a ``{column: value}`` dict."""
        return asdict(self)


#: Columns of ``trials.csv``: the record's fields, in order.
CSV_FIELDS = [f.name for f in fields(TrialRecord)]
#: Column dtypes (everything else is float).
#: The integer and boolean columns of ``trials.csv`` (the others are floats).
INT_FIELDS = ("trial", "missing")
BOOL_FIELDS = ("consistent", "outside_noise", "violation")


def _dtype(name: str):
    return np.int64 if name in INT_FIELDS else bool if name in BOOL_FIELDS else np.float64


class TrialBlock:
    """Trials as columns: one numpy array per ``trials.csv`` field, all of one length.

    Parameters
    ----------
    columns : mapping of str to array_like
        Every name in :data:`CSV_FIELDS`; values are converted to the column's dtype.

    Examples
    --------
    >>> b = TrialBlock.empty()
    >>> len(b), b["ratio"].dtype.name
    (0, 'float64')
    """

    def __init__(self, columns: Mapping[str, np.ndarray]) -> None:
        self.columns = {k: np.asarray(columns[k], _dtype(k)).reshape(-1) for k in CSV_FIELDS}
        sizes = {len(v) for v in self.columns.values()}
        if len(sizes) > 1:
            raise ValueError(f"columns of different lengths {sorted(sizes)}")

    @classmethod
    def empty(cls) -> TrialBlock:
        """A block of no trials."""
        return cls({k: np.zeros(0) for k in CSV_FIELDS})

    def __len__(self) -> int:
        return len(self.columns["trial"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def take(self, mask) -> TrialBlock:
        """The trials selected by a boolean mask or an index array."""
        return TrialBlock({k: v[mask] for k, v in self.columns.items()})

    def records(self) -> list[TrialRecord]:
        """One :class:`TrialRecord` per trial (plain Python values)."""
        cols = [self.columns[k].tolist() for k in CSV_FIELDS]
        return [TrialRecord(*vals) for vals in zip(*cols, strict=True)]


def bound_check(
    strategy, used: np.ndarray, errors: np.ndarray, bounds: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Which trials break the certified bound, and the bound each one was held to.

    The bound is the finite-sigma certificate of the probes each trial read
    (:func:`planner.certificate.certified_for_subsets`): it holds for the exact
    readings, so any excess is a violation, whatever its cause (readings outside the
    noise model, a bad plan, a bug). It never switches itself off: where no
    certificate closes, trials are held to Gamma of the probes read, and the campaign
    reports that it has no certificate (exit code 3).

    Parameters
    ----------
    strategy : planner.Strategy
    used : (B, k) bool array
        Which probes each trial read.
    errors : (B,) array
        Weighted pose errors.
    bounds : (B,) array, optional
        :func:`held_to` of ``used``, when the caller has it (a runner caches it per set
        of probes read).

    Returns
    -------
    bounds, violations : (B,) arrays
    """
    if bounds is None:
        sets, inverse = distinct_sets(np.asarray(used, bool).reshape(len(errors), -1))
        bounds = held_to(strategy, sets)[inverse]
    # A NaN error (no estimate) breaks a finite bound; too few readings to bound the
    # pose (inf) promise nothing, and the summary counts those trials apart.
    violations = np.isfinite(bounds) & ~(errors <= bounds)
    return bounds, violations


def held_to(strategy, sets: np.ndarray) -> np.ndarray:
    """The bound trials reading each set of probes are held to (see :func:`bound_check`).

    Parameters
    ----------
    strategy : planner.Strategy
    sets : (M, k) bool array
    """
    s = strategy
    if s.certified:
        return certified_for_subsets(s, sets)
    return nominal_gammas(s, sets)


def nominal_gammas(strategy, sets: np.ndarray) -> np.ndarray:
    """Gamma of each set of probes at the nominal gradients (``inf`` below 3 probes).

    Parameters
    ----------
    strategy : planner.Strategy
    sets : (M, k) bool array
    """
    s = strategy
    return np.array(
        [gamma(s.gradients[m], s.eps, s.norm) if m.sum() >= 3 else np.inf for m in sets], float
    )


def uniform_poses(
    rngs: Sequence[np.random.Generator], sigma: float, radius: float, norm: str = "2"
) -> np.ndarray:
    """``sample_ball(rng, 1, sigma, radius, norm)[0]`` for each generator, stacked (B, 3).

    The same draws in the same order from each stream, with the arithmetic done once
    for all rows: the per-trial cost is the draws alone (a test holds the two equal).
    """
    norm = parse_norm(norm)
    if not len(rngs):
        return np.zeros((0, 3))
    if norm == "2":
        w = np.empty((len(rngs), 3))
        r = np.empty(len(rngs))
        for j, rng in enumerate(rngs):
            w[j] = rng.normal(size=3)
            r[j] = rng.random()
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        w *= (r ** (1 / 3))[:, None]
    elif norm == "inf":
        w = np.array([rng.uniform(-1, 1, 3) for rng in rngs])
    else:
        w = np.empty((len(rngs), 3))
        for j, rng in enumerate(rngs):
            e = rng.exponential(size=(1, 4))
            w[j] = (e[:, :3] / e.sum(axis=1, keepdims=True))[0]
            w[j] *= rng.choice([-1.0, 1.0], size=3)
    w *= sigma
    w[:, 2] /= radius
    return w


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

    Raises
    ------
    SimError
        An unknown mode, engine or pose mode.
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
        if engine not in ENGINES:
            raise SimError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
        if pose not in POSE_MODES:
            raise SimError(f"pose must be one of {', '.join(POSE_MODES)}, got {pose!r}")
        if mode not in MODES:
            raise SimError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        self.pose_mode = pose
        self.strategy = strategy
        self.noise = noise
        self.mode = mode
        self.estimator = estimator
        self.engine = engine
        self.scene = Scene(strategy.part) if engine == "pybullet" else None
        self.beams = Beams.of(strategy)
        self.model = ReadingModel.of(strategy)
        self._weights = np.array([1.0, 1.0, strategy.part.radius])
        self._settler = None
        # Per set of probes read, computed once: Gamma at nominal, and the bound.
        self._gammas = PerSubset(functools.partial(nominal_gammas, strategy))
        self._bounds = PerSubset(functools.partial(held_to, strategy))

    def draw_poses(self, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """True poses (B, 3), pose b drawn from ``rngs[b]`` as :meth:`draw_pose` would."""
        s = self.strategy
        if self.pose_mode == "uniform":
            return uniform_poses(rngs, s.sigma, s.part.radius, s.norm)
        return np.array([self.draw_pose(rng) for rng in rngs], float).reshape(-1, 3)

    def draw_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A true pose: uniform in the sigma-ball, or settled by physics inside it."""
        s = self.strategy
        if self.pose_mode == "uniform":
            return sample_ball(rng, 1, s.sigma, s.part.radius, s.norm)[0]
        if self._settler is None:
            from sim.settle import Settler

            h = self.scene.thickness if self.scene is not None else thickness(s.part.radius)
            self._settler = Settler(s.part, h)
        return self._settler.settled_pose(rng, s.sigma, s.norm)

    def run(self, index: int, rng: np.random.Generator, pose=None) -> TrialRecord:
        """Run trial ``index`` with its own random stream (``pose``: force the true pose)."""
        return self.run_many([index], [rng], None if pose is None else [pose])[0]

    def run_many(self, indices, rngs, poses=None) -> list[TrialRecord]:
        """:meth:`run_block` as a list of records."""
        return self.run_block(indices, rngs, poses).records()

    def readings(self, poses: np.ndarray) -> np.ndarray:
        """Noise-free readings (B, k) at true poses (B, 3), all in one ray batch."""
        if self.scene is None:
            return self.model.readings(poses)
        return self.beams.read_many(self.scene, poses, self.mode)

    def run_block(
        self, indices: Sequence[int], rngs: Sequence[np.random.Generator], poses=None
    ) -> TrialBlock:
        """Run several trials, each on its own stream; reading and estimation are batched.

        Each trial draws its true pose and then its noise from its own generator, in that
        order, so a trial's readings do not depend on which others share its block.
        """
        s = self.strategy
        if poses is None:
            truths = self.draw_poses(rngs)
        else:
            truths = np.asarray(poses, float).reshape(-1, 3)
        clean = self.readings(truths)
        noisy = self.noise.apply_many(clean, rngs)
        gaps = np.nanmax(np.abs(clean - self.model.readings(truths)), axis=1, initial=0.0)
        if self.noise.kind == "adversarial":
            noisy, est_poses, consistent = self._adversary(truths, clean)
            gammas = np.full(len(truths), s.gamma)
            used = np.ones(noisy.shape, bool)
        else:
            est = estimate_batch(
                self.model, noisy, s.eps, s.norm, self.estimator, sigma=s.sigma, gamma=False
            )
            est_poses, used, consistent = est.poses, est.used, est.consistent
            gammas = self.nominal_gammas(used)
        errors = norm_values((est_poses - truths) * self._weights, s.norm)
        bounds, violations = bound_check(s, used, errors, self._bounds(used))
        injected = np.where(np.isnan(noisy) | np.isnan(clean), 0.0, np.abs(noisy - clean))
        outside = (injected > s.eps).any(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(np.isfinite(gammas) & (gammas > 0), errors / gammas, np.nan)
        return TrialBlock(
            {
                "trial": np.asarray(indices, np.int64),
                "x_true": truths[:, 0],
                "y_true": truths[:, 1],
                "theta_true": truths[:, 2],
                "x_est": est_poses[:, 0],
                "y_est": est_poses[:, 1],
                "theta_est": est_poses[:, 2],
                "error": errors,
                "gamma": gammas,
                "ratio": ratios,
                "consistent": consistent,
                "gamma_certified": bounds,
                "outside_noise": outside,
                "violation": violations,
                "missing": (~used).sum(axis=1),
                "model_gap": gaps,
            }
        )

    def nominal_gammas(self, used: np.ndarray) -> np.ndarray:
        """Gamma of each trial's probes read, at the nominal gradients (the ``gamma`` column).

        One value per distinct set of probes read, computed once per runner: without
        dropout every trial reads every probe and the column is the plan's Gamma.
        ``inf`` below 3 readings (or where the probes read leave a direction free).

        Parameters
        ----------
        used : (B, k) bool array
        """
        return self._gammas(np.asarray(used, bool).reshape(-1, self.strategy.count))

    def _adversary(self, truths: np.ndarray, clean: np.ndarray):
        """The thesis's adversary: readings within eps of pybullet's, and the estimate
        that explains them within eps as far from the truth as S allows."""
        s = self.strategy
        w = s.witness().weighted
        noisy, est = adversary(self.model, truths, clean, s.eps, s.sigma, s.norm, w)
        residual = np.abs(self.model.readings(est) - noisy).max(axis=1)
        return noisy, est, residual <= s.eps * (1.0 + 1e-9)

    def close(self) -> None:
        """Disconnect the scene and the settling world; calling it again is harmless."""
        if self.scene is not None:
            self.scene.close()
        if self._settler is not None:
            self._settler.close()
