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

Every kind of plan runs through the same runner: what differs is the plan's world
(:func:`sim.worlds.world_for`: its scene, beams, reading model and settler) and its
pose space (the kind's coordinates: the pose columns of its rows, :mod:`sim.campaigns.rows`, and
the weights of the metric). A spatial plan
(:class:`planner.spatial.strategy.SpatialStrategy`) runs in a
:class:`sim.physics.mesh_scene.MeshScene` with 6-D poses ``(x, y, z, rx, ry, rz)`` (rotation
vectors in radians about the volume centroid, weighted by R in the metric).

A plan of fewer coordinates (``--dofs``) is scored on those: the estimator holds the
others at nominal (:class:`planner.estimation.held.HeldModel`) and the error leaves them
out. Its held coordinates move as its certificate allows
(:attr:`planner.plans.base.PlanBase.held_as`): unobservable ones anywhere in the ball,
known ones not at all (true poses uniform in the ball of the planned coordinates).

Trials run in blocks (:meth:`TrialRunner.run_block`): each trial draws its pose and
then its noise from its own generator, the beams of every trial in the block go to
pybullet in one ray batch, and estimation is batched; the result is a
:class:`TrialBlock` of columns, the shape ``trials.csv`` is written from.

Examples
--------
>>> import numpy as np
>>> from planner import Part, plan
>>> from sim.physics.beams import NoiseModel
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
from collections.abc import Sequence

import numpy as np

from planner.core.displacement import gamma, norm_values, per_probe_rows
from planner.core.pose import PLANAR_POSE, SPATIAL_POSE
from planner.estimation.adversary import adversary
from planner.estimation.estimate import estimate_batch
from planner.estimation.held import held_model
from planner.estimation.scaled import ScaledReadings
from sim.campaigns.rows import (
    BOOL_FIELDS,
    CSV_FIELDS,
    INT_FIELDS,
    TrialBlock,
    TrialRecord,
    _ratios,
    _violations,
    derived_flags,
    trial_fields,
    uniform_poses,
)
from sim.campaigns.subsets import PerSubset, distinct_sets
from sim.defaults import POSE_MODES
from sim.errors import SimError
from sim.physics.beams import MODES, NoiseModel
from sim.worlds import world_for

__all__ = [
    "TrialRecord",
    "POSE_COLUMNS",
    "trial_fields",
    "TrialBlock",
    "TrialRunner",
    "CSV_FIELDS",
    "INT_FIELDS",
    "BOOL_FIELDS",
    "POSE_MODES",
    "ENGINES",
    "bound_check",
    "derived_flags",
    "held_to",
    "plan_poses",
    "error_weights",
    "planned_gradients",
    "nominal_gammas",
    "uniform_poses",
]

#: Where readings come from: pybullet ray tests, or the exact numpy reading model.
ENGINES = ("pybullet", "model")
#: The pose coordinates by the dimension of the part (kept for scripts that index it so;
#: new code asks the plan's kind: ``planner.kinds.kind_of(plan).pose.coordinates``).
POSE_COLUMNS = {2: PLANAR_POSE.coordinates, 3: SPATIAL_POSE.coordinates}


