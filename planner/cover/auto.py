"""The automatic method: every heuristic, plus exact where it can finish, best kept."""

from __future__ import annotations

import time

from planner.cover.bg import bronnimann_goodrich
from planner.cover.exact import exact
from planner.cover.greedy import greedy
from planner.cover.problem import CoverProblem, CoverResult
from planner.defaults import DEFAULT_METHOD, DEFAULT_TIME_LIMIT
from planner.errors import PlanError

__all__ = ["METHODS", "EXACT_LIMIT", "solve"]

METHODS = ("bg", "greedy", "exact", "auto")
#: Elements up to which ``auto`` also runs the exact MILP.
EXACT_LIMIT = 1000


def solve(
    problem: CoverProblem,
    target: float,
    method: str = DEFAULT_METHOD,
    seed: int | None = 0,
    time_limit: float = DEFAULT_TIME_LIMIT,
) -> CoverResult:
    """Certified cover for ``target`` by ``method`` ("bg", "greedy", "exact" or "auto").

    ``auto`` runs bg; with at most :data:`EXACT_LIMIT` elements it also runs exact
    within ``time_limit``, otherwise greedy; it returns the cheapest cover (then the
    lowest Gamma) and names the method that produced it.
    """
    if method not in METHODS:
        raise PlanError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "bg":
        return bronnimann_goodrich(problem, target, seed, time_limit)
    if method == "greedy":
        return greedy(problem, target)
    if method == "exact":
        return exact(problem, target, time_limit)
    t0 = time.perf_counter()
    results = [bronnimann_goodrich(problem, target, seed, time_limit), greedy(problem, target)]
    if problem.n_elements <= EXACT_LIMIT:
        incumbent = min(results, key=lambda r: (r.cost, r.gamma))
        incumbent.directions = results[1].directions
        results.append(exact(problem, target, time_limit, incumbent=incumbent))
    best = min(results, key=lambda r: (r.cost, r.gamma, METHODS.index(r.method)))
    bounds = [r.lower_bound for r in results if r.lower_bound is not None]
    lower = max(bounds) if bounds else None
    return CoverResult(
        best.elements,
        best.probes,
        best.gamma,
        best.cost,
        best.method,
        lower_bound=lower,
        optimal=lower is not None and lower >= best.cost - 1e-9,
        elapsed_s=time.perf_counter() - t0,
        rounds=best.rounds,
        notes=[f"auto: {r.method} gave cost {r.cost:g} in {r.elapsed_s:.3g} s" for r in results],
    )
