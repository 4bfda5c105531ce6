"""Covers with conflicts: the cheapest certified cover whose elements respect spacing cliques.

The covering rows are generated lazily from the hull of each MILP solution, as in
:mod:`planner.cover.exact`; the conflict rows ``sum_{e in clique} x_e <= 1`` come from
:func:`planner.conveyor.layout.conflict_cliques`. A cover is returned only once its own
hull certifies it (:meth:`planner.cover.CoverProblem.violations`), so the spacing never
costs the certificate. With no cliques the problem goes to :func:`planner.cover.solve`.

Examples
--------
>>> import numpy as np
>>> from planner.cover import CoverProblem
>>> G = np.array([[1, 0, 0], [1, 0.01, 0], [0, 1, 0], [0, 0, 1]], float)
>>> problem = CoverProblem(G, eps=0.5)
>>> result = solve_with_conflicts(problem, 2.0, [np.array([0, 1])])
>>> result.elements.tolist(), result.method
([0, 2, 3], 'exact-conflicts')
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import csr_matrix, vstack

from planner.core.displacement import norm_values
from planner.cover import CoverProblem, CoverResult, solve
from planner.defaults import DEFAULT_TIME_LIMIT
from planner.errors import PlanError

__all__ = ["solve_with_conflicts"]

# Violated directions added per round.
_ROWS_PER_ROUND = 16


def _seed(problem: CoverProblem, limit: int = 128) -> np.ndarray:
    """Directions every cover must hit: the top vertices of S for all candidates, and axes."""
    eye = np.eye(problem.dim)
    dirs = [eye / norm_values(eye, problem.norm)[:, None]]
    v = problem.vertices_all
    if v is not None:
        nv = norm_values(v, problem.norm)
        top = np.argsort(-nv, kind="stable")[:limit]
        dirs.append(v[top] / nv[top, None])
    return np.vstack(dirs)


def solve_with_conflicts(
    problem: CoverProblem,
    target: float,
    cliques: Sequence[np.ndarray],
    method: str = "auto",
    time_limit: float = DEFAULT_TIME_LIMIT,
    forced: Sequence[int] = (),
) -> CoverResult:
    """Cheapest certified cover for ``target`` with at most one element per clique.

    Parameters
    ----------
    problem : CoverProblem
    target : float
        Gamma to certify.
    cliques : sequence of int arrays
        Element sets of which at most one may be chosen.
    method : str
        Used only without cliques (passed to :func:`planner.cover.solve`).
    time_limit : float
        Seconds for the MILP loop.
    forced : sequence of int
        Elements every cover must contain (e.g. a prior on a nuisance unknown).

    Raises
    ------
    PlanError
        The target is unreachable under the conflicts, or the MILP ran out of time
        before it found a certified cover.

    Returns
    -------
    planner.cover.CoverResult
        ``method`` ``"exact-conflicts"`` when the conflict MILP ran (its cost is then
        optimal under the conflicts, and ``lower_bound`` says so).

    Examples
    --------
    Elements 0 and 1 (almost the same probe) conflict; forcing 1 in leaves 0 out:

    >>> from planner.cover import CoverProblem
    >>> G = np.array([[1, 0, 0], [1, 0.01, 0], [0, 1, 0], [0, 0, 1]], float)
    >>> problem = CoverProblem(G, eps=0.5)
    >>> r = solve_with_conflicts(problem, 2.0, [np.array([0, 1])], forced=[1])
    >>> r.elements.tolist(), r.method, round(r.gamma, 4)
    ([1, 2, 3], 'exact-conflicts', 1.7378)
    >>> solve_with_conflicts(problem, 2.0, [], method="exact").method  # no conflicts
    'exact'
    >>> solve_with_conflicts(problem, 0.5, [np.array([0, 1])])
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: target Gamma 0.5 is unreachable with beams this far apart: ...
    """
    t0 = time.perf_counter()
    if not (math.isfinite(target) and target > 0):
        raise PlanError(f"target Gamma must be a positive number, got {target}")
    if not len(cliques) and not len(forced):
        return solve(problem, target, method=method, time_limit=time_limit)
    rho = 2.0 * problem.eps / target
    n = problem.n_elements
    lower = np.zeros(n)
    lower[list(forced)] = 1.0
    bounds = Bounds(lower, np.ones(n))
    conflict = None
    if len(cliques):
        rows = np.concatenate([np.full(len(c), i) for i, c in enumerate(cliques)])
        cols = np.concatenate([np.asarray(c, int) for c in cliques])
        conflict = csr_matrix((np.ones(len(cols)), (rows, cols)), shape=(len(cliques), n))
    W = _seed(problem)
    hits = csr_matrix((problem.strength(W) >= rho).T.astype(float))
    rounds = 0
    while True:
        rounds += 1
        remaining = time_limit - (time.perf_counter() - t0)
        if remaining <= 0:
            raise PlanError(
                f"the spacing-constrained cover found no certified layout in {time_limit:g} s"
            )
        constraints = [LinearConstraint(hits, lb=1.0, ub=np.inf)]
        if conflict is not None:
            constraints.append(LinearConstraint(conflict, lb=-np.inf, ub=1.0))
        res = milp(
            problem.costs,
            constraints=constraints,
            integrality=np.ones(n),
            bounds=bounds,
            options={"time_limit": remaining, "disp": False},
        )
        if res.status == 2 or (res.x is None and res.status != 1):
            raise PlanError(
                f"target Gamma {target:.6g} is unreachable with beams this far apart: "
                "lower min_spacing or raise the tolerance"
            )
        if res.x is None:
            raise PlanError(
                f"the spacing-constrained cover found no certified layout in {time_limit:g} s"
            )
        chosen = np.flatnonzero(res.x > 0.5)
        dirs, g = problem.violations(chosen, target, most=_ROWS_PER_ROUND)
        if not len(dirs):
            optimal = res.status == 0
            return CoverResult(
                chosen,
                problem.probes_of(chosen),
                g,
                float(problem.costs[chosen].sum()),
                "exact-conflicts",
                lower_bound=float(res.mip_dual_bound) if optimal else None,
                optimal=optimal,
                elapsed_s=time.perf_counter() - t0,
                rounds=rounds,
                directions=W,
            )
        W = np.vstack([W, dirs])
        hits = vstack([hits, csr_matrix((problem.strength(dirs) >= rho).T.astype(float))])
