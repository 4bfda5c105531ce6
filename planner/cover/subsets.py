"""Shrinking a certified cover: drop what is not needed, or find its smallest subset.

:func:`prune` removes elements one by one while the rest still certifies;
:func:`smallest_subcover` searches subsets of increasing size exhaustively;
:func:`restrict` poses the same problem on a subset of the elements (a pool).
Generic in the dimension of the gradients, like :mod:`planner.cover.problem`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import combinations

import numpy as np

from planner.cover.problem import CoverProblem
from planner.cover.separate import find_missed

__all__ = ["prune", "smallest_subcover", "restrict"]


def prune(
    problem: CoverProblem,
    elements: np.ndarray,
    target: float,
    order: Sequence[int] | None = None,
    directions: np.ndarray | None = None,
) -> np.ndarray:
    """Drop elements one at a time while the cover stays certified.

    ``order`` gives the removal attempts (default: most expensive, then last first).
    ``directions`` (known ranges) let a failed attempt be seen without a hull in 5 or
    more dimensions (:func:`planner.cover.separate.find_missed`); the verdicts, and so
    the result, are those of the hull.

    Parameters
    ----------
    problem : CoverProblem
    elements : array_like of int
        A certified cover for ``target``.
    target : float
        Gamma to keep certified.
    order : sequence of int, optional
        Elements to try removing, in order.
    directions : array_like, shape (m, d), optional
        Known ranges (unit directions).

    Returns
    -------
    numpy.ndarray of int
        A cover from which no single element (tried in ``order``) can be dropped;
        minimal for inclusion, not necessarily of minimum size.

    Examples
    --------
    All 56 candidates of the t-slot prune to 4; the optimum is 3
    (:func:`smallest_subcover`, :func:`planner.cover.exact.exact`):

    >>> import numpy as np
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> kept = prune(p, np.arange(p.n_elements), 1.1 * p.gamma_all)
    >>> p.n_elements, kept.tolist(), bool(p.gamma(kept) <= 1.1 * p.gamma_all)
    (56, [0, 2, 21, 23], True)
    """
    current = list(np.unique(elements))
    if order is None:
        order = sorted(current, key=lambda e: (-problem.costs[e], -e))
    for e in order:
        if e not in current or len(current) <= 1:
            continue
        trial = [x for x in current if x != e]
        if not len(find_missed(problem, np.array(trial), target, directions)[0]):
            current = trial
    return np.array(current, int)


def smallest_subcover(
    problem: CoverProblem,
    elements: np.ndarray,
    target: float,
    budget: int = 4000,
    directions: np.ndarray | None = None,
) -> np.ndarray:
    """The smallest (then cheapest) certified sub-cover of a small cover, by enumeration.

    Tries subsets in order of size, each certified by hull, within ``budget`` subsets;
    returns ``elements`` unchanged when none smaller is found in budget. Used on bg's
    net, whose size does not depend on n, so the work stays constant per call.

    ``directions`` (known ranges, unit directions) skip the hull of any subset that
    misses one of them clearly (it cannot be certified), which changes nothing but the
    time: in 6-D a hull costs ~10 ms and most subsets miss a known range.

    Parameters
    ----------
    problem : CoverProblem
    elements : array_like of int
        A certified cover for ``target`` (a few elements: the work is up to ``budget``
        hulls).
    target : float
        Gamma to certify.
    budget : int
        Most subsets tried: the enumeration stops at the first size whose subsets
        would not all fit.
    directions : array_like, shape (m, d), optional
        Known ranges (unit directions).

    Returns
    -------
    numpy.ndarray of int
        The smallest certified subset found (cheapest, then lowest Gamma, among those).

    Examples
    --------
    Greedy's 4 t-slot probes with one of the optimal triples among 7: the triple is
    found. No 3 of greedy's own 4 certify, so those come back unchanged.

    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> target = 1.1 * p.gamma_all
    >>> smallest_subcover(p, [0, 2, 21, 23, 18, 27, 51], target).tolist()
    [18, 27, 51]
    >>> smallest_subcover(p, [0, 2, 21, 23], target).tolist()
    [0, 2, 21, 23]
    """
    elements = np.unique(np.asarray(elements, int))
    m = len(elements)
    low = problem.min_elements
    checks = 0
    if directions is not None and len(directions):
        rho = 2.0 * problem.eps / target
        # Missed by a clear margin only, so the hull's own slack decides the rest.
        H = problem.strength_of(elements, directions) >= rho * (1.0 - 1e-6)
        hit = {e: H[i] for i, e in enumerate(elements.tolist())}
    else:
        hit = None

    def certified(sub: tuple) -> bool:
        if hit is not None and not np.logical_or.reduce([hit[e] for e in sub]).all():
            return False
        return not len(find_missed(problem, np.array(sub), target, directions)[0])

    for k in range(low, m):
        combos = math.comb(m, k)
        if checks + combos > budget:
            break
        found = [np.array(sub) for sub in combinations(elements.tolist(), k) if certified(sub)]
        checks += combos
        if found:
            return min(found, key=lambda e: (problem.costs[e].sum(), problem.gamma(e)))
    return elements


def restrict(
    problem: CoverProblem, elements: np.ndarray, gamma_all: float | None = None
) -> CoverProblem:
    """The same problem on a subset of its elements (rows of the result map to ``elements``).

    Any cover of the restricted problem is a cover of the original one with the same
    Gamma (certification uses only the chosen gradients); its optimum can only be worse.
    ``gamma_all`` is the subset's Gamma where the caller knows it (a pool holding the
    cutting-plane core reaches the whole set's Gamma_all), saving its hull: in 6-D that
    hull of a few hundred candidates takes about a second.

    Parameters
    ----------
    problem : CoverProblem
    elements : array_like of int
        The elements kept, in the order of the new problem's rows.
    gamma_all : float, optional
        Gamma of the subset, where the caller knows it.

    Returns
    -------
    CoverProblem

    Examples
    --------
    >>> import numpy as np
    >>> from planner.cover.problem import CoverProblem
    >>> G = np.vstack([np.eye(3), -np.eye(3), np.ones((1, 3)) / 3])
    >>> problem = CoverProblem(G, eps=0.5)
    >>> sub = restrict(problem, [0, 1, 2])
    >>> sub.n_elements, float(round(sub.gamma_all, 6))
    (3, 1.732051)
    >>> restrict(problem, [0, 1, 2], gamma_all=2.0).gamma_all  # taken as given
    2.0
    """
    elements = np.asarray(elements, int)
    if problem._order is None:
        out = CoverProblem(
            problem.G[elements], problem.eps, problem.norm, costs=problem.costs[elements]
        )
    else:
        probes = [problem.groups[e] for e in elements]
        flat = np.concatenate(probes)
        sizes = np.cumsum([0] + [len(p) for p in probes])
        groups = [np.arange(sizes[i], sizes[i + 1]) for i in range(len(probes))]
        out = CoverProblem(
            problem.G[flat],
            problem.eps,
            problem.norm,
            groups=groups,
            costs=problem.costs[elements],
        )
    out._known_gamma = None if gamma_all is None else float(gamma_all)
    return out
