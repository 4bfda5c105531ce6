"""A trial's row, whatever the kind of part: its columns come from the kind's pose space.

A row of ``trials.csv`` is the trial's index, the true and estimated pose (one
``<coordinate>_true`` and one ``<coordinate>_est`` column per coordinate of the plan's
:class:`planner.core.pose.PoseSpace`, in its order) and the scores
(:data:`SCORE_FIELDS`). A planar plan's row has ``x_true, y_true, theta_true, ...``,
a spatial plan's ``x_true, ... rz_true, ...``: the columns the files have always had,
now said once (:func:`trial_fields`) instead of once per kind. A :class:`TrialBlock`
holds trials as columns, a :class:`TrialRecord` one of them; true poses are drawn by
:func:`uniform_poses` in the same pose space.

This module sits below the trial runners (:mod:`sim.campaigns.trial`,
:mod:`sim.physics.conveyor`) and the files (:mod:`sim.campaigns.records`), and knows no
scene.

Examples
--------
>>> from planner.kinds import SPATIAL
>>> trial_fields(SPATIAL.pose)[:4], len(trial_fields(SPATIAL.pose))
(['trial', 'x_true', 'y_true', 'z_true'], 22)
>>> TrialBlock.empty(SPATIAL.pose).pose.name
'spatial'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from planner.core.displacement import parse_norm
from planner.core.pose import PLANAR_POSE, PoseSpace
from planner.kinds import KINDS

__all__ = [
    "SCORE_FIELDS",
    "INT_FIELDS",
    "BOOL_FIELDS",
    "CSV_FIELDS",
    "POSES",
    "trial_fields",
    "layout_pose",
    "TrialRecord",
    "TrialBlock",
    "derived_flags",
    "uniform_poses",
]

#: The columns after the pose ones, in order: the same for every kind.
SCORE_FIELDS = (
    "error",
    "gamma",
    "ratio",
    "consistent",
    "gamma_certified",
    "outside_noise",
    "violation",
    "missing",
    "model_gap",
)
#: The integer and boolean columns of ``trials.csv`` (the others are floats).
INT_FIELDS = ("trial", "missing")
BOOL_FIELDS = ("consistent", "outside_noise", "violation")
#: The pose spaces of the kinds the planner knows, each once (a conveyor's is planar):
#: the layouts a ``trials.csv`` may have.
POSES: tuple[PoseSpace, ...] = tuple(dict.fromkeys(k.pose for k in KINDS))


def trial_fields(pose: PoseSpace) -> list[str]:
    """The columns of ``trials.csv`` for plans whose poses are in ``pose``.

    Examples
    --------
    >>> from planner.kinds import PLANAR
    >>> trial_fields(PLANAR.pose)[:7]
    ['trial', 'x_true', 'y_true', 'theta_true', 'x_est', 'y_est', 'theta_est']
    """
    return [
        "trial",
        *(f"{c}_true" for c in pose.coordinates),
        *(f"{c}_est" for c in pose.coordinates),
        *SCORE_FIELDS,
    ]


#: Columns of a planar plan's ``trials.csv`` (and of a conveyor's): the layout the
#: first files had, and the default where no plan says otherwise.
CSV_FIELDS = trial_fields(PLANAR_POSE)
_BY_FIELDS = {tuple(trial_fields(p)): p for p in POSES}


def layout_pose(fields: Sequence[str]) -> PoseSpace:
    """The pose space whose ``trials.csv`` has exactly these columns.

    Raises
    ------
    ValueError
        Columns of no kind.

    Examples
    --------
    >>> layout_pose(CSV_FIELDS).name
    'planar'
    >>> layout_pose(["trial", "error"])
    Traceback (most recent call last):
    ...
    ValueError: not the columns of a trials.csv: trial, error
    """
    pose = _BY_FIELDS.get(tuple(fields))
    if pose is None:
        raise ValueError(f"not the columns of a trials.csv: {', '.join(fields):.200}")
    return pose


def _dtype(name: str):
    return np.int64 if name in INT_FIELDS else bool if name in BOOL_FIELDS else np.float64


class TrialRecord:
    """One row of ``trials.csv``: the trial, its pose columns and its scores, by name.

    One type for every kind of part: the pose columns are those of the block it came
    from (``x_true, y_true, theta_true, ...`` planar, ``x_true, ... rz_true, ...``
    spatial; displacements from nominal, rotations in radians), each an attribute.

    Parameters
    ----------
    fields : sequence of str
        The columns, in order (:func:`trial_fields`).
    values : sequence
        One Python value per column.

    Examples
    --------
    >>> import numpy as np
    >>> from planner.kinds import SPATIAL
    >>> b = TrialBlock({k: np.arange(2) for k in CSV_FIELDS})
    >>> r = b.records()[1]
    >>> r.trial, r.theta_true, r.error, r.consistent, list(r.row()) == CSV_FIELDS
    (1, 1.0, 1.0, True, True)
    >>> cols = {k: np.zeros(1) for k in trial_fields(SPATIAL.pose)}
    >>> cols["rz_true"] = [0.01]
    >>> s = TrialBlock(cols).records()[0]
    >>> type(s) is type(r), s.rz_true, s.row()["z_est"], len(s.row()), s.pose.name
    (True, 0.01, 0.0, 22, 'spatial')
    >>> r.z_true
    Traceback (most recent call last):
    ...
    AttributeError: a planar trial has no column 'z_true'
    """

    __slots__ = ("_row",)

    def __init__(self, fields: Sequence[str], values: Sequence) -> None:
        self._row = dict(zip(fields, values, strict=True))

    def __getattr__(self, name: str):
        # Only names that are no slot or method come here: the columns.
        if name == "_row":  # not set yet (a copy being built)
            raise AttributeError(name)
        try:
            return self._row[name]
        except KeyError:
            raise AttributeError(f"a {self.pose.name} trial has no column {name!r}") from None

    @property
    def fields(self) -> list[str]:
        """The columns, in order."""
        return list(self._row)

    @property
    def pose(self) -> PoseSpace:
        """The pose space of the record's pose columns."""
        return layout_pose(list(self._row))

    def row(self) -> dict:
        """The record as a ``{column: value}`` dict."""
        return dict(self._row)

    def __eq__(self, other) -> bool:
        if isinstance(other, TrialRecord):
            return self._row == other._row
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"TrialRecord({', '.join(f'{k}={v!r}' for k, v in self._row.items())})"


