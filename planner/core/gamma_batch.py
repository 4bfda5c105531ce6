"""Gamma(S) for many gradient matrices at once, by batched vertex enumeration.

A vertex of ``S = {w : |G w| <= 2 eps}`` has three tight rows: ``G_T w = 2 eps s`` for
a triple T and signs s; ``-s`` gives ``-w``, of the same norm, so the first sign is
fixed. By Cramer's rule ``w = 2 eps (s_1 g_2 x g_3 + s_2 g_3 x g_1 + s_3 g_1 x g_2) /
det``; the feasible ones are the vertices, and Gamma is the largest m-norm among them
(every m-norm is convex, so its maximum over S is at a vertex). Everything is
elementwise over the batch, so a row's Gamma does not depend on the batch. Beyond
``ENUMERATE_MAX`` probes the C(k, 3) triples cost more than a hull: each row then goes
to :func:`planner.core.displacement.gamma`, and so does every row of spatial gradients
(6 columns: its vertices have six tight rows, C(k, 6) of them).

Examples
--------
>>> import numpy as np
>>> G = np.eye(3)[None]                   # one matrix: three orthogonal unit gradients
>>> batch_gamma(G, np.ones((1, 3), bool), 0.5, "inf").tolist()
[1.0]
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from planner.core.displacement import gamma
from planner.estimation.chebyshev import ball_norms

__all__ = ["ENUMERATE_MAX", "batch_gamma"]

#: Up to this many probes, Gamma is computed by vertex enumeration (else by qhull).
ENUMERATE_MAX = 14
# Triples with |det| below this fraction of the product of their row norms are singular
# (the same relative threshold as planner.core.displacement's rank test).
_SINGULAR = 1e-10
# Elements of the (rows, triples, k) arrays per chunk: small enough to stay in cache.
_CHUNK_ELEMENTS = 200_000


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _enumerate(G: np.ndarray, eps: float, norm: str, pairs: np.ndarray, trip: np.ndarray):
    """Gamma per row of G (B, k, 3); ``trip`` holds each triple's pair indices."""
    cross = _cross(G[:, pairs[:, 0]], G[:, pairs[:, 1]])  # (B, P, 3): g_i x g_j
    # det(g_m, g_i, g_j) for every probe m and pair (i, j): G w for every candidate
    # vertex is a signed sum of three of these columns, over the det of its triple.
    D = sum(cross[:, :, None, j] * G[:, None, :, j] for j in range(3))  # (B, P, k)
    # det(m, c, a) = -det(m, a, c): the (c, a) columns are the stored (a, c) negated.
    bc, ca, ab = D[:, trip[:, 0]], -D[:, trip[:, 1]], D[:, trip[:, 2]]  # (B, T, k)
    det = bc[:, np.arange(len(trip)), trip[:, 3]]  # row a of det(., b, c): (B, T)
    lengths = ball_norms(G, "2")
    size = lengths[:, trip[:, 3]] * lengths[:, trip[:, 4]] * lengths[:, trip[:, 5]]
    regular = np.abs(det) > _SINGULAR * size
    bound = np.abs(det) * (1.0 + 1e-9)
    values = np.full((len(G), len(trip), 4), -np.inf)
    safe = np.where(regular, det, 1.0)
    c_bc, c_ca, c_ab = cross[:, trip[:, 0]], -cross[:, trip[:, 1]], cross[:, trip[:, 2]]
    plus, minus = bc + ca, bc - ca
    for q, (s2, s3, lhs) in enumerate(
        ((1, 1, plus), (1, -1, plus), (-1, 1, minus), (-1, -1, minus))
    ):
        Gw = lhs + s3 * ab
        inside = np.abs(Gw).max(axis=2) <= bound
        w = (c_bc + s2 * c_ca + s3 * c_ab) * (2.0 * eps / safe)[..., None]
        values[:, :, q] = np.where(inside & regular, ball_norms(w, norm), -np.inf)
    best = values.reshape(len(G), -1).max(axis=1)
    return np.where(best >= 0, best, math.inf)


def _tables(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i < j), and per triple (a, b, c): the pair indices of (b, c), (a, c), (a, b),
    then a, b, c."""
    pairs = np.array(list(combinations(range(k), 2)), dtype=int)
    index = {tuple(p): n for n, p in enumerate(pairs.tolist())}
    rows = [
        (index[(b, c)], index[(a, c)], index[(a, b)], a, b, c)
        for a, b, c in combinations(range(k), 3)
    ]
    return pairs, np.array(rows, dtype=int)


def batch_gamma(G: np.ndarray, used: np.ndarray, eps: float, norm: str = "2") -> np.ndarray:
    """Gamma of each row's read probes.

    Parameters
    ----------
    G : numpy.ndarray, shape (B, k, d)
        Weighted gradients per row (d = 3 planar, 6 spatial).
    used : numpy.ndarray of bool, shape (B, k)
        The probes read in each row (the others are left out).
    eps : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    numpy.ndarray, shape (B,)
        ``inf`` where the read probes leave a direction unconstrained.

    Examples
    --------
    A square read from the left, the right and twice from below; without the second
    bottom probe its rotation is free. The hull of :func:`planner.core.displacement.gamma`
    agrees:

    >>> from planner.planar.part import Part
    >>> from planner.planar.reading_model import ReadingModel
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])
    >>> G = m.weighted_jacobian(np.zeros((2, 3)))
    >>> batch_gamma(G, np.array([[1, 1, 1, 1], [1, 1, 1, 0]], bool), 0.01).round(12).tolist()
    [0.06, inf]
    >>> round(gamma(G[0], 0.01), 12)
    0.06
    """
    G = np.where(used[..., None], np.asarray(G, float), 0.0)
    B, k = used.shape
    d = G.shape[-1]
    out = np.full(B, math.inf)
    if k < d:
        return out
    if k > ENUMERATE_MAX or d != 3:
        for i in range(B):
            if used[i].sum() >= d and np.isfinite(G[i, used[i]]).all():
                out[i] = gamma(G[i, used[i]], eps, norm)
        return out
    pairs, trip = _tables(k)
    chunk = max(1, _CHUNK_ELEMENTS // (len(trip) * k))
    for lo in range(0, B, chunk):
        out[lo : lo + chunk] = _enumerate(G[lo : lo + chunk], eps, norm, pairs, trip)
    return out
