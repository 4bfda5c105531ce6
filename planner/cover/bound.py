"""Cheap proven lower bounds on the optimal cover cost, for every plan.

Every unit direction w is a range that any cover must hit, so any finite set of
directions W gives the covering LP ``min c.x, sum_{k in R_w} x_k >= 1 (w in W), x >= 0``
whose value bounds the optimum from below. The LP is solved on a small pool of columns
(the strongest few per row); its dual y is then priced against *every* element and
scaled down until feasible, ``y / max_k (A^T y)_k / c_k``, which keeps the bound valid
whatever the pool missed (weak duality). A few rounds of column generation tighten it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linprog

from planner.cover.large import top_per_direction
from planner.cover.problem import CoverProblem, hit_rows

__all__ = ["lp_bound", "trivial_bound"]

# Columns kept per row in the restricted LP, and pricing rounds (each round is an LP
# solve plus an O(n m) pricing; measured: later rounds rarely raise the rounded bound).
_POOL_PER_ROW = 6
_ROUNDS = 2


def trivial_bound(problem: CoverProblem) -> float:
    """Cost any cover needs before S can be bounded: d probes (or one group).

    Examples
    --------
    >>> import numpy as np
    >>> trivial_bound(CoverProblem(np.eye(3), 0.5, costs=[1.0, 2.0, 4.0]))
    7.0
    """
    if problem._order is not None:
        return float(problem.costs.min())
    return float(np.sort(problem.costs)[: problem.dim].sum())


def lp_bound(
    problem: CoverProblem,
    rho: float,
    directions: np.ndarray,
    pool: np.ndarray | None = None,
    columns: np.ndarray | None = None,
) -> float:
    """A proven lower bound on the optimal cost of hitting every direction at ``rho``.

    Parameters
    ----------
    problem : CoverProblem
    rho : float
        Hitting threshold ``2 eps / target``.
    directions : array_like, shape (m, d)
        Ranges every cover must hit (any unit directions are valid rows).
    pool : array_like of int, optional
        Elements to start the restricted LP with (e.g. the heuristic covers).
    columns : array_like of int, optional
        The restricted LP's starting columns, in place of the strongest few per row
        (a pass over every element); e.g. the pool a large plan was solved on. The
        bound stays valid whatever the columns: pricing checks every element.

    Returns
    -------
    float
        At least :func:`trivial_bound`; rounded up to an integer with unit costs.

    Examples
    --------
    >>> import numpy as np
    >>> p = CoverProblem(np.vstack([np.eye(3), -np.eye(3) * 0.5]), eps=0.5)
    >>> lp_bound(p, 1.0, np.eye(3))
    3.0
    """
    W = np.atleast_2d(np.asarray(directions, float))
    base = trivial_bound(problem)
    if not len(W):
        return base
    strength = _row_pool(problem, W, rho) if columns is None else np.asarray(columns, int)
    cols = np.unique(np.concatenate([strength, np.asarray(pool if pool is not None else [], int)]))
    value = 0.0
    for _ in range(_ROUNDS):
        A = problem.strength_of(cols, W).T >= rho  # rows x pooled columns
        if not A.any(axis=1).all():
            return base  # a row nobody hits: the target is unreachable, no bound to give
        res = linprog(
            problem.costs[cols],
            A_ub=-A.astype(float),
            b_ub=-np.ones(len(W)),
            bounds=(0, None),
            method="highs",
        )
        if res.status != 0:
            return base
        y = np.maximum(-np.asarray(res.ineqlin.marginals, float), 0.0)
        # Price every element: the largest (A^T y)_k / c_k scales y to dual feasibility.
        load = np.zeros(problem.n_elements)
        # Only rows with y > 0 load any element (a basic dual has few of them).
        live = np.flatnonzero(y > 0)
        for block, hits in hit_rows(problem, W[live], rho):
            load += y[live[block]] @ hits
        ratio = load / problem.costs
        worst = float(ratio.max())
        value = max(value, float(y.sum()) / max(1.0, worst))
        if worst <= 1.0 + 1e-9:
            break
        # Column generation: add the most violated elements and solve again.
        add = np.argsort(-ratio, kind="stable")[: 4 * len(W)]
        cols = np.union1d(cols, add[ratio[add] > 1.0 + 1e-9])
    if problem.unit_costs:
        value = float(math.ceil(value - 1e-6))
    return max(base, value)


def _row_pool(problem: CoverProblem, W: np.ndarray, rho: float) -> np.ndarray:
    """The few strongest elements (per cost) of every row: the restricted LP's columns."""
    if problem.unit_costs:
        rows = lambda Wb: problem.strength_rows(Wb, np.float32)  # noqa: E731
    else:
        rows = lambda Wb: problem.strength_rows(Wb, np.float32) / problem.costs  # noqa: E731
    return top_per_direction(rows, problem.n_elements, W, _POOL_PER_ROW)
