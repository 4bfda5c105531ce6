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

Spatial plans (:class:`planner.spatial.strategy.SpatialStrategy`, ``dim == 3``) run through
the same runner: a :class:`sim.mesh_scene.MeshScene`, :class:`sim.spatial_beams.SpatialBeams`,
6-D poses ``(x, y, z, rx, ry, rz)`` (rotation vectors in radians about the volume
centroid, weighted by R in the metric) and the rows of :data:`SPATIAL_CSV_FIELDS`.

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

from planner.certificate.bound import certified_for_subsets, certified_gamma
from planner.core.displacement import gamma, norm_values, parse_norm
from planner.estimation.adversary import adversary
from planner.estimation.estimate import estimate_batch
from planner.planar.arc_model import reading_model_of
from planner.raycast import sample_ball
from sim.beams import MODES, Beams, NoiseModel
from sim.defaults import POSE_MODES, thickness
from sim.errors import SimError
from sim.scene import Scene
from sim.subsets import PerSubset, distinct_sets

__all__ = [
    "TrialRecord",
    "SpatialTrialRecord",
    "SPATIAL_CSV_FIELDS",
    "POSE_COLUMNS",
    "fields_for",
    "pose_dim",
    "scene_note",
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
    "nominal_gammas",
    "uniform_poses",
]

#: Where readings come from: pybullet ray tests, or the exact numpy reading model.
ENGINES = ("pybullet", "model")


@dataclass
class TrialRecord:
    """One row of ``trials.csv`` (pose displacements from nominal; theta in radians).

    Examples
    --------
    >>> import numpy as np
    >>> b = TrialBlock({k: np.arange(2) for k in CSV_FIELDS})
    >>> r = b.records()[1]
    >>> type(r).__name__, r.trial, r.error, r.consistent, list(r.row()) == CSV_FIELDS
    ('TrialRecord', 1, 1.0, True, True)
    """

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


@dataclass
class SpatialTrialRecord:
    """One row of a spatial ``trials.csv`` (6-D displacements; rotation vectors in radians).

    Examples
    --------
    >>> import numpy as np
    >>> cols = {k: np.zeros(1) for k in SPATIAL_CSV_FIELDS}
    >>> cols["rz_true"] = [0.01]
    >>> r = TrialBlock(cols).records()[0]
    >>> type(r).__name__, r.rz_true, r.row()["z_est"], len(r.row())
    ('SpatialTrialRecord', 0.01, 0.0, 22)
    """

    trial: int
    x_true: float
    y_true: float
    z_true: float
    rx_true: float
    ry_true: float
    rz_true: float
    x_est: float
    y_est: float
    z_est: float
    rx_est: float
    ry_est: float
    rz_est: float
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
#: Columns of a spatial plan's ``trials.csv``.
SPATIAL_CSV_FIELDS = [f.name for f in fields(SpatialTrialRecord)]
#: The pose coordinates of each dimension, as they prefix ``_true`` and ``_est``.
POSE_COLUMNS = {2: ("x", "y", "theta"), 3: ("x", "y", "z", "rx", "ry", "rz")}
_RECORDS = {2: TrialRecord, 3: SpatialTrialRecord}
#: The integer and boolean columns of ``trials.csv`` (the others are floats).
INT_FIELDS = ("trial", "missing")
BOOL_FIELDS = ("consistent", "outside_noise", "violation")


def pose_dim(strategy) -> int:
    """The dimension of a strategy's part: 2 (planar) or 3 (spatial, 6-DOF poses).

    A plan without a ``dim`` attribute (every planar one before spatial plans) is planar.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from planner import Part, plan
    >>> pose_dim(plan(Part.resolve("triangle"), 0.3, 0.025)), pose_dim(SimpleNamespace(dim=3))
    (2, 3)
    """
    return int(getattr(strategy, "dim", 2))


def scene_note(strategy) -> str:
    """What mesh the pybullet scene of ``strategy`` holds (``Scene.mesh_note``), without
    building the scene.

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> scene = Scene(s.part)
    >>> scene_note(s) == scene.mesh_note
    True
    >>> scene.close()
    """
    if pose_dim(strategy) == 3:
        from sim.mesh_scene import scene_mesh

        return scene_mesh(strategy.part)[2]
    from sim.scene import prism_note

    return prism_note(strategy.part)


def fields_for(dim: int) -> list[str]:
    """The ``trials.csv`` columns of plans of dimension ``dim`` (2 or 3).

    Examples
    --------
    >>> fields_for(3)[:7]
    ['trial', 'x_true', 'y_true', 'z_true', 'rx_true', 'ry_true', 'rz_true']
    """
    if dim not in _RECORDS:
        raise SimError(f"plans have dimension 2 or 3, got {dim!r}")
    return CSV_FIELDS if dim == 2 else SPATIAL_CSV_FIELDS


def _dtype(name: str):
    return np.int64 if name in INT_FIELDS else bool if name in BOOL_FIELDS else np.float64


