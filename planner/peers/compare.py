"""The planner beside what users would pick instead, on the same candidates.

Runs every peer of :mod:`planner.peers.select` (3-2-1, D/E/A-optimal design, Joshi-Boyd,
max-min, random), the planner at fixed k (:func:`planner.plans.run.fixed_k`):
``planner-bg`` is the cover's best k (method bg) polished by swaps on Gamma, and
``planner`` what ``probe plan --max-probes k`` returns (the auto default, with the
swaps also started from the max-min, A- and D-optimal picks, so it is no worse than
those three by construction; E-optimal, Joshi-Boyd, 3-2-1 and random are not starts),
and ``exact``: the fixed-k optimum, by enumeration where there are at most
``ENUMERATE_MAX`` k-subsets, else by bisection on the radius with the exact cover,
wherever it finishes within its time limit. Planar and spatial (mesh) candidates
alike. Reports Gamma by method and k, the probes each method needs to reach the
target (with whether the exact cover proved its count), and times.

Examples
--------
>>> from planner import Part
>>> from planner.planar.probes import candidates
>>> c = compare(candidates(Part.builtin("rectangle"), 0.5), 0.025, ks=(4,), tolerance=0.25)
>>> c.tolerance, c.counts["exact"] <= c.counts["d-optimal"]
(0.25, True)
>>> "(tolerance 0.25)" in markdown(c)
True
"""

from __future__ import annotations

import itertools
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.core.displacement import gamma
from planner.cover import CoverProblem, best_with_k, solve
from planner.defaults import DEFAULT_NORM, DEFAULT_TOLERANCE
from planner.errors import PlanError
from planner.peers.select import (
    PEERS,
    max_min_order,
    peer_select,
    random_subsets,
)
from planner.plans.run import fixed_k
from planner.progress import expect, stage

#: Most candidates Joshi-Boyd runs on (beyond, its row is "-").
JOSHI_BOYD_MAX = 800
#: Most k-subsets the exact row enumerates instead of running the MILP.
ENUMERATE_MAX = 3000

__all__ = [
    "JOSHI_BOYD_MAX",
    "ENUMERATE_MAX",
    "Comparison",
    "compare",
    "markdown",
    "plot_comparison",
]


@dataclass
class Comparison:
    """Gamma by method and k, counts to reach a target, and times.

    Attributes
    ----------
    part : str
    ks : list of int
    gamma : dict
        ``gamma[method][k]``: Gamma of that method's k probes (None: not run or failed).
    seconds : dict
        ``seconds[method][k]``.
    counts : dict
        ``counts[method]``: probes needed to reach the target (None: not within the cap).
    target : float
        ``(1 + tolerance) Gamma_all``.
    tolerance : float
        The tolerance the target was set from.
    exact_finished : dict
        ``exact_finished[k]``.
    selections : dict
        ``selections[method][k]``: the chosen candidate indices.
    count_optimal : bool
        Whether the exact cover proved ``counts["exact"]`` optimal.
    count_lower : float or None
        Its proven lower bound on the count to the target, where known.
    timed_out : dict
        ``timed_out[method]``: the ks whose run the time limit cut short (their Gamma
        is the best found by then, said "(time limit)" in the report).

    Examples
    --------
    Usually made by :func:`compare`; by hand, for a report:

    >>> c = Comparison("triangle", 6, [3], gamma_all=0.0636, target=0.07, tolerance=0.1)
    >>> c.gamma = {"d-optimal": {3: 0.0749}, "exact": {3: 0.0744}}
    >>> c.seconds = {"d-optimal": {3: 0.001}, "exact": {3: 0.002}}
    >>> c.counts, c.exact_finished = {"d-optimal": 6, "exact": 5}, {3: True}
    >>> d = c.to_dict()
    >>> d["schema"], d["gamma"]["exact"], d["counts"]["exact"]
    ('probe-compare/1', {'3': 0.0744}, 5)
    """

    part: str
    n_candidates: int
    ks: list[int]
    gamma_all: float
    target: float
    tolerance: float = DEFAULT_TOLERANCE
    gamma: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    exact_finished: dict = field(default_factory=dict)
    exact_lower: dict = field(default_factory=dict)
    selections: dict = field(default_factory=dict)
    count_optimal: bool = False
    count_lower: float | None = None
    #: The part's length unit: Gamma's (tables say it).
    units: str = ""
    timed_out: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """A JSON-ready dict (schema ``probe-compare/1``)."""
        return {
            "schema": "probe-compare/1",
            "part": self.part,
            "candidates": self.n_candidates,
            "ks": self.ks,
            "gamma_all": self.gamma_all,
            "target": self.target,
            "tolerance": self.tolerance,
            "gamma": {m: {str(k): v for k, v in d.items()} for m, d in self.gamma.items()},
            "seconds": {m: {str(k): v for k, v in d.items()} for m, d in self.seconds.items()},
            "counts": self.counts,
            "exact_finished": {str(k): v for k, v in self.exact_finished.items()},
            "exact_lower": {str(k): v for k, v in self.exact_lower.items()},
            "count_optimal": self.count_optimal,
            "count_lower": self.count_lower,
            "units": self.units,
            "timed_out": {m: sorted(int(k) for k in v) for m, v in self.timed_out.items() if v},
            "selections": {
                m: {str(k): [int(i) for i in v] for k, v in d.items()}
                for m, d in self.selections.items()
            },
        }


