"""The ``probe-validate/1`` summary of a campaign, accumulated chunk by chunk.

:class:`SummaryAccumulator` takes trial blocks as they are produced (and those a
resumed campaign finds on disk), so the summary never re-reads ``trials.csv``; it keeps
counts and maxima, and the finite ratios in a :class:`QuantileSketch` for the median and
99th percentile: memory flat in the trial count, the quantiles within relative
:data:`QUANTILE_RELATIVE_ERROR` (1e-4) of numpy's for every value within a factor of
about 2.4e11 of the largest (smaller ones share the lowest bin), the largest ratio exact.

Examples
--------
>>> import numpy as np
>>> from sim.campaigns.trial import CSV_FIELDS, TrialBlock
>>> cols = {k: np.zeros(2) for k in CSV_FIELDS}
>>> cols.update(ratio=[0.25, 0.5], consistent=[True, True], gamma=[1.0, 1.0])
>>> cols.update(gamma_certified=[1.1, 1.1], outside_noise=[False, False], violation=[0, 0])
>>> acc = SummaryAccumulator()
>>> acc.add(TrialBlock(cols))
>>> acc.trials, acc.stats()["max_ratio"], acc.stats()["median_ratio"]
(2, 0.5, 0.375)
"""

from __future__ import annotations

import math

import numpy as np

from sim.campaigns.rows import TrialBlock
from sim.worlds import world_for

__all__ = [
    "SUMMARY_SCHEMA",
    "QUANTILE_RELATIVE_ERROR",
    "QuantileSketch",
    "SummaryAccumulator",
    "summarize",
    "planned_count",
    "held_summary",
]

SUMMARY_SCHEMA = "probe-validate/1"
#: Relative accuracy of the summary's median and p99 ratio (``quantile_relative_error``).
QUANTILE_RELATIVE_ERROR = 1e-4


class QuantileSketch:
    """Quantiles of a stream of non-negative values, in memory bounded by their spread.

    Values are counted in logarithmic bins (DDSketch: Masson, Rim and Lee, VLDB 2019):
    bin k holds the values in ``(g^(k-1), g^k]``, ``g = (1 + a) / (1 - a)``, and stands
    for ``2 g^k / (1 + g)``, within relative ``a`` of every value in it. Zeros are
    counted apart; the least and largest values are kept exactly.

    :meth:`quantile` follows numpy's default (linear) definition: the order statistics
    at ranks ``floor(h)`` and ``floor(h) + 1``, ``h = q (n - 1)``, interpolated. Each is
    replaced by its bin's value (by the exact value at ranks 0 and n - 1), so the result
    is within relative ``a`` of ``np.quantile`` (plus float rounding, ~1e-12 a).

    Memory is one count per bin between the least and the largest nonzero value, never
    per value: ``ln(max / min) / (2 a)`` bins, 23,000 (184 kB) for ratios spread over a
    factor 100 at ``a = 1e-4``. Past :data:`MAX_BINS` bins the lowest ones are merged,
    so only values more than ``g ** MAX_BINS`` (about 2e11 at the default) below the
    largest lose the accuracy. Counts are integers: the same values added in any order
    or grouping give the same quantiles.

    Parameters
    ----------
    relative_error : float
        ``a``, in (0, 1).

    Examples
    --------
    >>> sk = QuantileSketch()
    >>> sk.add(np.array([0.25, 0.5, 2.0, 3.0]))
    >>> sk.count, sk.max, round(sk.quantile(0.5), 3), round(sk.quantile(0.6), 3)
    (4, 3.0, 1.25, 1.7)
    """

    #: Most bins kept (8 bytes each): 1 MiB.
    MAX_BINS = 1 << 17

    def __init__(self, relative_error: float = QUANTILE_RELATIVE_ERROR) -> None:
        if not 0.0 < relative_error < 1.0:
            raise ValueError(f"relative_error must be in (0, 1), got {relative_error!r}")
        self.relative_error = float(relative_error)
        self._gamma = (1.0 + relative_error) / (1.0 - relative_error)
        self._log_gamma = math.log(self._gamma)
        self.count = 0
        self.zeros = 0
        self.min = math.inf
        self.max = -math.inf
        self._lo = 0  # the key of _counts[0]
        self._counts = np.zeros(0, np.int64)

    def add(self, values: np.ndarray) -> None:
        """Count ``values`` (finite, non-negative).

        Raises
        ------
        ValueError
            A negative, infinite or NaN value.
        """
        x = np.asarray(values, float).reshape(-1)
        if not x.size:
            return
        if not np.isfinite(x).all() or (x < 0).any():
            raise ValueError("QuantileSketch counts finite non-negative values only")
        self.count += x.size
        self.min = min(self.min, float(x.min()))
        self.max = max(self.max, float(x.max()))
        pos = x[x > 0]
        self.zeros += x.size - pos.size
        if not pos.size:
            return
        keys = np.ceil(np.log(pos) / self._log_gamma).astype(np.int64)
        lo, hi = int(keys.min()), int(keys.max())
        if self._counts.size:
            lo, hi = min(lo, self._lo), max(hi, self._lo + self._counts.size - 1)
        lo = max(lo, hi - self.MAX_BINS + 1)  # past the cap, the lowest bins merge
        if not self._counts.size or lo != self._lo or hi - lo + 1 != self._counts.size:
            self._counts = self._regrid(lo, hi)
        self._counts += np.bincount(np.maximum(keys, lo) - lo, minlength=self._counts.size)

    def _regrid(self, lo: int, hi: int) -> np.ndarray:
        """The counts on bins ``lo .. hi`` (a range that holds every bin but merged ones)."""
        counts = np.zeros(hi - lo + 1, np.int64)
        if self._counts.size:
            start = self._lo - lo
            if start < 0:  # bins below lo fold into bin lo (all of them, if none reach it)
                k = min(-start, self._counts.size)
                counts[0] += self._counts[:k].sum()
                rest = self._counts[k:]
                counts[: rest.size] += rest
            else:
                counts[start : start + self._counts.size] += self._counts
        self._lo = lo
        return counts

    def _at_rank(self, r: int, cum: np.ndarray) -> float:
        """The r-th least value (0-based) as the sketch knows it (``cum``: counts summed)."""
        if r <= 0:
            return self.min
        if r >= self.count - 1:
            return self.max
        if r < self.zeros:
            return 0.0
        k = self._lo + int(np.searchsorted(cum, r - self.zeros, "right"))
        value = 2.0 * self._gamma**k / (1.0 + self._gamma)
        return min(max(value, self.min), self.max)

    def quantile(self, q: float) -> float | None:
        """The q-quantile (numpy's linear definition) within the relative error; None if empty."""
        if not 0.0 <= q <= 1.0:
            raise ValueError(f"q must be in [0, 1], got {q!r}")
        if not self.count:
            return None
        cum = np.cumsum(self._counts)
        h = q * (self.count - 1)
        r = math.floor(h)
        lo = self._at_rank(r, cum)
        if h == r:
            return lo
        return lo + (h - r) * (self._at_rank(r + 1, cum) - lo)


