"""Exact minimum covers: MILP (HiGHS) over lazily generated covering rows."""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import csr_matrix

from planner.cover.bg import bronnimann_goodrich
from planner.cover.bound import lp_bound
from planner.cover.greedy import greedy
from planner.cover.problem import (
    CoverProblem,
    CoverResult,
    _check_target,
    _result,
    _seed_directions,
)
from planner.cover.separate import find_missed
from planner.defaults import DEFAULT_TIME_LIMIT

__all__ = ["exact", "best_heuristic"]


def exact(
    problem: CoverProblem,
    target: float,
    time_limit: float = DEFAULT_TIME_LIMIT,
    incumbent: CoverResult | None = None,
    nodes: int | None = None,
) -> CoverResult:
    """Minimum-count (or minimum-cost) cover by MILP with lazily generated rows.

    Parameters
    ----------
    problem : CoverProblem
    target : float
    time_limit : float
        Seconds for the whole loop: a safety net the user sets (wall clock is not
        reproducible on a loaded machine; ``nodes`` is). On expiry the best certified
        cover is returned (the incumbent, by default the better of bg and greedy) with
        the proven lower bound, so exact never returns a worse cover than the
        heuristics, and a note says the time limit cut the work short.
    incumbent : CoverResult, optional
        A certified cover to fall back on; its discovered directions seed the rows.
    nodes : int, optional
        Deterministic work budget: branch-and-bound nodes of all the MILPs together
        (each MILP counts at least one). The same input gives the same result whatever
        the machine's load, as long as ``time_limit`` does not cut in first. None: no
        budget but the time limit.

    Returns
    -------
    CoverResult
        Certified by hull, with ``lower_bound`` the MILP's proven bound and ``optimal``
        True when it meets the cost. On expiry short of that, the incumbent (its
        ``method`` kept) with the bound reached.

    Raises
    ------
    PlanError
        When ``target`` is below Gamma_all (unreachable) or not a positive number.

    Notes
    -----
    Each MILP covers only the rows (directions) found so far, so its optimum is a lower
    bound on the true one; a solution that the hull certifies is therefore optimal.

    Examples
    --------
    The t-slot's 56 candidates need 3 probes at 1.1 Gamma_all (greedy takes 4); 24
    triples certify, so which one the MILP returns is the solver's choice:

    >>> from planner.cover import CoverProblem
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> target = 1.1 * p.gamma_all
    >>> r = exact(p, target)
    >>> r.count, bool(r.gamma <= target), float(r.lower_bound), r.optimal
    (3, True, 3.0, True)
    """
    t0 = time.perf_counter()
    target, rho = _check_target(problem, target)
    if incumbent is None:
        # bg gets no share of the limit: a cut-short bg returns greedy's cover.
        incumbent = best_heuristic(problem, target)
    W = incumbent.directions
    if W is None:
        W = _seed_directions(problem)
    hits = problem.strength(W) >= rho
    # The LP bound over the starting rows often proves the heuristic cover optimal at once.
    lower = lp_bound(problem, rho, W, pool=incumbent.elements)
    if incumbent.lower_bound is not None:
        lower = max(lower, incumbent.lower_bound)
    rounds = 0
    spent = 0  # MILP nodes
    stop = None  # why the loop ended short of a proof
    while lower < incumbent.cost - 1e-9:
        remaining = time_limit - (time.perf_counter() - t0)
        if remaining <= 0:
            stop = f"exact stopped at its {time_limit:g} s time limit"
            break
        if nodes is not None and spent >= nodes:
            stop = f"exact spent its budget of {nodes} MILP nodes"
            break
        rounds += 1
        left = None if nodes is None else nodes - spent
        status, value, chosen, used = _solve_rows(
            problem, hits, incumbent.cost, remaining, lower=lower, node_limit=left
        )
        spent += max(1, used)
        if status == "infeasible":
            # No cover beats the incumbent even on these rows: the incumbent is optimal.
            lower = incumbent.cost
            break
        if value is not None:
            # The MILP excludes covers costing the incumbent's or more (unit costs), so
            # its bound proves at most that no cheaper cover exists: cap it there.
            lower = max(lower, min(_ceil_bound(value, problem), incumbent.cost))
        if status != "optimal":
            stop = (
                f"exact stopped at its {time_limit:g} s time limit"
                if status == "time"
                else f"exact spent its budget of {nodes} MILP nodes"
            )
            break
        dirs, _ = problem.violations(chosen, target, most=16)
        if not len(dirs):
            return _result(
                problem,
                chosen,
                "exact",
                t0,
                target,
                rounds=rounds,
                lower_bound=lower,
                optimal=True,
                directions=W,
            )
        dirs = _more_rows(problem, chosen, target, dirs)
        W = np.vstack([W, dirs])
        hits = np.hstack([hits, problem.strength(dirs) >= rho])
    optimal = bool(lower >= incumbent.cost - 1e-9)
    if optimal:
        note = f"exact proved optimal the cover {incumbent.method} found"
    else:
        note = f"{stop}; returned the {incumbent.method} cover (lower bound {lower:g})"
    return CoverResult(
        incumbent.elements,
        incumbent.probes,
        incumbent.gamma,
        incumbent.cost,
        "exact" if optimal else incumbent.method,
        lower_bound=lower,
        optimal=optimal,
        elapsed_s=time.perf_counter() - t0,
        rounds=rounds,
        notes=[note],
        directions=W,
        timed_out=bool(stop and "time limit" in stop),
    )


