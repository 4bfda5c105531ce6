"""Fixed-k covers: the lowest Gamma reachable with at most k probes."""

from __future__ import annotations

import math
import time

import numpy as np

from planner.cover.auto import EXACT_LIMIT, METHODS, solve
from planner.cover.exact import _solve_rows
from planner.cover.problem import (
    CoverProblem,
    CoverResult,
    _result,
    _seed_directions,
)
from planner.cover.separate import _SLACK
from planner.defaults import DEFAULT_METHOD, DEFAULT_TIME_LIMIT
from planner.errors import PlanError

__all__ = ["best_with_k"]


def best_with_k(
    problem: CoverProblem,
    k: int,
    method: str = DEFAULT_METHOD,
    seed: int | None = 0,
    time_limit: float = DEFAULT_TIME_LIMIT,
    rtol: float = 1e-4,
) -> CoverResult:
    """The lowest Gamma reachable with at most ``k`` probes.

    ``bg`` and ``greedy`` bisect on the target with their covers. ``exact`` bisects with
    the MILP, keeping the lazily found directions from step to step; it is optimal to
    ``rtol`` when it finishes, and the lower end of its bracket is a proven lower bound
    on the optimal Gamma (``bracket``). ``auto`` runs bg and greedy, then exact seeded
    with their best when there are at most :data:`EXACT_LIMIT` elements, and returns
    the lowest Gamma.

    Parameters
    ----------
    problem : CoverProblem
    k : int
        Most probes (elements) allowed; at least ``problem.min_elements``.
    method : {"bg", "greedy", "exact", "auto"}
    seed : int, optional
        bg's seed.
    time_limit : float
        Seconds for the whole search (``auto``: bg's bisection, then greedy's, then
        exact, one budget). A bisection step under way is finished (bg's steps fall
        back to greedy's cover at the limit), and the first cover of at most k is always
        found; ``timed_out`` and a note say when the limit cut the search short.
    rtol : float
        Relative width at which the bisection on Gamma stops.

    Returns
    -------
    CoverResult
        At most ``k`` elements, with ``bracket = (lower, found)``: ``found`` its Gamma,
        ``lower`` a proven lower bound on the best Gamma with k (``optimal`` when they
        agree to ``rtol``, from exact) or Gamma_all for the heuristics.

    Raises
    ------
    PlanError
        An unknown method, ``k`` too small to bound S, or candidates that leave a
        direction unconstrained.

    Examples
    --------
    The rectangle's 8 candidates: 4 probes reach Gamma_all, the best 3 are provably
    about 1.43 times worse.

    >>> from planner.cover import CoverProblem
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("rectangle"), 0.5).gradients, eps=0.025)
    >>> r = best_with_k(p, 3, method="exact")
    >>> r.count, round(r.gamma, 4), round(p.gamma_all, 4), r.optimal
    (3, 0.1011, 0.0707, True)
    >>> low, found = r.bracket
    >>> bool(low <= found <= low * (1 + 1e-4)), found == r.gamma
    (True, True)
    >>> best_with_k(p, 2)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: max_probes=2 cannot constrain all 3 pose coordinates: ...
    """
    if method not in METHODS:
        raise PlanError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if k < problem.min_elements:
        raise PlanError(
            f"max_probes={k} cannot constrain all {problem.dim} pose coordinates: "
            f"at least {problem.min_elements} probes are needed"
        )
    if not math.isfinite(problem.gamma_all):
        raise PlanError("the candidates leave a direction unconstrained: Gamma is infinite")
    t0 = time.perf_counter()
    # The direct exact search counts elements with unit costs; otherwise bisect covers.
    direct = problem._order is None and problem.unit_costs
    if method in ("bg", "greedy") or (method == "exact" and not direct):
        return _bisect_k(problem, k, method, seed, time_limit, rtol)
    if method == "exact":
        start = _bisect_k(problem, k, "greedy", seed, time_limit, rtol)
        return _exact_k(problem, k, time_limit - (time.perf_counter() - t0), rtol, start)
    # One budget for the lot: bg's bisection 80% of it, greedy's what bg left (each
    # finishes the step it is on and always returns its first cover of at most k).
    results = [_bisect_k(problem, k, "bg", seed, 0.8 * time_limit, rtol)]
    left = time_limit - (time.perf_counter() - t0)
    results.append(_bisect_k(problem, k, "greedy", seed, max(0.0, left), rtol))
    left = time_limit - (time.perf_counter() - t0)
    if direct and problem.n_elements <= EXACT_LIMIT and left > 0:
        start = min(results, key=lambda r: r.gamma)
        results.append(_exact_k(problem, k, left, rtol, start))
    elif direct and problem.n_elements <= EXACT_LIMIT:
        results[-1].notes.append(f"fixed k={k}: no time left for exact at the {time_limit:g} s")
        results[-1].timed_out = True
    best = min(results, key=lambda r: (r.gamma, METHODS.index(r.method)))
    # Only a finished exact search proves a fixed-k optimum; the heuristics' flags speak
    # of their last cover's count, never of Gamma at k (found by review: bg's result
    # claimed optimal at 0.1446 where A-optimal's 6 probes reach 0.1407).
    proofs = [r for r in results if r.method == "exact" and r.optimal]
    if proofs and proofs[0].gamma <= best.gamma * (1.0 + rtol) * (1.0 + _SLACK):
        best.optimal = True
        best.bracket = (proofs[0].bracket[0], best.gamma)
    best.elapsed_s = time.perf_counter() - t0
    best.notes = [*best.notes, *(f"auto: {r.method} reached {r.gamma:.6g}" for r in results)]
    best.timed_out = any(r.timed_out for r in results)
    return best


def _bisect_k(
    problem: CoverProblem,
    k: int,
    method: str,
    seed: int | None,
    time_limit: float,
    rtol: float,
) -> CoverResult:
    """Bisection on the target, with ``method``'s covers, for at most k probes."""
    t0 = time.perf_counter()
    g_all = problem.gamma_all

    timed_out = False

    def run(target: float) -> CoverResult:
        nonlocal timed_out
        # No minimum: at the limit bg answers with greedy's cover (fast) and says so.
        left = time_limit - (time.perf_counter() - t0)
        res = solve(problem, target, method, seed, left)
        timed_out = timed_out or res.timed_out
        return res

    best: CoverResult | None = None
    hi = g_all * (1.0 + 1e-6)
    lo = g_all * (1.0 - 1e-12)
    res = run(hi)
    if res.count <= k:
        best = res
    else:
        lo = hi
        hi = g_all * 2.0
        while True:
            res = run(hi)
            if res.count <= k:
                best = res
                break
            lo = hi
            hi *= 2.0
            if hi > g_all * 1e12:
                raise PlanError(f"no cover with {k} probes reaches a finite Gamma")
        hi = min(hi, best.gamma)
        while hi > lo * (1.0 + rtol):
            if time.perf_counter() - t0 >= time_limit:
                timed_out = True
                break
            mid = math.sqrt(lo * hi)
            res = run(mid)
            if res.count <= k:
                if res.gamma < best.gamma:
                    best = res
                hi = min(mid, res.gamma)
            else:
                lo = mid
    best.elapsed_s = time.perf_counter() - t0
    best.notes = [
        *best.notes,
        f"fixed k={k}: heuristic bracket [{lo:.6g}, {best.gamma:.6g}] (not a proof)",
    ]
    # A heuristic that misses a target proves nothing: Gamma_all is the proven bound.
    best.bracket = (g_all, best.gamma)
    best.optimal = False
    if timed_out:
        best.timed_out = True
        best.notes.append(f"fixed k={k}: the {time_limit:g} s time limit cut the bisection short")
    return best


def _exact_k(
    problem: CoverProblem, k: int, time_limit: float, rtol: float, start: CoverResult
) -> CoverResult:
    """Exact fixed-k search: bisection on the target with the MILP, rows kept between steps.

    Only a direction's hit set changes with the target, so directions found at one step
    seed the next, which then needs few rounds. A step whose MILP is infeasible proves
    that no k probes reach that target: the bracket's lower end is a proven bound.
    """
    t0 = time.perf_counter()
    best = np.asarray(start.elements, int)
    hi = problem.gamma(best)
    lo = problem.gamma_all
    W = _seed_directions(problem) if start.directions is None else start.directions
    finished = True
    while hi > lo * (1 + rtol) and finished:
        mid = math.sqrt(lo * hi)
        rho = 2 * problem.eps / mid
        while True:
            left = time_limit - (time.perf_counter() - t0)
            if left <= 0:
                finished = False
                break
            status, _, chosen, _ = _solve_rows(problem, problem.strength(W) >= rho, k + 1, left)
            if status == "infeasible":
                lo = mid
                break
            if status != "optimal":
                finished = False
                break
            dirs, g = problem.violations(chosen, mid, most=16)
            if not len(dirs):
                best, hi = chosen, min(mid, g)
                break
            W = np.vstack([W, dirs])
    out = _result(problem, best, "exact", t0, hi * (1 + _SLACK), optimal=finished, directions=W)
    out.timed_out = not finished
    out.bracket = (lo, out.gamma)
    note = "optimal to the bisection tolerance" if finished else "stopped at the time limit"
    out.notes = [f"exact fixed k={k}: Gamma bracket [{lo:.6g}, {out.gamma:.6g}], {note}"]
    return out
