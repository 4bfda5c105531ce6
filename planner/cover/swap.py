"""Local search on a certified cover: replace two elements by one while it stays certified.

bg's count varies by one with its seed on large candidate sets (measured on random,
gear and wavy outlines of 10^4 edges); a 2-for-1 swap search closes most of that gap
deterministically. Known ranges (unit directions every cover must hit) filter the
replacements with one boolean product, so only a few hulls are computed per pair;
a failed hull adds the range it found to the known ones.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from planner.cover.problem import CoverProblem
from planner.cover.separate import find_missed

__all__ = ["swap_down"]

# Hull checks per removed pair (the filter leaves few candidates; this caps the rest).
_TRIES = 8


def swap_down(
    problem: CoverProblem,
    cover: np.ndarray,
    target: float,
    rho: float,
    directions: np.ndarray,
    max_checks: int = 400,
) -> np.ndarray:
    """A certified cover no larger (nor costlier) than ``cover``, by 2-for-1 swaps.

    Parameters
    ----------
    problem : CoverProblem
        Best kept small (a pool): each pass is O(n_elements x ranges).
    cover : array_like of int
        A certified cover of ``target``.
    target, rho : float
        The Gamma to certify and its hitting threshold ``2 eps / target``.
    directions : array_like, shape (m, d)
        Known ranges (e.g. greedy's discovered directions).
    max_checks : int
        Hull checks allowed in all.

    Returns
    -------
    numpy.ndarray of int
        Sorted elements; ``cover`` itself when no swap succeeds.

    Examples
    --------
    >>> import numpy as np
    >>> G = np.vstack([np.eye(3), [[1.0, 1.0, 1.0]]])
    >>> p = CoverProblem(G, eps=0.5)
    >>> swap_down(p, np.arange(4), 2.0, 0.5, np.eye(3)).tolist()   # drops to 3
    [0, 1, 2]
    """
    current = np.unique(np.asarray(cover, int))
    W = np.atleast_2d(np.asarray(directions, float))
    checks = 0
    improved = True
    while improved and len(current) > problem.min_elements and checks < max_checks:
        improved = False
        H = problem.strength(W) >= rho  # (n_elements, m)
        for pair in combinations(current.tolist(), 2):
            rest = np.setdiff1d(current, pair)
            need = ~H[rest].any(axis=0)
            ok = H[:, need].all(axis=1)
            ok[rest] = False
            cands = np.flatnonzero(ok)
            if not len(cands):
                continue
            # Cheapest first, then the most known ranges hit (a margin for the unknown).
            cands = cands[np.lexsort((-H[cands].sum(axis=1), problem.costs[cands]))]
            cost_pair = problem.costs[list(pair)].sum()
            for c in cands[:_TRIES]:
                if problem.costs[c] > cost_pair or checks >= max_checks:
                    break
                checks += 1
                trial = np.union1d(rest, [c])
                dirs, _ = find_missed(problem, trial, target, W, most=1)
                if not len(dirs):
                    current, improved = trial, True
                    break
                W = np.vstack([W, dirs])
                H = np.hstack([H, problem.strength(dirs) >= rho])
            if improved:
                break
    return current