def _more_rows(
    problem: CoverProblem, chosen: np.ndarray, target: float, dirs: np.ndarray
) -> np.ndarray:
    """Rows cutting off ``chosen`` and its neighbours: the violated vertex directions of
    ``chosen`` and of every subset one smaller (any unit direction is a valid row; these
    are the ones near the MILP's current optimum, which is where the next one will sit)."""
    extra = [dirs]
    chosen = np.asarray(chosen, int)
    if len(chosen) > problem.min_elements:
        for j in range(len(chosen)):
            sub = np.delete(chosen, j)
            extra.append(find_missed(problem, sub, target, dirs, most=4)[0])
    out = np.vstack([e for e in extra if len(e)])
    return out[np.isfinite(out).all(axis=1)]


def best_heuristic(
    problem: CoverProblem, target: float, seed: int | None = 0, time_limit: float | None = None
) -> CoverResult:
    """The cheaper (then lower-Gamma) of the bg and greedy covers, with greedy's rows.

    The rows (directions) greedy discovered are kept on the result because they are the
    ones a cover must hit, the best seed for exact's MILP and for the LP bound.

    Parameters
    ----------
    problem : CoverProblem
    target : float
        Gamma to certify.
    seed : int, optional
        bg's seed.
    time_limit : float, optional
        bg's time limit in seconds.

    Returns
    -------
    CoverResult
        bg's or greedy's (``method`` says which), with greedy's ``directions``.

    Examples
    --------
    On the t-slot bg's 3 probes beat greedy's 4:

    >>> from planner.cover import CoverProblem
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> target = 1.1 * p.gamma_all
    >>> r = best_heuristic(p, target)
    >>> r.method, r.count, r.directions.shape[1]
    ('bg', 3, 3)
    """
    gr = greedy(problem, target)
    bg = bronnimann_goodrich(problem, target, seed, time_limit)
    best = min((bg, gr), key=lambda r: (r.cost, r.gamma))
    best.directions = gr.directions
    return best


