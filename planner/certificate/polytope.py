"""Polytopes of the coupled certificate: vertex bounds per cell, and the ball's own rows.

:mod:`planner.certificate.coupled` bounds, per cell of midpoints, the largest norm of
a displacement d in ``{d : |A_i . d| <= 2 eps}`` (its step 6) and adds the rows the
sigma-ball itself imposes on d given the midpoint (its step 7). Everything here is
vectorized over cells: arrays of shape (N, k, 3).

Examples
--------
>>> import numpy as np
>>> A = np.eye(3)[None] * 2.0  # |2 d_j| <= 1: the cube of half-width 1/2
>>> m, two = _vertex_bounds(A, 1.0, "inf")
>>> bool(abs(m[0] - 0.5) < 1e-8 and abs(two[0] - 0.75**0.5) < 1e-8)
True
"""

from __future__ import annotations

import itertools

import numpy as np

from planner.core.displacement import norm_values

__all__: list[str] = []  # internal to planner.certificate.coupled

# Relative slack of the vertex feasibility test and of the final value (rounding).
_FEASIBLE_RTOL = 1e-9


_SIGNS = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, -1.0], [1.0, -1.0, 1.0], [1.0, -1.0, -1.0]])


def _widen(x: np.ndarray, up: bool) -> np.ndarray:
    return np.nextafter(x, np.inf if up else -np.inf)


def _vertex_bounds(A: np.ndarray, rhs: float, norm: str):
    """Step 6: largest m- and 2-norm of the vertices of ``{d : |A_i d| <= rhs}`` per cell.

    ``A`` has shape (N, k, 3). Every triple of rows with a nonzero determinant and every
    sign pattern gives a candidate ``rhs * num / det`` (Cramer's rule); a candidate is
    kept when it is feasible within a relative ``_FEASIBLE_RTOL`` plus its own rounding
    (about ``size / |det|`` ulps), so no vertex is lost and extra points only raise the
    bound. A triple with a zero determinant defines no vertex. Cells without a
    candidate are unbounded (``inf``).
    """
    N, k, _ = A.shape
    combos = np.array(list(itertools.combinations(range(k), 3)))
    a1, a2, a3 = (A[:, combos[:, j]] for j in range(3))  # (N, M, 3)
    c23, c31, c12 = np.cross(a2, a3), np.cross(a3, a1), np.cross(a1, a2)
    det = np.einsum("nmj,nmj->nm", a1, c23)
    size = np.sqrt((a1 * a1).sum(-1) * (a2 * a2).sum(-1) * (a3 * a3).sum(-1))
    regular = det != 0
    safe = np.where(regular, np.abs(det), 1.0)
    slack = safe * (1.0 + _FEASIBLE_RTOL) + 1e-12 * size  # |A num| <= this: feasible
    # Rows times each cross product, (N, k, M): the sign patterns combine them.
    P = [np.matmul(A, c.transpose(0, 2, 1)) for c in (c23, c31, c12)]
    two = np.zeros(N)
    mnorm = np.zeros(N)
    found = np.zeros(N, bool)
    for sign in _SIGNS:
        load = np.abs(sign[0] * P[0] + sign[1] * P[1] + sign[2] * P[2]).max(axis=1)
        ok = regular & (load <= slack)
        num = sign[0] * c23 + sign[1] * c31 + sign[2] * c12  # (N, M, 3)
        v = np.where(ok[..., None], num * (rhs / safe)[..., None], 0.0)
        two = np.maximum(two, np.sqrt((v * v).sum(-1)).max(axis=1))
        if norm != "2":
            mnorm = np.maximum(mnorm, norm_values(v.reshape(-1, 3), norm).reshape(N, -1).max(1))
        found |= ok.any(axis=1)
    mnorm = two if norm == "2" else mnorm
    bad = ~found | ~np.isfinite(two)
    two, mnorm = np.where(bad, np.inf, two), np.where(bad, np.inf, mnorm)
    scale = 1.0 + 4.0 * _FEASIBLE_RTOL  # the vertices' own rounding
    return mnorm * scale, two * scale


def _bounds_with(A: np.ndarray, ball: np.ndarray, rho: float, eps: float, norm: str):
    """:func:`_vertex_bounds` of the rows ``A`` (right-hand side 2 eps) and the ball's.

    Dropping rows only enlarges the set, so the bound stays proven; the ball's rows are
    dropped in cells where none of them can cut it (``||d||_2 <= rho`` already implies
    them), which saves most of the vertex work inside the ball.
    """
    N = len(A)
    slack = (np.sqrt((ball * ball).sum(-1)) * rho <= 1.0).all(axis=1)
    bm, b2 = np.empty(N), np.empty(N)
    if slack.any():
        bm[slack], b2[slack] = _vertex_bounds(A[slack], 2.0 * eps, norm)
    tight = ~slack
    if tight.any():
        rows = np.concatenate([A[tight], ball[tight] * (2.0 * eps)], axis=1)
        bm[tight], b2[tight] = _vertex_bounds(rows, 2.0 * eps, norm)
    return bm, b2


def _ball_rows(lo, hi, sigma: float, rho: float, norm: str):
    """Step 7: rows ``tau / c`` with ``|tau . d| <= c`` from ``m +- d/2`` in the ball.

    Returns the rows, shape (N, j, 3), and for the 2-ball the cap on ``||d||_2``.
    """
    near = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    if norm == "2":
        # |m|^2 + |m . d| + |d|^2 / 4 <= sigma^2 for the midpoint m; m = center + (|.| <= h).
        room = np.maximum(sigma * sigma - (near * near).sum(axis=1), 0.0)
        center = 0.5 * (lo + hi)
        h = 0.5 * np.linalg.norm(hi - lo, axis=1)
        # A larger right-hand side is a weaker (still proven) row: keep it away from 0.
        rhs = np.maximum(_widen(room + h * rho, True) * (1.0 + 1e-14), 1e-9 * sigma * sigma)
        cap = _widen(2.0 * np.sqrt(room) * (1.0 + 1e-14), True)
        return (center / rhs[:, None])[:, None, :], cap
    # Polytope balls: |tau . (m +- d/2)| <= sigma for every facet normal tau.
    taus = np.eye(3) if norm == "inf" else _SIGNS
    # The smallest |tau . m| over the cell (tau . m is linear: its range's ends).
    top = np.einsum("tj,nj->nt", np.maximum(taus, 0), hi) + np.einsum(
        "tj,nj->nt", np.minimum(taus, 0), lo
    )
    bot = np.einsum("tj,nj->nt", np.maximum(taus, 0), lo) + np.einsum(
        "tj,nj->nt", np.minimum(taus, 0), hi
    )
    least = np.where((bot <= 0) & (top >= 0), 0.0, np.minimum(np.abs(bot), np.abs(top)))
    rhs = np.maximum(2.0 * (sigma - least), 0.0) * (1.0 + 1e-14)
    rhs = np.maximum(rhs, 1e-9 * sigma)
    return taus[None] / rhs[:, :, None], None
