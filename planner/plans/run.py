"""Running a cover for a plan: a target Gamma or a fixed number of probes."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from planner.core.displacement import gamma
from planner.cover import CoverProblem, best_with_k, solve
from planner.peers.select import a_optimal, best_addition, d_optimal, max_min, swap_polish

__all__ = ["fixed_k", "CoverRun", "run_cover"]


def fixed_k(
    problem: CoverProblem, k: int, method: str, seed, time_limit: float, multistart: bool = True
):
    """The best k probes the planner finds: a local search on Gamma itself.

    :func:`planner.cover.best_with_k` gives the cover's k probes (filled up to k by the
    probe that lowers Gamma most, where the cover needs fewer). Unless elements are
    groups, single swaps on Gamma
    (:func:`planner.peers.select.swap_polish`) improve them; with ``multistart`` the same
    swaps also start from the max-min greedy and the A- and D-optimal designs, and
    the lowest Gamma wins. Swaps never raise Gamma, so the result is no worse than any of
    its starts (by construction: say so when comparing with those peers).

    Parameters
    ----------
    problem : planner.cover.CoverProblem
    k : int
        The number of probes.
    method : str
        The cover method for the first k (see :func:`planner.cover.solve`).
    seed : int or None
    time_limit : float
        Seconds for an exact method.
    multistart : bool
        Also polish the max-min, A- and D-optimal starts.

    Returns
    -------
    planner.cover.CoverResult

    Examples
    --------
    The best 3 of the rectangle's 8 candidates (a cover within 10% of Gamma_all needs 4;
    3 still bound x, y and theta, at a larger Gamma):

    >>> from planner import Part
    >>> from planner.cover import CoverProblem
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("rectangle"), 0.5).gradients
    >>> r = fixed_k(CoverProblem(G, 0.025, "2"), 3, "greedy", 0, 5.0)
    >>> len(r.probes), round(r.gamma, 4)
    (3, 0.1011)
    """

    t0 = time.perf_counter()
    deadline = t0 + time_limit  # the whole search, swaps included, within the limit
    result = best_with_k(problem, k, method, seed, time_limit)
    # The swaps run even after a claimed optimum: they cost little, and a claim they
    # beat is wrong (seen with the MILP's bisection on 6-D meshes).
    if problem.min_elements != problem.dim or not len(result.probes):
        return result
    G, eps, norm = problem.G, problem.eps, problem.norm
    chosen = [int(j) for j in result.probes]
    while len(chosen) < min(k, len(G)):  # a cover below k: more probes only lower Gamma
        free = np.ones(len(G), bool)
        free[chosen] = False
        chosen.append(best_addition(G, chosen, np.flatnonzero(free), eps, norm)[0])
    starts = {"cover": chosen}
    # The other starts are made even past the deadline (a design each, cheap beside the
    # swaps): the result stays no worse than any of them by construction.
    if multistart and k <= len(G):
        starts.update({"max-min": max_min(G, k, eps, norm), "a-optimal": a_optimal(G, k)})
        starts["d-optimal"] = d_optimal(G, k)
    best_name, best, g = "cover", None, math.inf
    for name, start in starts.items():
        polished = swap_polish(G, start, eps, norm, deadline=deadline)
        value = gamma(G[polished], eps, norm)
        if value < g * (1 - 1e-12):
            best_name, best, g = name, polished, value
    cut = []
    if time.perf_counter() > deadline:
        result.timed_out = True
        cut = [f"fixed k={k}: the {time_limit:g} s time limit cut the swaps on Gamma short"]
    if not g < result.gamma * (1 - 1e-9):
        result.notes = [*result.notes, *cut]
        return result
    note = (
        f"swaps on Gamma from the {best_name} start lowered it from {result.gamma:.6g} to {g:.6g}"
    )
    return replace(result, elements=best, probes=best, gamma=g, notes=[*result.notes, note, *cut])


@dataclass(frozen=True)
class CoverRun:
    """What :func:`run_cover` found: the cover, Gamma_all, the proven count bound, and
    the seconds spent on the hull (Gamma_all) and on the cover.

    Attributes
    ----------
    result : planner.cover.CoverResult
    gamma_all : float
        Gamma with every candidate.
    lower_count : int or None
        A proven lower bound on the probe count (unit costs, no groups, no fixed k).
    hull_s, cover_s : float
        Seconds for Gamma_all and for the cover.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> from planner.plans.checks import check_targets
    >>> G = candidates(Part.builtin("rectangle"), 0.5).gradients
    >>> run = run_cover(G, 0.025, "2", check_targets(None, None, None), "exact", 0, 10.0)
    >>> isinstance(run, CoverRun), len(run.result.probes), run.lower_count
    (True, 4, 4)
    >>> round(run.gamma_all, 4), run.hull_s >= 0 and run.cover_s >= 0
    (0.0707, True)
    """

    result: object
    gamma_all: float
    lower_count: int | None
    hull_s: float = 0.0
    cover_s: float = 0.0


def run_cover(
    G: np.ndarray,
    eps: float,
    norm: str,
    targets: tuple,
    method: str,
    seed,
    time_limit: float,
    groups=None,
    costs=None,
) -> CoverRun:
    """Solve the cover for the checked ``targets`` (:func:`check_targets`) on gradients G.

    The lower bound is a probe count only for unit costs, no groups and no fixed k.

    Parameters
    ----------
    G : numpy.ndarray, shape (n, d)
        Candidate gradients over the planned coordinates.
    eps : float
    norm : str
    targets : tuple
        ``(tolerance, target_gamma, max_probes)`` from :func:`check_targets`.
    method, seed, time_limit
        As for :func:`planner.cover.solve`.
    groups, costs : optional
        Candidate groups chosen all or none, and costs per candidate or group.

    Returns
    -------
    CoverRun

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> from planner.plans.checks import check_targets
    >>> G = candidates(Part.builtin("rectangle"), 0.5).gradients
    >>> run = run_cover(G, 0.025, "2", check_targets(None, None, 3), "exact", 0, 10.0)
    >>> len(run.result.probes), round(run.result.gamma, 4), run.lower_count  # fixed k
    (3, 0.1011, None)
    """
    tolerance, target_gamma, max_probes = targets
    t0 = time.perf_counter()
    problem = CoverProblem(G, eps, norm, groups=groups, costs=costs)
    g_all = problem.gamma_all
    t1 = time.perf_counter()
    if max_probes is not None:
        result = fixed_k(problem, max_probes, method, seed, time_limit)
    else:
        target = target_gamma if target_gamma is not None else (1.0 + tolerance) * g_all
        result = solve(problem, target, method, seed, time_limit)
    lower = result.lower_bound
    lower_count = None
    if lower is not None and problem.unit_costs and groups is None and max_probes is None:
        lower_count = int(lower)
    return CoverRun(result, g_all, lower_count, t1 - t0, time.perf_counter() - t1)
