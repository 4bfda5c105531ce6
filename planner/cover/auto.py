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
)
from planner.cover.subsets import restrict
from planner.cover.swap import swap_down
from planner.defaults import DEFAULT_METHOD, DEFAULT_TIME_LIMIT
from planner.errors import PlanError

__all__ = ["METHODS", "EXACT_LIMIT", "POOL_ABOVE", "AUTO_EXACT_NODES", "solve"]

METHODS = ("bg", "greedy", "exact", "auto")
#: Elements up to which ``auto`` also runs the exact MILP.
EXACT_LIMIT = 1000


#: Work ``auto`` gives exact: MILP branch-and-bound nodes over all its rounds, each round
#: counting at least one (``method="exact"`` has no budget but the time limit). A count,
#: not seconds, so that the same input gives the same plan on a loaded machine (with a
#: 1 s budget the t-slot in the 1-norm took 7 probes under load, 6 quiet); the time
#: limit stays as the user's safety net, and the plan's notes say when it cut in.
AUTO_EXACT_NODES = 48
#: Elements above which ``auto`` runs greedy and bg on a pool of strong candidates
#: (measured on random outlines of 2000-3200 candidates: same counts, 4-5x faster than
#: bg on every candidate; below it ``auto`` also runs exact up to :data:`EXACT_LIMIT`).
POOL_ABOVE = 1500


