"""Optimal experimental design peers: D-, E- and A-optimal selection and Joshi-Boyd.

Each chooses k rows of the weighted gradients G (any dimension d) by a design
criterion of the information matrix G_S^T G_S: maximize log det (D), its smallest
eigenvalue (E), minimize the trace of its inverse (A) -- greedy (sequential selection,
as Xiong, Wang and Li 2004 do for D-optimal CMM points), then refined by single swaps;
or the convex relaxation of D-optimal selection (Joshi and Boyd 2009), rounded, then
swaps. :mod:`planner.peers.select` re-exports them beside the other peers.

Examples
--------
>>> from planner import Part
>>> from planner.planar.probes import candidates
>>> G = candidates(Part.builtin("l-bracket"), 0.5).gradients
>>> len(set(d_optimal(G, 4).tolist())), len(a_optimal(G, 4))
(4, 4)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["d_optimal", "e_optimal", "a_optimal", "joshi_boyd"]

_RIDGE = 1e-9  # keeps early greedy steps (rank < d) well defined


# -- design criteria -------------------------------------------------------------------
# Each criterion scores a stack of information matrices (m, d, d) at once, so a greedy
# step or a swap position tries every candidate in one LAPACK call (n in the thousands
# for meshes).
def _crit_logdet(M: np.ndarray) -> np.ndarray:
    return np.linalg.slogdet(M)[1]


def _crit_min_eig(M: np.ndarray) -> np.ndarray:
    return np.linalg.eigvalsh(M)[..., 0]


def _crit_neg_trace_inv(M: np.ndarray) -> np.ndarray:
    return -np.trace(np.linalg.inv(M), axis1=-2, axis2=-1)


def _info(G: np.ndarray, idx) -> np.ndarray:
    Gs = G[np.asarray(idx, int)]
    return Gs.T @ Gs + _RIDGE * np.eye(G.shape[1])


def _logdet(G, idx) -> float:
    return float(_crit_logdet(_info(G, idx)[None])[0])


def _with_each(base: np.ndarray, Gj: np.ndarray) -> np.ndarray:
    """``base + g g^T`` for every row g of Gj: shape (m, d, d)."""
    return base[None] + Gj[:, :, None] * Gj[:, None, :]


# Candidates that score within this relative margin of the best count as tied: the
# lowest index wins, so symmetric parts (a triangle's six candidates score in pairs)
# choose the same probes whatever the BLAS rounds last.
_TIE = 1e-9


def _first_best(values: np.ndarray) -> int:
    """Index of the first value within ``_TIE`` (relative) of the largest."""
    top = float(np.max(values))
    return int(np.flatnonzero(values >= top - _TIE * max(1.0, abs(top)))[0])


def _greedy_then_swaps(G: np.ndarray, k: int, crit: Callable, swaps: int = 50) -> np.ndarray:
    """Greedy maximization of ``crit`` to k elements, then best-improvement swaps.

    The greedy stage is sequential selection (Xiong, Wang and Li 2004 for D-optimal
    CMM point selection): each step adds the candidate that most improves the
    criterion; ties go to the lowest index.
    """
    n, d = G.shape
    chosen: list[int] = []
    base = _RIDGE * np.eye(d)
    free = np.ones(n, bool)
    for _ in range(min(k, n)):
        rest = np.flatnonzero(free)
        j = int(rest[_first_best(crit(_with_each(base, G[rest])))])
        chosen.append(j)
        free[j] = False
        base = base + np.outer(G[j], G[j])
    return _swap_refine(G, chosen, crit, swaps)


def _swap_refine(G: np.ndarray, chosen: list[int], crit: Callable, swaps: int) -> np.ndarray:
    """Single swaps (one chosen index for its best replacement) until none helps."""
    chosen = list(chosen)
    n = len(G)
    best = float(crit(_info(G, chosen)[None])[0])
    for _ in range(swaps):
        improved = False
        for pos in range(len(chosen)):
            free = np.ones(n, bool)
            free[chosen] = False
            rest = np.flatnonzero(free)
            if not len(rest):
                break
            without = _info(G, chosen) - np.outer(G[chosen[pos]], G[chosen[pos]])
            values = crit(_with_each(without, G[rest]))
            i = _first_best(values)
            # A swap must beat the tie margin, or equal designs would swap forever.
            if values[i] > best + _TIE * max(1.0, abs(best)):
                chosen[pos], best, improved = int(rest[i]), float(values[i]), True
        if not improved:
            break
    return np.sort(np.array(chosen))


def d_optimal(G: np.ndarray, k: int) -> np.ndarray:
    """k indices maximizing log det(G_S^T G_S): greedy, then swaps.

    Parameters
    ----------
    G : (n, d) array
        The candidates' weighted gradients.
    k : int
        How many to choose.

    Returns
    -------
    (k,) int array
        The chosen rows of G, sorted.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> d_optimal(G, 3).tolist()
    [1, 3, 5]
    """
    return _greedy_then_swaps(np.asarray(G, float), k, _crit_logdet)


def e_optimal(G: np.ndarray, k: int) -> np.ndarray:
    """k indices maximizing the smallest eigenvalue of G_S^T G_S: greedy, then swaps.

    Parameters and return as :func:`d_optimal`.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> e_optimal(G, 3).tolist()
    [0, 2, 4]
    """
    return _greedy_then_swaps(np.asarray(G, float), k, _crit_min_eig)


def a_optimal(G: np.ndarray, k: int) -> np.ndarray:
    """k indices minimizing trace((G_S^T G_S)^-1): greedy, then swaps.

    Parameters and return as :func:`d_optimal`.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> a_optimal(G, 3).tolist()  # the triangle's candidates tie in pairs: lowest index wins
    [1, 3, 5]
    """
    return _greedy_then_swaps(np.asarray(G, float), k, _crit_neg_trace_inv)


def joshi_boyd(G: np.ndarray, k: int, swaps: int = 50) -> np.ndarray:
    """Joshi and Boyd's relaxation of D-optimal selection, rounded, then swapped.

    Maximizes ``log det(sum z_i g_i g_i^T) + t sum (log z_i + log(1 - z_i))`` over
    ``sum z = k`` by Newton's method with the equality constraint, lowering the barrier
    weight t; takes the k largest z; then improves log det by single swaps (their
    local optimization).

    Parameters
    ----------
    G : (n, d) array
        The candidates' weighted gradients.
    k : int
        How many to choose (all n when k >= n).
    swaps : int
        Most rounds of single swaps after rounding.

    Returns
    -------
    (k,) int array
        The chosen rows of G, sorted.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> joshi_boyd(G, 3).tolist()
    [0, 2, 4]
    >>> joshi_boyd(G, 10).tolist()  # k >= n: every candidate
    [0, 1, 2, 3, 4, 5]
    """
    G = np.asarray(G, float)
    n = len(G)
    if k >= n:
        return np.arange(n)
    z = np.full(n, k / n)
    for t in (1.0, 1e-1, 1e-2, 1e-3, 1e-4):
        for _ in range(50):
            W = (G * z[:, None]).T @ G + _RIDGE * np.eye(G.shape[1])
            Winv = np.linalg.inv(W)
            P = G @ Winv @ G.T  # P_ij = g_i^T W^-1 g_j
            grad = np.diag(P) + t * (1 / z - 1 / (1 - z))
            H = -(P**2) - t * np.diag(1 / z**2 + 1 / (1 - z) ** 2)
            # Newton step on the plane sum(dz) = 0: solve the KKT system.
            K = np.block([[H, np.ones((n, 1))], [np.ones((1, n)), np.zeros((1, 1))]])
            rhs = np.concatenate([-grad, [0.0]])
            dz = np.linalg.solve(K, rhs)[:n]
            # Stay strictly inside (0, 1).
            step = 1.0
            with np.errstate(divide="ignore", invalid="ignore"):
                lim = np.where(dz < 0, -z / dz, np.where(dz > 0, (1 - z) / dz, np.inf))
            step = min(1.0, 0.99 * float(lim.min()))
            z = z + step * dz
            if float(-grad @ dz) < 1e-10:
                break
    return _swap_refine(G, list(np.argsort(-z, kind="stable")[:k]), _crit_logdet, swaps)