class SummaryAccumulator:
    """Counts, maxima and ratios of the trials added so far.

    The keys of :meth:`stats`: ``violations`` (errors above the bound each trial was
    held to: ``gamma_certified`` of the probes it read, or Gamma of them where the plan
    has no certificate), ``violations_raw`` (errors above first-order Gamma: expected
    now and then, the exact model's curvature allows up to ``gamma_certified``),
    ``outside_noise_model`` (trials whose injected reading errors exceeded eps) and
    ``violations_outside_noise_model``, ``unbounded`` (too few readings to bound the
    pose), ``inconsistent`` (readings no pose explains, among trials that read at least
    as many probes as the pose has coordinates: fewer fix no pose, and the estimator
    calls them inconsistent for that alone), and ratio statistics of error / Gamma;
    ``max_bound_ratio`` is the largest error over the bound held to.

    Parameters
    ----------
    probes : int, optional
        The plan's probe count, which tells the trials that read too few probes (``missing``
        is of them); without it every trial the estimator flags counts as inconsistent.
    coordinates : int, optional
        How many pose coordinates the plan bounds (fewer than the pose has for a
        ``--dofs`` plan: as many readings fix them); all of the rows' by default.

    Examples
    --------
    Two blocks of trials (a campaign's chunks, in any grouping): one trial errs past
    its bound and one had a reading pushed outside the noise model:

    >>> from sim.campaigns.trial import CSV_FIELDS
    >>> def block(errors, bounds, outside):
    ...     cols = {k: np.zeros(len(errors)) for k in CSV_FIELDS}
    ...     cols.update(error=errors, gamma=[1.0] * len(errors), ratio=errors)
    ...     cols.update(gamma_certified=bounds, outside_noise=outside)
    ...     cols.update(consistent=np.ones(len(errors)), violation=np.greater(errors, bounds))
    ...     return TrialBlock(cols)
    >>> acc = SummaryAccumulator()
    >>> acc.add(block([0.5, 1.05], [1.1, 1.1], [False, False]))
    >>> acc.add(block([1.2], [1.1], [True]))
    >>> st = acc.stats()
    >>> st["trials"], st["violations"], st["violations_raw"], st["outside_noise_model"]
    (3, 1, 2, 1)
    >>> st["violations_outside_noise_model"], st["unbounded"], st["max_ratio"]
    (1, 0, 1.2)
    >>> round(st["max_bound_ratio"], 4), round(st["median_ratio"], 3)  # within 1e-4 relative
    (1.0909, 1.05)

    Of a 5-probe plan's trials, one read two probes (unbounded, and not inconsistent for
    that) and one read four that no pose explains:

    >>> few = block([np.nan, 0.2], [np.inf, 1.1], [False, False])
    >>> few["missing"][:], few["consistent"][:] = [3, 1], False
    >>> acc = SummaryAccumulator(probes=5)
    >>> acc.add(few)
    >>> acc.stats()["unbounded"], acc.stats()["inconsistent"]
    (1, 1)
    """

    def __init__(self, probes: int | None = None, coordinates: int | None = None) -> None:
        self.probes = probes
        self.coordinates = coordinates
        self.trials = 0
        self.violations = 0
        self.violations_raw = 0
        self.inconsistent = 0
        self.outside_noise = 0
        self.outside_noise_violations = 0
        self.unbounded = 0
        self._ratios = QuantileSketch()
        #: Trials that missed a reading, and the largest finite error (a world's summary
        #: keys: the conveyor's ``mismatched`` and ``max_error``).
        self.incomplete = 0
        self.max_error = -math.inf
        self._max_certified_ratio = -math.inf
        self._max_gap = -math.inf

    def add(self, block: TrialBlock) -> None:
        """Count the trials of ``block``."""
        if not len(block):
            return
        self.trials += len(block)
        self.violations += int(block["violation"].sum())
        self.violations_raw += int((block["error"] > block["gamma"]).sum())
        flagged = ~block["consistent"]
        if self.probes is not None:
            # Too few readings fix no pose: unbounded (counted below), not inconsistent.
            need = block.pose.dim if self.coordinates is None else self.coordinates
            flagged &= self.probes - block["missing"] >= need
        self.inconsistent += int(flagged.sum())
        outside = block["outside_noise"]
        self.outside_noise += int(outside.sum())
        self.outside_noise_violations += int((outside & block["violation"]).sum())
        bound = block["gamma_certified"]
        finite = np.isfinite(bound)
        self.unbounded += int((~finite).sum())
        self.incomplete += int((block["missing"] > 0).sum())
        err = block["error"][np.isfinite(block["error"])]
        if err.size:
            self.max_error = max(self.max_error, float(err.max()))
        ratio = block["ratio"]
        self._ratios.add(ratio[np.isfinite(ratio)])
        if finite.any():
            errors = np.where(np.isnan(block["error"]), np.inf, block["error"])
            worst = float((errors[finite] / bound[finite]).max())
            self._max_certified_ratio = max(self._max_certified_ratio, worst)
        gaps = block["model_gap"][~np.isnan(block["model_gap"])]
        if gaps.size:
            self._max_gap = max(self._max_gap, float(gaps.max()))

    def stats(self) -> dict:
        """The trial statistics of the summary (None where there is nothing to report)."""
        ratios = self._ratios
        return {
            "trials": self.trials,
            "violations": self.violations,
            "violations_raw": self.violations_raw,
            "outside_noise_model": self.outside_noise,
            "violations_outside_noise_model": self.outside_noise_violations,
            "unbounded": self.unbounded,
            "inconsistent": self.inconsistent,
            "max_ratio": ratios.max if ratios.count else None,
            "median_ratio": ratios.quantile(0.5),
            "p99_ratio": ratios.quantile(0.99),
            "max_bound_ratio": _finite(self._max_certified_ratio),
            "max_model_gap": self._max_gap if self._max_gap > -math.inf else None,
        }

    def summary(
        self, strategy, seed: int, noise, mode: str, rate: float | None, pose: str = "uniform"
    ) -> dict:
        """The ``probe-validate/1`` summary (keys in their historical order)."""
        st = self.stats()
        world = world_for(strategy)
        # Against the certificate when there is one; against Gamma (and said so) if not.
        bound_ratio = st.pop("max_bound_ratio")
        st["max_certified_ratio"] = bound_ratio if strategy.certified else None
        out = {
            "schema": SUMMARY_SCHEMA,
            "engine": "pybullet",
            "part": strategy.part.name,
            **{k: v for k, v in st.items() if k != "max_model_gap"},
            "gamma": strategy.gamma,
            "gamma_certified": _finite(strategy.gamma_certified),
            "certified": strategy.certified,
            "certificate_note": strategy.certificate.note,
            "held_to": "gamma_certified" if strategy.certified else "gamma (no certificate)",
            "max_bound_ratio": bound_ratio,
            "probes": strategy.count,
            "trials_per_s": rate,
            "seed": seed,
            "noise": noise.kind,
            "mode": mode,
            "max_model_gap": st["max_model_gap"],
            "pose": pose,
            # The dimension of the part, as its plan file says it (2 planar, 3 spatial).
            "dim": world.kind.file_dim,
            "mesh_note": world.note(strategy.part),
            "quantile_relative_error": self._ratios.relative_error,
            "ratio_note": self.ratio_note(),
            **held_summary(strategy),
        }
        # A world other than the probe campaign's (a conveyor) adds, or restates, its keys.
        extras = getattr(strategy, "summary_extras", None)
        if extras is not None:
            out.update(extras(self, noise))
        return out

    def ratio_note(self) -> str | None:
        """Why the ratio statistics (``max_ratio``, ``median_ratio``, ``p99_ratio``,
        ``max_bound_ratio``, a certified plan's ``max_certified_ratio``) are null; None
        when they have values.

        Examples
        --------
        >>> SummaryAccumulator().ratio_note()
        'no trial: no ratio exists'
        """
        if not self.trials:
            return "no trial: no ratio exists"
        if self.unbounded == self.trials:
            return (
                f"all {self.trials} trials unbounded: each read too few probes (or probes "
                "leaving a direction free) to bound the pose, so none was checked"
            )
        if not self._ratios.count:
            return "no trial has a finite error over Gamma (no estimate, or Gamma infinite)"
        return None