def _reduce(hits: np.ndarray, costs: np.ndarray, passes: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Set-cover presolve: drop dominated rows and columns of ``hits`` (elements x rows).

    A row whose hit set contains another row's is implied by it; a column whose hit
    set lies inside a no-more-expensive column's can be swapped for it. Both leave the
    optimum of the covering MILP unchanged. Returns (columns kept, rows kept).
    """
    cols = _distinct_columns(hits, costs)
    rows = np.arange(hits.shape[1])
    for _ in range(passes):
        H = hits[np.ix_(cols, rows)].astype(np.float32)
        # Rows: q inside r when q hits nothing r misses; ties broken by index.
        R = H.T @ (1.0 - H)  # [q, r] = elements q hits and r misses
        inside = R == 0
        size = H.sum(axis=0)
        idx = np.arange(len(rows))
        smaller = (size[:, None] < size[None, :]) | (
            (size[:, None] == size[None, :]) & (idx[:, None] < idx[None, :])
        )
        drop_r = (inside & smaller).any(axis=0)
        rows = rows[~drop_r]
        H = H[:, ~drop_r]
        # Columns: j inside k with cost_k <= cost_j (ties by index) is never needed.
        C = H @ (1.0 - H).T  # [j, k] = rows j hits and k misses
        inside = C == 0
        cj = costs[cols]
        jdx = np.arange(len(cols))
        better = (
            (cj[None, :] < cj[:, None])
            | ((cj[None, :] == cj[:, None]) & (H.sum(1)[None, :] > H.sum(1)[:, None]))
            | (
                (cj[None, :] == cj[:, None])
                & (H.sum(1)[None, :] == H.sum(1)[:, None])
                & (jdx[None, :] < jdx[:, None])
            )
        )
        drop_c = (inside & better).any(axis=1)
        if not drop_c.any() and not drop_r.any():
            break
        cols = cols[~drop_c]
    return cols, rows


def _distinct_columns(hits: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """One column per distinct hit set: the cheapest, then the lowest index (sorted).

    The survivor the dominance test in :func:`_reduce` would keep, found by hashing
    packed rows instead of an (n x n) product: the 6-D meshes' elements share hit sets
    three to one (carrier: 1308 elements, 477 distinct sets over greedy's rows)."""
    if hits.shape[0] < 2:
        return np.arange(hits.shape[0])
    packed = np.packbits(hits, axis=1)
    # Sort by (pattern, cost, index): the first of each pattern is the survivor.
    order = np.lexsort((np.arange(len(costs)), costs, *packed.T[::-1]))
    p = packed[order]
    first = np.ones(len(order), bool)
    first[1:] = (p[1:] != p[:-1]).any(axis=1)
    return np.sort(order[first])


def _solve_rows(
    problem: CoverProblem,
    hits: np.ndarray,
    incumbent_cost: float,
    time_limit: float,
    lower: float | None = None,
    node_limit: int | None = None,
) -> tuple[str, float | None, np.ndarray | None, int]:
    """Min-cost cover of the rows ``hits`` (elements x directions) strictly cheaper than
    the incumbent, and at least ``lower`` (a proven bound on the true optimum, so a row
    ``c.x >= lower`` keeps the MILP's optimum a valid bound and lets HiGHS stop at the
    first cover of that cost). Returns (status, value or bound, chosen elements, nodes):
    status "optimal", "infeasible", "time" or "nodes" (a limit cut the search)."""
    cols, keep_rows = _reduce(hits, problem.costs)
    A = csr_matrix(hits[np.ix_(cols, keep_rows)].T.astype(float))
    costs = problem.costs[cols]
    rows = [LinearConstraint(A, lb=np.ones(A.shape[0]), ub=np.inf)]
    if problem.unit_costs:
        rows.append(LinearConstraint(np.ones((1, len(cols))), lb=0, ub=incumbent_cost - 1))
    if lower is not None and lower > 0:
        rows.append(LinearConstraint(costs[None, :], lb=lower - 1e-9, ub=np.inf))
    options = {"time_limit": time_limit, "disp": False}
    if node_limit is not None:
        options["node_limit"] = max(1, int(node_limit))
    res = milp(
        c=costs,
        constraints=rows,
        integrality=np.ones(len(cols)),
        bounds=Bounds(0, 1),
        options=options,
    )
    used = int(getattr(res, "mip_node_count", None) or 0)
    if res.status == 0 and res.x is not None:
        return "optimal", float(res.fun), cols[res.x > 0.5], used
    if res.status == 2:
        return "infeasible", None, None, used
    bound = getattr(res, "mip_dual_bound", None)
    value = float(bound) if bound is not None and np.isfinite(bound) else None
    # scipy says which limit stopped HiGHS only in its message.
    why = "time" if "time" in str(getattr(res, "message", "")).lower() else "nodes"
    return why, value, None, used


def _ceil_bound(value: float, problem: CoverProblem) -> float:
    # With unit costs the optimum is an integer: round the relaxation's bound up.
    return float(math.ceil(value - 1e-6)) if problem.unit_costs else float(value)
