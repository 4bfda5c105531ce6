"""The ``probe-validate/1`` summary of a campaign, accumulated chunk by chunk.

:class:`SummaryAccumulator` takes trial blocks as they are produced (and those a
resumed campaign finds on disk), so the summary never re-reads ``trials.csv``; it keeps
counts and maxima, and the finite ratios (8 bytes a trial) for the median and 99th
percentile.

Examples
--------
>>> import numpy as np
>>> from sim.trial import CSV_FIELDS, TrialBlock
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

from sim.trial import TrialBlock, pose_dim, scene_note

__all__ = ["SUMMARY_SCHEMA", "SummaryAccumulator", "summarize"]

SUMMARY_SCHEMA = "probe-validate/1"


class SummaryAccumulator:
    """Counts, maxima and ratios of the trials added so far.

    The keys of :meth:`stats`: ``violations`` (errors above the bound each trial was
    held to: ``gamma_certified`` of the probes it read, or Gamma of them where the plan
    has no certificate), ``violations_raw`` (errors above first-order Gamma: expected
    now and then, the exact model's curvature allows up to ``gamma_certified``),
    ``outside_noise_model`` (trials whose injected reading errors exceeded eps) and
    ``violations_outside_noise_model``, ``unbounded`` (too few readings to bound the
    pose), ``inconsistent``, and ratio statistics of error / Gamma; ``max_bound_ratio``
    is the largest error over the bound held to.
    """

    def __init__(self) -> None:
        self.trials = 0
        self.violations = 0
        self.violations_raw = 0
        self.inconsistent = 0
        self.outside_noise = 0
        self.outside_noise_violations = 0
        self.unbounded = 0
        self._ratios: list[np.ndarray] = []
        self._max_certified_ratio = -math.inf
        self._max_gap = -math.inf

    def add(self, block: TrialBlock) -> None:
        """Count the trials of ``block``."""
        if not len(block):
            return
        self.trials += len(block)
        self.violations += int(block["violation"].sum())
        self.violations_raw += int((block["error"] > block["gamma"]).sum())
        self.inconsistent += int((~block["consistent"]).sum())
        outside = block["outside_noise"]
        self.outside_noise += int(outside.sum())
        self.outside_noise_violations += int((outside & block["violation"]).sum())
        bound = block["gamma_certified"]
        finite = np.isfinite(bound)
        self.unbounded += int((~finite).sum())
        ratio = block["ratio"]
        self._ratios.append(ratio[np.isfinite(ratio)])
        if finite.any():
            errors = np.where(np.isnan(block["error"]), np.inf, block["error"])
            worst = float((errors[finite] / bound[finite]).max())
            self._max_certified_ratio = max(self._max_certified_ratio, worst)
        gaps = block["model_gap"][~np.isnan(block["model_gap"])]
        if gaps.size:
            self._max_gap = max(self._max_gap, float(gaps.max()))

    def stats(self) -> dict:
        """The trial statistics of the summary (None where there is nothing to report)."""
        finite = np.concatenate(self._ratios) if self._ratios else np.zeros(0)
        return {
            "trials": self.trials,
            "violations": self.violations,
            "violations_raw": self.violations_raw,
            "outside_noise_model": self.outside_noise,
            "violations_outside_noise_model": self.outside_noise_violations,
            "unbounded": self.unbounded,
            "inconsistent": self.inconsistent,
            "max_ratio": float(finite.max()) if finite.size else None,
            "median_ratio": float(np.median(finite)) if finite.size else None,
            "p99_ratio": float(np.percentile(finite, 99)) if finite.size else None,
            "max_bound_ratio": _finite(self._max_certified_ratio),
            "max_model_gap": self._max_gap if self._max_gap > -math.inf else None,
        }

    def summary(
        self, strategy, seed: int, noise, mode: str, rate: float | None, pose: str = "uniform"
    ) -> dict:
        """The ``probe-validate/1`` summary (keys in their historical order)."""
        st = self.stats()
        # Against the certificate when there is one; against Gamma (and said so) if not.
        bound_ratio = st.pop("max_bound_ratio")
        st["max_certified_ratio"] = bound_ratio if strategy.certified else None
        return {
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
            "dim": pose_dim(strategy),
            "mesh_note": scene_note(strategy),
        }


def _finite(x: float) -> float | None:
    """``x``, or None where it is not a finite number (summary.json is strict JSON)."""
    return float(x) if math.isfinite(x) else None


def summarize(strategy, rows: list[dict], seed: int, noise, mode: str, rate: float | None) -> dict:
    """The ``probe-validate/1`` summary of trial rows (dicts, as :func:`read_trials` gives)."""
    acc = SummaryAccumulator()
    if rows:
        acc.add(TrialBlock({k: [r[k] for r in rows] for k in rows[0]}))
    out = acc.summary(strategy, seed, noise, mode, rate)
    del out["pose"]  # rows do not say how their poses were drawn
    return out