def planned_count(strategy) -> int | None:
    """How many pose coordinates a plan bounds (None: every one of its pose's).

    Examples
    --------
    >>> from planner import Part, plan
    >>> planned_count(plan(Part.resolve("triangle"), 0.3, 0.025, dofs="xy"))
    2
    """
    dofs = getattr(strategy, "dofs", None)
    return None if dofs is None else len(dofs)


def held_summary(strategy) -> dict:
    """What a summary says of the coordinates a ``--dofs`` plan did not observe: none
    for a plan of every coordinate (its summary keeps its keys).

    ``dofs`` are the coordinates the errors and the bound are over; ``held`` the others,
    ``as`` "unobservable" (no reading moves with them: they moved freely in the trials
    and the estimator held them at nominal) or "known" (the trials held them at
    nominal, as the bound assumes), and a ``note`` in words.

    Examples
    --------
    >>> from planner import Part, plan
    >>> held_summary(plan(Part.resolve("triangle"), 0.3, 0.025))
    {}
    >>> h = held_summary(plan(Part.resolve("triangle"), 0.3, 0.025, dofs="xy"))
    >>> h["dofs"], h["held"]
    (['x', 'y'], {'coordinates': ['theta'], 'as': 'known'})
    >>> h["held_note"]
    'theta not estimated: assumed known (held at nominal in the trials); errors over x, y'
    """
    held = tuple(getattr(strategy, "held", ()))
    if not held:
        return {}
    names = strategy.DOF_NAMES
    planned = [names[d] for d in strategy.dofs]
    which = ", ".join(names[j] for j in held)
    if strategy.held_as == "unobservable":
        how = (
            "not observed (no reading moves with it: free in the trials, held at "
            "nominal by the estimator)"
        )
    else:
        how = "not estimated: assumed known (held at nominal in the trials)"
    return {
        "dofs": planned,
        "held": {"coordinates": [names[j] for j in held], "as": strategy.held_as},
        "held_note": f"{which} {how}; errors over {', '.join(planned)}",
    }