def solve(
    problem: CoverProblem,
    target: float,
    method: str = DEFAULT_METHOD,
    seed: int | None = 0,
    time_limit: float = DEFAULT_TIME_LIMIT,
) -> CoverResult:
    """Certified cover for ``target`` by ``method`` ("bg", "greedy", "exact" or "auto").

    ``auto`` runs greedy and bg; with at most :data:`EXACT_LIMIT` elements it also runs
    exact, warm-started from the better of them, for :data:`AUTO_EXACT_NODES` MILP
    nodes (a deterministic budget; ``time_limit`` is a safety net). Above :data:`POOL_ABOVE`
    elements greedy and bg run on a pool: the few strongest elements along each of the
    hardest directions, plus the cutting-plane core that reaches Gamma_all
    (:mod:`planner.cover.large`); each cover is then improved by 2-for-1 swaps
    (:func:`planner.cover.swap.swap_down`). One pass over the candidates builds the
    pool, so the plan costs a fraction of one hull of its candidates. It returns the
    cheapest cover (then the lowest Gamma) and names the method that produced it.

    Every result carries a proven ``lower_bound`` on the optimal cost: the covering LP
    over the discovered rows (:func:`planner.cover.bound.lp_bound`), or exact's MILP
    bound where that is higher.

    Parameters
    ----------
    problem : CoverProblem
    target : float
        Gamma to certify (at least Gamma_all).
    method : {"bg", "greedy", "exact", "auto"}
    seed : int, optional
        bg's seed.
    time_limit : float
        Seconds.

    Returns
    -------
    CoverResult
        Certified by hull; ``optimal`` when the lower bound meets its cost.

    Raises
    ------
    PlanError
        An unknown method, or a target below Gamma_all or not a positive number.

    Examples
    --------
    On the t-slot's candidates greedy takes 4 probes; the LP bound cannot prove it
    optimal. ``auto`` keeps the best of its runs (3 probes) and exact proves it:

    >>> from planner.cover import CoverProblem
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> target = 1.1 * p.gamma_all
    >>> g = solve(p, target, method="greedy")
    >>> g.count, float(g.lower_bound), g.optimal
    (4, 3.0, False)
    >>> r = solve(p, target)
    >>> r.count, float(r.lower_bound), r.optimal, bool(r.gamma <= target)
    (3, 3.0, True, True)
    >>> solve(p, target, method="fast")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: method must be one of bg, greedy, exact, auto, got 'fast'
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
    lower = lp_bound(problem, rho, W, pool=result.elements, columns=result.pool)
    if result.lower_bound is not None:
        lower = max(lower, result.lower_bound)
    result.lower_bound = lower
    result.optimal = bool(result.optimal or lower >= result.cost - 1e-9)
    result.elapsed_s = time.perf_counter() - t0
    return result


def _auto(
    problem: CoverProblem, target: float, seed: int | None, time_limit: float, rho: float
) -> CoverResult:
    if problem.n_elements > POOL_ABOVE:
        gr, bg = _pooled(problem, target, seed, time_limit, rho)
    else:
        gr = greedy(problem, target)
        bg = _bg_twice(problem, target, seed, time_limit, gr.directions)
    results = [bg, gr]
    if problem.n_elements <= EXACT_LIMIT:
        incumbent = min(results, key=lambda r: (r.cost, r.gamma))
        incumbent.directions = gr.directions
        results.append(
            exact(problem, target, time_limit, incumbent=incumbent, nodes=AUTO_EXACT_NODES)
        )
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
            # exact's word on its budget or the time limit, when its cover is not kept.
            *(n for r in results[2:] if r is not best for n in r.notes),
            *(f"auto: {r.method} gave cost {r.cost:g} in {r.elapsed_s:.3g} s" for r in results),
        ],
        directions=results[-1].directions if len(results) > 2 else gr.directions,
        pool=gr.pool,
        timed_out=any(r.timed_out for r in results),
    )


def _pooled(
    problem: CoverProblem, target: float, seed: int | None, time_limit: float, rho: float
) -> tuple[CoverResult, CoverResult]:
    """Greedy and bg on the pool of strong candidates; both are covers of ``problem``.

    The pool is the few strongest elements (per cost) along each hard direction of the
    whole set (the cutting-plane core's vertices) plus the core itself, which reaches
    Gamma_all, so every target the whole set reaches the pool reaches too. One pass
    over the candidates builds it; greedy and bg then never see the other elements.
    """
    W = _seed_directions(problem)
    pool = np.union1d(_row_pool(problem, W, rho), problem.core_elements)
    # The pool holds the core, so its Gamma is Gamma_all: no hull of the pool.
    sub = restrict(problem, pool, gamma_all=problem.gamma_all)
    note = f"greedy and bg on a pool of {len(pool)} strong candidates"
    covers = []
    gr = greedy(sub, target, directions=W)
    bg = _bg_twice(sub, target, seed, time_limit, gr.directions)
    # bg's count varies by one with its seed here; 2-for-1 swaps on the pool close it.
    inner = min((bg, gr), key=lambda r: (r.cost, r.gamma))  # only the better one
    better = swap_down(sub, inner.elements, target, rho, gr.directions)
    if len(better) < len(inner.elements):
        inner.elements = better
        note += f"; {inner.method} improved by swaps"
    for name, inner in (("greedy", gr), ("bg", bg)):
        r = _result(problem, pool[inner.elements], name, time.perf_counter(), target)
        r.rounds, r.directions, r.notes, r.pool = inner.rounds, inner.directions, [note], pool
        r.elapsed_s += inner.elapsed_s
        covers.append(r)
    return covers[0], covers[1]


def _bg_twice(
    problem: CoverProblem,
    target: float,
    seed: int | None,
    time_limit: float,
    directions: np.ndarray,
) -> CoverResult:
    """The better of two bg runs (seeds s and s + 1) reweighting from greedy's ranges.

    With the known ranges most rounds need no hull, so one run is 4-10x faster than
    classic bg (measured on the built-ins and random parts of 40-1500 edges), and its
    count varies by one with the seed, so the better of two runs is kept: over those
    parts never worse than classic bg with seed 0, better on gear:12.
    """
    seeds = (seed, None if seed is None else seed + 1)
    runs = [bronnimann_goodrich(problem, target, s, time_limit, directions) for s in seeds]
    return min(runs, key=lambda r: (r.cost, r.gamma))