class TrialBlock:
    """Trials as columns: one numpy array per ``trials.csv`` column, all of one length.

    Parameters
    ----------
    columns : mapping of str to array_like
        Every column of the layout; values are converted to the column's dtype.
    fields : list of str, optional
        The columns, in order (:func:`trial_fields` of a pose space); by default those
        of the pose space whose columns ``columns`` has (the planar ones if none).

    Attributes
    ----------
    pose : PoseSpace
        The pose space of the pose columns.

    Examples
    --------
    >>> from planner.kinds import SPATIAL
    >>> b = TrialBlock.empty()
    >>> len(b), b["ratio"].dtype.name, TrialBlock.empty(SPATIAL.pose).fields[3]
    (0, 'float64', 'z_true')
    """

    def __init__(self, columns: Mapping[str, np.ndarray], fields: list[str] | None = None) -> None:
        if fields is None:
            fields = _fields_of(columns)
        self.fields = list(fields)
        self.pose = layout_pose(self.fields)
        self.columns = {k: np.asarray(columns[k], _dtype(k)).reshape(-1) for k in self.fields}
        sizes = {len(v) for v in self.columns.values()}
        if len(sizes) > 1:
            raise ValueError(f"columns of different lengths {sorted(sizes)}")

    @classmethod
    def empty(cls, pose: PoseSpace = PLANAR_POSE) -> TrialBlock:
        """A block of no trials (of plans whose poses are in ``pose``)."""
        f = trial_fields(pose)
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

    def records(self) -> list[TrialRecord]:
        """One :class:`TrialRecord` per trial."""
        cols = [self.columns[k].tolist() for k in self.fields]
        return [TrialRecord(self.fields, vals) for vals in zip(*cols, strict=True)]


def _fields_of(columns: Mapping) -> list[str]:
    """The layout whose columns ``columns`` has (the largest such; planar if none)."""
    have = set(columns)
    found = [f for f in _BY_FIELDS if have.issuperset(f)]
    return list(max(found, key=len)) if found else CSV_FIELDS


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

    What a fresh trial writes (:meth:`sim.campaigns.trial.TrialRunner.run_block`): ``ratio`` is
    ``error / gamma`` (NaN where ``gamma`` is infinite or zero) and ``violation`` is an
    error above a finite ``gamma_certified`` (a NaN error included). A resumed campaign
    checks the rows on disk against them (:class:`sim.campaigns.records.TrialLog`), so an edited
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


def uniform_poses(
    rngs: Sequence[np.random.Generator],
    sigma: float,
    radius: float,
    norm: str = "2",
    pose: PoseSpace = PLANAR_POSE,
) -> np.ndarray:
    """Poses uniform in the weighted sigma-ball of ``pose``, one per generator, stacked (B, n).

    In the n coordinates of ``pose``, rotations weighted by R: a direction uniform on
    the sphere and a radius ``sigma u^(1/n)`` (norm 2), a uniform cube (inf), or the
    exponential-spacings simplex with random signs (norm 1); rotations are then divided
    by R. Planar poses (n = 3) are ``sample_ball(rng, 1, sigma, radius, norm)[0]`` for
    each generator (the planner's ``sample_ball``: the same draws in the
    same order from each stream, with the arithmetic done once for all rows; a test
    holds the two equal bit for bit).

    Examples
    --------
    >>> from planner.kinds import SPATIAL
    >>> rngs = [np.random.default_rng(i) for i in range(200)]
    >>> w = uniform_poses(rngs, 0.5, 10.0, "1", SPATIAL.pose)
    >>> w.shape, bool((np.abs(w * [1, 1, 1, 10, 10, 10]).sum(axis=1) <= 0.5).all())
    ((200, 6), True)
    """
    norm = parse_norm(norm)
    n = pose.dim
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
    w[:, pose.rotations] /= radius
    return w