def compare(
    cands,
    eps: float,
    ks: Sequence[int] = (3, 4, 6, 8),
    norm: str = DEFAULT_NORM,
    tolerance: float = DEFAULT_TOLERANCE,
    seed: int = 0,
    exact_limit: float = 60.0,
    random_draws: int = 51,
    count_cap: int = 40,
    dofs: Sequence[int] | None = None,
) -> Comparison:
    """Run every peer, the planner and the exact optimum on the same candidates.

    Parameters
    ----------
    cands : Candidates or SpatialCandidates
        Planar or spatial (a mesh's, with gradients of dimension 6) candidates.
    eps : float
        Reading error bound.
    ks : sequence of int
        Probe counts to compare at; each at least the gradient dimension d.
    norm : {"1", "2", "inf"}
    tolerance : float
        Counts are taken at the target ``(1 + tolerance) Gamma_all``.
    seed : int
    exact_limit : float
        Seconds per exact (and planner) run.
    random_draws : int
        Random k-subsets drawn per k (their median Gamma is reported).
    count_cap : int
        Largest k tried when counting a peer's probes to the target.
    dofs : sequence of int, optional
        Compare over these gradient columns only (a plan's ``dofs``); all by default.

    Raises
    ------
    PlanError
        For a k below d, no k that fits the candidates, or a negative tolerance.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> cands = candidates(Part.builtin("rectangle"), 0.5)
    >>> c = compare(cands, 0.025, ks=(4,), exact_limit=1.0)
    >>> c.exact_finished[4], c.gamma["exact"][4] <= min(v[4] for v in c.gamma.values())
    (True, True)
    >>> c.counts["exact"] <= c.counts["d-optimal"]
    True
    >>> compare(cands, 0.025, ks=(2,))
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: every k must be at least 3 to constrain all 3 pose coordinates
    """
    if not tolerance >= 0:
        raise PlanError(f"tolerance must be a non-negative number, got {tolerance}")
    G = cands.gradients if dofs is None else cands.gradients[:, list(dofs)]
    n, d = G.shape
    ks = sorted({int(k) for k in ks})
    if not ks or ks[0] < d:
        raise PlanError(f"every k must be at least {d} to constrain all {d} pose coordinates")
    ks = [k for k in ks if k <= n]
    if not ks:
        raise PlanError(f"only {n} candidates: no k in the list fits")
    problem = CoverProblem(G, eps, norm)
    part = cands.mesh if hasattr(cands, "mesh") else cands.part
    out = Comparison(
        part.name,
        n,
        ks,
        problem.gamma_all,
        (1 + tolerance) * problem.gamma_all,
        float(tolerance),
        units=getattr(part, "units", ""),
    )
    methods = [*PEERS, "planner-bg", "planner", "exact"]
    for m in methods:
        out.gamma[m], out.seconds[m], out.selections[m] = {}, {}, {}

    def record(m, k, idx, t):
        idx = np.asarray(idx, int)
        if len(set(idx.tolist())) != len(idx) or len(idx) > k:
            raise AssertionError(f"{m} returned a bad selection for k={k}")  # pragma: no cover
        out.gamma[m][k] = float(gamma(G[idx], eps, norm))
        out.seconds[m][k] = t
        out.selections[m][k] = idx

    order: list[int] = []  # the max-min greedy's picks: its choice for k is a prefix

    def select(m, k):
        nonlocal order
        if m == "max-min":
            if len(order) < k:
                order = max_min_order(G, k, eps, norm, start=order)
            return np.sort(np.array(order[:k]))
        return peer_select(m, cands, k, eps, norm, G=G)

    # planner.progress: one stage per method and k, then one per method's count.
    expect("compare", len(ks) * (len(PEERS) + 3) + len(PEERS) + 3)
    for k in ks:
        for m in PEERS:
            stage("compare", f"{m}, k={k}")
            t0 = time.perf_counter()
            if m == "random":
                subsets = random_subsets(n, k, random_draws, seed)
                values = [gamma(G[s], eps, norm) for s in subsets]
                med = int(np.argsort(values)[len(values) // 2])
                record(m, k, subsets[med], time.perf_counter() - t0)
                continue
            if m == "joshi-boyd" and n > JOSHI_BOYD_MAX:
                continue  # its Newton steps solve an n x n system: left out, reported "-"
            record(m, k, select(m, k), time.perf_counter() - t0)
        for m, method in (("planner-bg", "bg"), ("planner", "auto")):
            stage("compare", f"{m}, k={k}")
            t0 = time.perf_counter()
            # What plan --max-probes k --method M gives; bg alone without the extra starts.
            r = fixed_k(problem, k, method, seed, exact_limit, multistart=m == "planner")
            record(m, k, r.probes, time.perf_counter() - t0)
            if r.timed_out:
                out.timed_out.setdefault(m, set()).add(k)
        stage("compare", f"exact, k={k}")
        t0 = time.perf_counter()
        if math.comb(n, k) <= ENUMERATE_MAX:  # few subsets: try them all
            subsets = list(itertools.combinations(range(n), k))
            values = [gamma(G[list(s)], eps, norm) for s in subsets]
            best = int(np.argmin(values))
            record("exact", k, subsets[best], time.perf_counter() - t0)
            out.exact_finished[k], out.exact_lower[k] = True, float(values[best])
            continue
        r = best_with_k(problem, k, "exact", seed, time_limit=exact_limit)
        record("exact", k, r.probes, time.perf_counter() - t0)
        if r.timed_out:
            out.timed_out.setdefault("exact", set()).add(k)
        out.exact_finished[k] = r.optimal
        out.exact_lower[k] = r.bracket[0]
    # A claimed optimum that another method beats is no optimum: report it unfinished.
    for k in ks:
        found = min(v[k] for v in out.gamma.values() if k in v)
        if out.exact_finished.get(k) and found < out.gamma["exact"][k] * (1 - 1e-9):
            out.exact_finished[k] = False
            out.exact_lower[k] = min(out.exact_lower[k], found)
    # Counts at the target: the smallest k at which each method's selection reaches it.
    cap = min(count_cap, n)

    def random_median(k):
        subsets = random_subsets(n, k, random_draws, seed)
        return float(np.median([gamma(G[s], eps, norm) for s in subsets]))

    for m in PEERS:
        stage("compare", f"{m}: count at the target")
        out.counts[m] = None
        if m == "random":
            out.counts[m] = _bisect_count(random_median, d, cap, out.target)
            continue
        if m == "joshi-boyd" and n > JOSHI_BOYD_MAX:
            continue
        for k in range(d, cap + 1):
            if gamma(G[select(m, k)], eps, norm) <= out.target * (1 + 1e-9):
                out.counts[m] = k
                break
    for m in ("bg", "greedy", "exact"):
        stage("compare", f"{m}: count at the target")
        r = solve(problem, out.target, m, seed, exact_limit)
        out.counts[m] = r.count
        if m == "exact":
            lower = None if r.lower_bound is None else float(r.lower_bound)
            out.count_optimal, out.count_lower = bool(r.optimal), lower
    return out


def _bisect_count(value, lo: int, hi: int, target: float) -> int | None:
    """The smallest k in [lo, hi] with ``value(k) <= target``, taking value as
    non-increasing in k (the median of random draws is, up to sampling noise)."""
    ok = lambda k: value(k) <= target * (1 + 1e-9)  # noqa: E731
    if lo > hi or not ok(hi):
        return None
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ok(mid) else (mid + 1, hi)
    return lo


def markdown(c: Comparison) -> str:
    """A markdown report: Gamma by method and k, counts at the target, times.

    Examples
    --------
    >>> c = Comparison("triangle", 6, [3], gamma_all=0.0636, target=0.07, tolerance=0.1,
    ...                units="mm")
    >>> c.gamma = {"d-optimal": {3: 0.0749}, "exact": {3: 0.0744}}
    >>> c.seconds = {"d-optimal": {3: 0.001}, "exact": {3: 0.002}}
    >>> c.counts, c.exact_finished = {"d-optimal": 6, "exact": 5}, {3: True}
    >>> print(markdown(c))
    ### triangle: 6 candidates, Gamma_all = 0.0636 mm
    <BLANKLINE>
    | method | Gamma (mm), k=3 | time (s) |
    |---|---|---|
    | d-optimal | 0.0749 | 0.001 |
    | exact | 0.0744 | 0.002 |
    <BLANKLINE>
    Probes needed to reach Gamma <= 0.07 mm (tolerance 0.1):
    <BLANKLINE>
    | d-optimal | exact |
    |---|---|
    | 6 | 5 |
    """
    methods = list(c.gamma)
    u = f" {c.units}" if c.units else ""
    lines = [
        f"### {c.part}: {c.n_candidates} candidates, Gamma_all = {c.gamma_all:.4g}{u}",
        "",
        "| method | "
        + " | ".join(f"Gamma ({c.units or 'part units'}), k={k}" for k in c.ks)
        + " | time (s) |",
        "|---|" + "---|" * (len(c.ks) + 1),
    ]
    for m in methods:
        cells = []
        for k in c.ks:
            v = c.gamma[m].get(k)
            star = "" if m != "exact" or c.exact_finished.get(k) else " (unfinished)"
            if k in c.timed_out.get(m, ()):
                star = " (time limit)"
            cells.append("-" if v is None else f"{v:.4g}{star}")
        t = sum(c.seconds[m].values())
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {t:.3g} |")
    lines += ["", f"Probes needed to reach Gamma <= {c.target:.4g}{u} (tolerance {c.tolerance:g}):"]
    lines.append("")
    lines.append("| " + " | ".join(c.counts) + " |")
    lines.append("|" + "---|" * len(c.counts))
    lines.append("| " + " | ".join("-" if v is None else str(v) for v in c.counts.values()) + " |")
    return "\n".join(lines)


def plot_comparison(c: Comparison, path: str | os.PathLike | None = None):
    """Gamma against k per method, saved to ``path`` when given.

    Uses matplotlib's object API (no pyplot state), so the figure is freed with its
    last reference instead of accumulating in pyplot's registry.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import os, tempfile
    >>> c = Comparison("triangle", 6, [3], gamma_all=0.0636, target=0.07, tolerance=0.1)
    >>> c.gamma = {"d-optimal": {3: 0.0749}, "exact": {3: 0.0744}}
    >>> c.seconds = {"d-optimal": {3: 0.001}, "exact": {3: 0.002}}
    >>> c.counts, c.exact_finished = {"d-optimal": 6, "exact": 5}, {3: True}
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     fig = plot_comparison(c, os.path.join(tmp, "compare.png"))
    ...     written = os.path.getsize(os.path.join(tmp, "compare.png")) > 0
    >>> written, [line.get_label() for line in fig.axes[0].get_lines()]
    (True, ['d-optimal', 'exact', 'all candidates'])
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.5), dpi=110)
    ax = fig.add_subplot()
    for m, values in c.gamma.items():
        ks = sorted(values)
        style = {"lw": 2.5, "color": "#d1495b"} if m in ("planner", "exact") else {"lw": 1.2}
        ax.plot(ks, [values[k] for k in ks], marker="o", label=m, **style)
    ax.axhline(c.gamma_all, color="#33404f", ls=":", lw=1, label="all candidates")
    ax.set_yscale("log")
    ax.set_xlabel("probes k")
    ax.set_ylabel("Gamma (worst-case pose error)")
    ax.set_title(f"{c.part}: {c.n_candidates} candidates", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig
