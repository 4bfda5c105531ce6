"""The automatic method: every heuristic, plus exact where it can finish, best kept."""

from __future__ import annotations

import time

import numpy as np

from planner.cover.bg import bronnimann_goodrich
from planner.cover.bound import _row_pool, lp_bound
from planner.cover.exact import exact
from planner.cover.greedy import greedy
from planner.cover.problem import (
    CoverProblem,
    CoverResult,
    _check_target,
    _result,
    _seed_directions,
    restrict,
)
from planner.defaults import DEFAULT_METHOD, DEFAULT_TIME_LIMIT
from planner.errors import PlanError

__all__ = ["METHODS", "EXACT_LIMIT", "POOL_ABOVE", "AUTO_EXACT_SECONDS", "solve"]

METHODS = ("bg", "greedy", "exact", "auto")
#: Elements up to which ``auto`` also runs the exact MILP.
EXACT_LIMIT = 1000


#: Seconds ``auto`` gives exact at most (``method="exact"`` gets the whole time limit):
#: the default plan must stay interactive, and the LP bound is kept either way.
AUTO_EXACT_SECONDS = 1.0
#: Elements above which ``auto`` runs bg on a pool of strong candidates, not on all.
POOL_ABOVE = 20_000


def solve(
    problem: CoverProblem,
    target: float,
    method: str = DEFAULT_METHOD,
    seed: int | None = 0,
    time_limit: float = DEFAULT_TIME_LIMIT,
) -> CoverResult:
    """Certified cover for ``target`` by ``method`` ("bg", "greedy", "exact" or "auto").

    ``auto`` runs greedy and bg; with at most :data:`EXACT_LIMIT` elements it also runs
    exact within ``min(time_limit, AUTO_EXACT_SECONDS)``. Above :data:`POOL_ABOVE`
    elements bg runs on a pool: the few strongest elements along each of greedy's rows
    (bg's rounds are linear in the elements it sees, and the pool holds every element a
    greedy row ranks near the top). It returns the cheapest cover (then the lowest
    Gamma) and names the method that produced it.

    Every result carries a proven ``lower_bound`` on the optimal cost: the covering LP
    over the discovered rows (:func:`planner.cover.bound.lp_bound`), or exact's MILP
    bound where that is higher.
    """
    if method not in METHODS:
        raise PlanError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    t0 = time.perf_counter()
    target, rho = _check_target(problem, target)
    if method == "bg":
        result = bronnimann_goodrich(problem, target, seed, time_limit)
    elif method == "greedy":
        result = greedy(problem, target)
    elif method == "exact":
        result = exact(problem, target, time_limit)
    else:
        result = _auto(problem, target, seed, time_limit, rho)
    W = result.directions if result.directions is not None else _seed_directions(problem)
    lower = lp_bound(problem, rho, W, pool=result.elements)
    if result.lower_bound is not None:
        lower = max(lower, result.lower_bound)
    result.lower_bound = lower
    result.optimal = bool(result.optimal or lower >= result.cost - 1e-9)
    result.elapsed_s = time.perf_counter() - t0
    return result


def _auto(
    problem: CoverProblem, target: float, seed: int | None, time_limit: float, rho: float
) -> CoverResult:
    t0 = time.perf_counter()
    gr = greedy(problem, target)
    if problem.n_elements > POOL_ABOVE:
        pool = np.union1d(_row_pool(problem, gr.directions, rho), gr.elements)
        sub = restrict(problem, pool)
        inner = bronnimann_goodrich(sub, target, seed, time_limit)
        bg = _result(problem, pool[inner.elements], "bg", t0, target, rounds=inner.rounds)
        bg.notes = [f"bg on a pool of {len(pool)} strong candidates"]
    else:
        bg = bronnimann_goodrich(problem, target, seed, time_limit)
    results = [bg, gr]
    if problem.n_elements <= EXACT_LIMIT:
        incumbent = min(results, key=lambda r: (r.cost, r.gamma))
        incumbent.directions = gr.directions
        budget = min(time_limit, AUTO_EXACT_SECONDS)
        results.append(exact(problem, target, budget, incumbent=incumbent))
    best = min(results, key=lambda r: (r.cost, r.gamma, METHODS.index(r.method)))
    bounds = [r.lower_bound for r in results if r.lower_bound is not None]
    return CoverResult(
        best.elements,
        best.probes,
        best.gamma,
        best.cost,
        best.method,
        lower_bound=max(bounds) if bounds else None,
        optimal=any(r.optimal and r.cost <= best.cost for r in results),
        rounds=best.rounds,
        notes=[
            *best.notes,
            *(f"auto: {r.method} gave cost {r.cost:g} in {r.elapsed_s:.3g} s" for r in results),
        ],
        directions=results[-1].directions if len(results) > 2 else gr.directions,
    )