class TrialBlock:
    """Trials as columns: one numpy array per ``trials.csv`` field, all of one length.

    Parameters
    ----------
    columns : mapping of str to array_like
        Every name in :data:`CSV_FIELDS` (or :data:`SPATIAL_CSV_FIELDS`); values are
        converted to the column's dtype.
    fields : list of str, optional
        The columns, in order; by default the spatial ones when ``columns`` has
        ``z_true``, the planar ones otherwise.

    Examples
    --------
    >>> b = TrialBlock.empty()
    >>> len(b), b["ratio"].dtype.name, TrialBlock.empty(dim=3).fields[3]
    (0, 'float64', 'z_true')
    """

    def __init__(self, columns: Mapping[str, np.ndarray], fields: list[str] | None = None) -> None:
        if fields is None:
            fields = SPATIAL_CSV_FIELDS if "z_true" in columns else CSV_FIELDS
        self.fields = list(fields)
        self.dim = 3 if self.fields == SPATIAL_CSV_FIELDS else 2
        self.columns = {k: np.asarray(columns[k], _dtype(k)).reshape(-1) for k in self.fields}
        sizes = {len(v) for v in self.columns.values()}
        if len(sizes) > 1:
            raise ValueError(f"columns of different lengths {sorted(sizes)}")

    @classmethod
    def empty(cls, dim: int = 2) -> TrialBlock:
        """A block of no trials (of plans of dimension ``dim``)."""
        f = fields_for(dim)
        return cls({k: np.zeros(0) for k in f}, f)

    @classmethod
    def concat(cls, blocks: Sequence[TrialBlock]) -> TrialBlock:
        """The trials of ``blocks`` (at least one, all of one layout), in order.

        Examples
        --------
        >>> b = TrialBlock({k: np.arange(2) for k in CSV_FIELDS})
        >>> TrialBlock.concat([b, b])["trial"].tolist()
        [0, 1, 0, 1]
        """
        f = blocks[0].fields
        return cls({k: np.concatenate([b.columns[k] for b in blocks]) for k in f}, f)

    def __len__(self) -> int:
        return len(self.columns["trial"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def take(self, mask) -> TrialBlock:
        """The trials selected by a boolean mask or an index array."""
        return TrialBlock({k: v[mask] for k, v in self.columns.items()}, self.fields)

    def records(self) -> list:
        """One :class:`TrialRecord` (or :class:`SpatialTrialRecord`) per trial."""
        cols = [self.columns[k].tolist() for k in self.fields]
        record = _RECORDS[self.dim]
        return [record(*vals) for vals in zip(*cols, strict=True)]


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


def _violations(errors: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    # A NaN error (no estimate) breaks a finite bound; too few readings to bound the
    # pose (inf) promise nothing, and the summary counts those trials apart.
    return np.isfinite(bounds) & ~(errors <= bounds)


def _ratios(errors: np.ndarray, gammas: np.ndarray) -> np.ndarray:
    # NaN where Gamma of the probes read is infinite (too few of them) or zero.
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(gammas) & (gammas > 0), errors / gammas, np.nan)


def derived_flags(block: TrialBlock) -> tuple[np.ndarray, np.ndarray]:
    """The ``ratio`` and ``violation`` columns that a block's own numbers imply.

    What a fresh trial writes (:meth:`TrialRunner.run_block`): ``ratio`` is ``error /
    gamma`` (NaN where ``gamma`` is infinite or zero) and ``violation`` is an error
    above a finite ``gamma_certified`` (a NaN error included). A resumed campaign
    checks the rows on disk against them (:class:`sim.records.TrialLog`), so an edited
    or damaged row cannot pass its stored flags off as a verdict.

    Examples
    --------
    >>> cols = {k: np.zeros(3) for k in CSV_FIELDS}
    >>> cols.update(error=[0.5, 2.0, 0.5], gamma=[1.0, 1.0, np.inf])
    >>> cols.update(gamma_certified=[1.1, 1.1, np.inf])
    >>> ratio, violation = derived_flags(TrialBlock(cols))
    >>> ratio.tolist()[:2], bool(np.isnan(ratio[2])), violation.tolist()
    ([0.5, 2.0], True, [False, True, False])
    """
    return _ratios(block["error"], block["gamma"]), _violations(
        block["error"], block["gamma_certified"]
    )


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
    if pose_dim(s) == 2:
        return certified_for_subsets(s, sets)
    return _spatial_certified(s, np.asarray(sets, bool).reshape(-1, s.count))


def _spatial_certified(s, sets: np.ndarray) -> np.ndarray:
    """:func:`planner.certificate.bound.certified_for_subsets` for a spatial plan (d = 6).

    The same proof, on the plan's gradients and the drift of the probes read (the
    planar function asks for ``dof_gradients``, which spatial plans do not have).
    """
    out = np.empty(len(sets))
    for j, mask in enumerate(sets):
        if mask.all():
            out[j] = s.gamma_certified
        elif mask.sum() < 6:
            out[j] = np.inf
        else:
            sub = s.certificate.drift.subset(mask)
            out[j] = certified_gamma(s.gradients[mask], sub, s.eps, s.sigma, s.norm)
    return out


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
    n = len(POSE_COLUMNS[pose_dim(s)])  # fewer readings than pose coordinates bound nothing
    return np.array(
        [gamma(s.gradients[m], s.eps, s.norm) if m.sum() >= n else np.inf for m in sets], float
    )


def uniform_poses(
    rngs: Sequence[np.random.Generator],
    sigma: float,
    radius: float,
    norm: str = "2",
    dim: int = 2,
) -> np.ndarray:
    """Poses uniform in the weighted sigma-ball, one per generator, stacked (B, n).

    For ``dim`` 2, ``sample_ball(rng, 1, sigma, radius, norm)[0]`` for each generator
    (n = 3; the same draws in the same order from each stream, with the arithmetic done
    once for all rows: a test holds the two equal). For ``dim`` 3 the same construction
    in n = 6 coordinates ``(x, y, z, R rx, R ry, R rz)``: a direction uniform on the
    sphere and a radius ``sigma u^(1/6)`` (norm 2), a uniform cube (inf), or the
    exponential-spacings simplex with random signs (norm 1); rotations are then divided
    by R.

    Examples
    --------
    >>> rngs = [np.random.default_rng(i) for i in range(200)]
    >>> w = uniform_poses(rngs, 0.5, 10.0, "1", dim=3)
    >>> w.shape, bool((np.abs(w * [1, 1, 1, 10, 10, 10]).sum(axis=1) <= 0.5).all())
    ((200, 6), True)
    """
    norm = parse_norm(norm)
    n = len(POSE_COLUMNS[dim])
    t = 2 if dim == 2 else 3  # translation coordinates come first
    if not len(rngs):
        return np.zeros((0, n))
    if norm == "2":
        w = np.empty((len(rngs), n))
        r = np.empty(len(rngs))
        for j, rng in enumerate(rngs):
            w[j] = rng.normal(size=n)
            r[j] = rng.random()
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        w *= (r ** (1 / n))[:, None]
    elif norm == "inf":
        w = np.array([rng.uniform(-1, 1, n) for rng in rngs])
    else:
        w = np.empty((len(rngs), n))
        for j, rng in enumerate(rngs):
            e = rng.exponential(size=(1, n + 1))
            w[j] = (e[:, :n] / e.sum(axis=1, keepdims=True))[0]
            w[j] *= rng.choice([-1.0, 1.0], size=n)
    w *= sigma
    w[:, t:] /= radius
    return w


def _check_spatial(mode: str, noise: NoiseModel) -> None:
    """Refuse what spatial plans cannot run yet, in one line."""
    if mode != "swept":
        raise SimError(f"mode {mode!r} is for planar parts; a spatial probe is one ray: use swept")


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
        self.dim = pose_dim(strategy)
        if self.dim == 3:
            _check_spatial(mode, noise)
        self.pose_mode = pose
        self.strategy = strategy
        self.noise = noise
        self.mode = mode
        self.estimator = estimator
        self.engine = engine
        self.fields = fields_for(self.dim)
        self.names = POSE_COLUMNS[self.dim]
        R = strategy.part.radius
        if self.dim == 2:
            self.scene = Scene(strategy.part) if engine == "pybullet" else None
            self.beams = Beams.of(strategy)
            self.model = reading_model_of(strategy)
            self._weights = np.array([1.0, 1.0, R])
        else:
            from planner.spatial.reading_model import MeshReadingModel
            from sim.mesh_scene import MeshScene
            from sim.spatial_beams import SpatialBeams

            self.scene = MeshScene(strategy.part) if engine == "pybullet" else None
            self.beams = SpatialBeams.of(strategy)
            self.model = MeshReadingModel.of(strategy)
            self._weights = np.array([1.0, 1.0, 1.0, R, R, R])
        self._settler = None
        # Per set of probes read, computed once: Gamma at nominal, and the bound.
        self._gammas = PerSubset(functools.partial(nominal_gammas, strategy))
        self._bounds = PerSubset(functools.partial(held_to, strategy))

    def draw_poses(self, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """True poses (B, 3) or (B, 6), pose b drawn from ``rngs[b]`` as :meth:`draw_pose` would."""
        s = self.strategy
        if self.pose_mode == "uniform":
            return uniform_poses(rngs, s.sigma, s.part.radius, s.norm, self.dim)
        return np.array([self.draw_pose(rng) for rng in rngs], float).reshape(-1, len(self.names))

    def draw_pose(self, rng: np.random.Generator) -> np.ndarray:
        """A true pose: uniform in the sigma-ball, or settled by physics inside it."""
        s = self.strategy
        if self.pose_mode == "uniform":
            if self.dim == 3:
                return uniform_poses([rng], s.sigma, s.part.radius, s.norm, 3)[0]
            return sample_ball(rng, 1, s.sigma, s.part.radius, s.norm)[0]
        if self.dim == 3:
            if self._settler is None:
                from sim.spatial_settle import MeshSettler

                self._settler = MeshSettler(s.part)
            return self._settler.settled_pose(rng, s.sigma, s.norm)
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
        """Noise-free readings (B, k) at true poses (B, 3) or (B, 6), in one ray batch."""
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
            est = estimate_batch(
                self.model, noisy, s.eps, s.norm, self.estimator, sigma=s.sigma, gamma=False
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