def bound_check(
    strategy, used: np.ndarray, errors: np.ndarray, bounds: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Which trials break the certified bound, and the bound each one was held to.

    The bound is the finite-sigma certificate of the probes each trial read
    (:func:`planner.certificate.bound.certified_for_subsets`): it holds for the exact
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

    Examples
    --------
    A triangle's plan read in full by three trials; the third errs by more than its
    certificate, and a NaN error (no estimate) breaks it too:

    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> used = np.ones((3, s.count), bool)
    >>> errors = np.array([0.0, s.gamma_certified, 1.01 * s.gamma_certified])
    >>> bounds, bad = bound_check(s, used, errors)
    >>> bool((bounds == s.gamma_certified).all()), bad.tolist()
    (True, [False, False, True])
    >>> bound_check(s, used[:1], np.array([np.nan]))[1].tolist()
    [True]
    """
    if bounds is None:
        sets, inverse = distinct_sets(np.asarray(used, bool).reshape(len(errors), -1))
        bounds = held_to(strategy, sets)[inverse]
    return bounds, _violations(errors, bounds)


def held_to(strategy, sets: np.ndarray) -> np.ndarray:
    """The bound trials reading each set of probes are held to (see :func:`bound_check`).

    Parameters
    ----------
    strategy : planner.Strategy
    sets : (M, k) bool array

    Returns
    -------
    (M,) array
        The finite-sigma certificate of each set (Gamma of it where the plan has no
        certificate); ``inf`` where the set reads too few probes to bound the pose.

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> sets = np.ones((2, s.count), bool)
    >>> sets[1, 2:] = False  # two probes read: the pose is not bounded
    >>> b = held_to(s, sets)
    >>> bool(b[0] == s.gamma_certified), bool(b[0] >= s.gamma), float(b[1])
    (True, True, inf)
    """
    s = strategy
    if not s.certified:
        return nominal_gammas(s, sets)
    return world_for(s).subset_bound(s, sets)


def nominal_gammas(strategy, sets: np.ndarray) -> np.ndarray:
    """Gamma of each set of probes at the nominal gradients (``inf`` below 3 probes).

    Parameters
    ----------
    strategy : planner.Strategy
    sets : (M, k) bool array

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> sets = np.ones((2, s.count), bool)
    >>> sets[1, 2:] = False
    >>> g = nominal_gammas(s, sets)
    >>> bool(np.isclose(g[0], s.gamma)), float(g[1])
    (True, inf)
    """
    s = strategy
    G, n = planned_gradients(s)  # fewer readings than planned coordinates bound nothing
    # Each probe's own bound where it has one (planner.core.displacement.per_probe_rows).
    G = per_probe_rows(G, s.eps, getattr(s, "probe_eps", None))
    return np.array([gamma(G[m], s.eps, s.norm) if m.sum() >= n else np.inf for m in sets], float)


def plan_poses(rngs: Sequence[np.random.Generator], strategy, space) -> np.ndarray:
    """True poses uniform over what a plan bounds, one per generator (B, n): the sigma-ball
    of ``space``, or for a plan holding coordinates known (``--dofs``) the ball of the
    planned ones, the others nominal. Resume re-derives rows' poses with it.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from planner.kinds import PLANAR
    >>> s = plan(Part.resolve("l-bracket"), 0.3, 0.025, dofs="xy")
    >>> w = plan_poses([np.random.default_rng(i) for i in range(4)], s, PLANAR.pose)
    >>> w.shape, bool((w[:, 2] == 0).all())
    ((4, 3), True)
    """
    s = strategy
    if getattr(s, "held_as", None) == "known":
        # Known coordinates stay nominal: uniform in the planned coordinates' ball.
        planned = uniform_poses(rngs, s.sigma, s.part.radius, s.norm, space.subspace(s.dofs))
        return space.embed(planned, s.dofs)
    return uniform_poses(rngs, s.sigma, s.part.radius, s.norm, space)


def error_weights(strategy, space) -> np.ndarray:
    """Weights of a trial's error ``||(o_est - o_true) * weights||_m``: the pose metric's
    (1 for translations, R for rotations), 0 on coordinates the plan holds (``--dofs``):
    the error is over the planned coordinates. Re-derive a row's error with these.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from planner.kinds import PLANAR
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025, dofs="xy")
    >>> error_weights(s, PLANAR.pose).tolist()
    [1.0, 1.0, 0.0]
    """
    w = space.scale(strategy.part.radius)
    w[list(getattr(strategy, "held", ()))] = 0.0
    return w


def planned_gradients(strategy) -> tuple[np.ndarray, int]:
    """The gradients' columns of the coordinates a plan bounds, and how many there are.

    Examples
    --------
    >>> from planner import Part, plan
    >>> G, n = planned_gradients(plan(Part.resolve("triangle"), 0.3, 0.025, dofs="xy"))
    >>> G.shape[1], n
    (2, 2)
    """
    G = strategy.gradients
    dofs = list(getattr(strategy, "dofs", range(G.shape[1])))
    return G[:, dofs], len(dofs)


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
        pybullet (:mod:`sim.physics.settle`), redrawn until inside the ball.

    Raises
    ------
    SimError
        An unknown mode, engine or pose mode.

    Examples
    --------
    The numpy engine (no pybullet scene) on the triangle's plan, one trial at a pose
    forced to the nominal one:

    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> runner = TrialRunner(s, NoiseModel(s.eps), engine="model")
    >>> r = runner.run(0, np.random.default_rng(0), pose=[0.0, 0.0, 0.0])
    >>> r.trial, r.missing, r.violation, bool(r.error <= s.gamma_certified)
    (0, 0, False, True)
    >>> bool(np.isclose(r.gamma, s.gamma)), runner.mesh_note
    (True, None)
    >>> runner.close()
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
        world = self._world = world_for(strategy)
        world.check_mode(mode)
        self.pose_mode = pose
        self.strategy = strategy
        self.noise = noise
        self.mode = mode
        self.estimator = estimator
        self.engine = engine
        #: The plan's pose space: the rows' pose columns and the metric's weights.
        self.space = world.kind.pose
        self.fields = trial_fields(self.space)
        self.names = self.space.coordinates
        #: What the plan does not plan (``--dofs``), and how it holds it.
        self.held = tuple(getattr(strategy, "held", ()))
        self.held_as = getattr(strategy, "held_as", None)
        if self.held_as == "known" and pose != "uniform":
            raise SimError(
                f"pose {pose!r} moves every coordinate, and this plan assumes "
                f"{', '.join(self.names[j] for j in self.held)} known: use pose uniform"
            )
        self.scene = world.scene(strategy.part) if engine == "pybullet" else None
        self.beams = world.beams(strategy)
        self.model = world.model(strategy)
        # The estimator fits the planned coordinates; the error is over them alone.
        self._fit_model = held_model(self.model, self.held)
        self._weights = error_weights(strategy, self.space)
        self._settler = None
        # Per set of probes read, computed once: Gamma at nominal, and the bound.
        self._gammas = PerSubset(functools.partial(nominal_gammas, strategy))
        self._bounds = PerSubset(functools.partial(held_to, strategy))

    def draw_poses(self, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """True poses (B, n), pose b drawn from ``rngs[b]`` as :meth:`draw_pose` would."""
        s = self.strategy
        if self.held_as == "known" or self.pose_mode == "uniform":
            return plan_poses(rngs, s, self.space)
        return np.array([self.draw_pose(rng) for rng in rngs], float).reshape(-1, len(self.names))

    def draw_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A true pose: uniform in the sigma-ball, or settled by physics inside it."""
        s = self.strategy
        if self.pose_mode == "uniform":
            return self.draw_poses([rng])[0]
        if self._settler is None:
            self._settler = self._world.settler(s.part, self.scene)
        return self._settler.settled_pose(rng, s.sigma, s.norm)

    def run(self, index: int, rng: np.random.Generator, pose=None) -> TrialRecord:
        """Run trial ``index`` with its own random stream (``pose``: force the true pose)."""
        return self.run_many([index], [rng], None if pose is None else [pose])[0]

    def run_many(self, indices, rngs, poses=None) -> list[TrialRecord]:
        """:meth:`run_block` as a list of records."""
        return self.run_block(indices, rngs, poses).records()

    def readings(self, poses: np.ndarray) -> np.ndarray:
        """Noise-free readings (B, k) at true poses (B, n), in one ray batch."""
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
            truths = np.asarray(poses, float).reshape(-1, len(self.names))
        clean = self.readings(truths)
        noisy = self.noise.apply_many(clean, rngs)
        gaps = np.nanmax(np.abs(clean - self.model.readings(truths)), axis=1, initial=0.0)
        if self.noise.kind == "adversarial":
            noisy, est_poses, consistent = self._adversary(truths, clean)
            gammas = np.full(len(truths), s.gamma)
            used = np.ones(noisy.shape, bool)
        else:
            model, read = self._fit_model, noisy  # the planned coordinates only
            scale = s.eps / getattr(s, "probe_eps", s.eps)
            if not np.all(scale == 1.0):  # probes with their own bounds (fitted curves)
                model = ScaledReadings(self._fit_model, scale)
                read = model.scale_readings(noisy)
            est = estimate_batch(
                model, read, s.eps, s.norm, self.estimator, sigma=s.sigma, gamma=False
            )
            est_poses, used, consistent = est.poses, est.used, est.consistent
            gammas = self.nominal_gammas(used)
        errors = norm_values((est_poses - truths) * self._weights, s.norm)
        bounds, violations = bound_check(s, used, errors, self._bounds(used))
        injected = np.where(np.isnan(noisy) | np.isnan(clean), 0.0, np.abs(noisy - clean))
        outside = (injected > s.eps).any(axis=1)
        ratios = _ratios(errors, gammas)
        pose_cols = {f"{k}_true": truths[:, i] for i, k in enumerate(self.names)}
        pose_cols.update({f"{k}_est": est_poses[:, i] for i, k in enumerate(self.names)})
        return TrialBlock(
            {
                "trial": np.asarray(indices, np.int64),
                **pose_cols,
                "error": errors,
                "gamma": gammas,
                "ratio": ratios,
                "consistent": consistent,
                "gamma_certified": bounds,
                "outside_noise": outside,
                "violation": violations,
                "missing": (~used).sum(axis=1),
                "model_gap": gaps,
            },
            self.fields,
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

    @property
    def mesh_note(self) -> str | None:
        """What mesh the pybullet scene used (None for the numpy engine)."""
        return None if self.scene is None else self.scene.mesh_note

    def _adversary(self, truths: np.ndarray, clean: np.ndarray):
        """The thesis's adversary: readings within eps of pybullet's, and the estimate
        that explains them within eps as far from the truth as S allows."""
        s = self.strategy
        # The witness is over the planned coordinates: a motion of the held ones is none.
        w = self.space.embed(s.witness().weighted, getattr(s, "dofs", range(self.space.dim)))
        model = self._fit_model
        noisy, est = adversary(model, truths, clean, s.eps, s.sigma, s.norm, w)
        residual = np.abs(model.readings(est) - noisy).max(axis=1)
        return noisy, est, residual <= s.eps * (1.0 + 1e-9)

    def close(self) -> None:
        """Disconnect the scene and the settling world; calling it again is harmless."""
        if self.scene is not None:
            self.scene.close()
        if self._settler is not None:
            self._settler.close()