def _finite(x: float) -> float | None:
    """``x``, or None where it is not a finite number (summary.json is strict JSON)."""
    return float(x) if math.isfinite(x) else None


def summarize(strategy, rows: list[dict], seed: int, noise, mode: str, rate: float | None) -> dict:
    """The ``probe-validate/1`` summary of trial rows (dicts, as :func:`read_trials` gives).

    The summary a campaign wrote, rebuilt from its ``trials.csv``: the same but for the
    rate (``rate``, None here) and ``pose``, which rows do not record.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from planner import Part, plan
    >>> from sim.physics.beams import NoiseModel
    >>> from sim.campaigns.campaign import read_trials, run_campaign
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> out = Path(tempfile.mkdtemp())
    >>> written = run_campaign(s, 5, out, seed=3, progress=False)
    >>> again = summarize(s, read_trials(out / "trials.csv"), 3, NoiseModel(s.eps), "swept", None)
    >>> again["schema"], again["trials"], again["violations"]
    ('probe-validate/1', 5, 0)
    >>> sorted(k for k in written if written[k] != again.get(k))
    ['pose', 'trials_per_s', 'unverified_rows']
    """
    acc = SummaryAccumulator(probes=strategy.count, coordinates=planned_count(strategy))
    if rows:
        acc.add(TrialBlock({k: [r[k] for r in rows] for k in rows[0]}))
    out = acc.summary(strategy, seed, noise, mode, rate)
    del out["pose"]  # rows do not say how their poses were drawn
    return out
