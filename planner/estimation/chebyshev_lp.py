"""The batched linear algebra under the Chebyshev fit: small SPD solves, ball norms and
the trust-region subproblem's LP.

The linearized subproblems of :func:`planner.estimation.chebyshev.minimax_in_ball` are small LPs
(``dim`` unknowns and the bound tau) solved by a batched log-barrier method: damped
Newton steps on a self-concordant barrier stay strictly feasible with no line search
(Nesterov-Nemirovski), and the 2-norm ball enters exactly through
``-log(sigma^2 - ||p||^2)``, so no polytope approximation is needed. Every row follows
its own barrier schedule and stopping test, and sums run over the small axes only, so a
row's result does not depend on the others in its batch.

Examples
--------
>>> import numpy as np
>>> A = np.array([[[4.0, 2.0], [2.0, 3.0]]])
>>> spd_solve(A, np.array([[2.0, 1.0]])).round(12).tolist()
[[0.5, 0.0]]
"""

from __future__ import annotations

import itertools
from itertools import combinations, product

import numpy as np

from planner.core.displacement import parse_norm

__all__ = ["spd_solve", "ball_norms"]

# Barrier schedule: t grows by this factor once a row is centred (Newton decrement below
# _CENTRED); a row's LP is done when its duality-gap bound nu / t falls below the gap.
_MU = 50.0
_CENTRED = 0.05
_LP_ITERS = 400


def _signs(n: int) -> np.ndarray:
    """The 1-norm ball as a polytope: ``s . p <= sigma`` for the 2^n sign vectors s."""
    return np.array(list(itertools.product((1, -1), repeat=n)), float)


def spd_solve(A: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Solve ``A x = g`` for a batch of small symmetric positive definite matrices.

    An elementwise Cholesky factorization (loops over the small dimension only), so
    each row's result is the same whatever the batch shape.

    Parameters
    ----------
    A : numpy.ndarray, shape (B, n, n)
    g : numpy.ndarray, shape (B, n)

    Returns
    -------
    numpy.ndarray, shape (B, n)

    Examples
    --------
    >>> A = np.array([[[2.0, 0.0], [0.0, 4.0]], [[4.0, 2.0], [2.0, 3.0]]])
    >>> g = np.array([[2.0, 2.0], [2.0, 1.0]])
    >>> spd_solve(A, g).round(12).tolist()
    [[1.0, 0.5], [0.5, 0.0]]
    >>> bool(np.allclose(spd_solve(A, g), np.linalg.solve(A, g[..., None])[..., 0]))
    True
    """
    n = A.shape[-1]
    L = np.zeros_like(A)
    for j in range(n):
        d = A[:, j, j] - sum(L[:, j, q] * L[:, j, q] for q in range(j))
        L[:, j, j] = np.sqrt(np.maximum(d, 1e-300))
        for i in range(j + 1, n):
            off = A[:, i, j] - sum(L[:, i, q] * L[:, j, q] for q in range(j))
            L[:, i, j] = off / L[:, j, j]
    y = np.zeros_like(g)
    for i in range(n):
        y[:, i] = (g[:, i] - sum(L[:, i, q] * y[:, q] for q in range(i))) / L[:, i, i]
    x = np.zeros_like(g)
    for i in reversed(range(n)):
        x[:, i] = (y[:, i] - sum(L[:, q, i] * x[:, q] for q in range(i + 1, n))) / L[:, i, i]
    return x


def ball_norms(w: np.ndarray, norm: str) -> np.ndarray:
    """Row-wise m-norm of weighted displacements ``(..., n)``, by elementwise formulas
    (coordinates summed left to right, so a row's norm does not depend on its batch).

    Examples
    --------
    >>> ball_norms(np.array([[3.0, -4.0, 0.0]]), "2").tolist()
    [5.0]
    >>> ball_norms(np.array([[3.0, -4.0, 1.0]]), "1").tolist()
    [8.0]
    >>> ball_norms(np.array([[1.0, -2.0, 0.0, 0.0, 3.0, 0.5]]), "inf").tolist()
    [3.0]
    """
    a = np.abs(np.asarray(w, float))
    m = parse_norm(norm)
    n = a.shape[-1]
    if m == "1":
        out = a[..., 0] + a[..., 1]
        for i in range(2, n):
            out = out + a[..., i]
        return out
    if m == "inf":
        out = np.maximum(a[..., 0], a[..., 1])
        for i in range(2, n):
            out = np.maximum(out, a[..., i])
        return out
    out = a[..., 0] ** 2 + a[..., 1] ** 2
    for i in range(2, n):
        out = out + a[..., i] ** 2
    return np.sqrt(out)


def _lp_rows(Jw, b, used, p0, delta, sigma, norm):
    """The LP's linear rows ``a . z <= c`` over z = (u, tau), with their weights."""
    B, k = b.shape
    n = Jw.shape[-1]
    box = np.stack([np.eye(n), -np.eye(n)]).reshape(2 * n, n)
    hi = np.repeat(delta[:, None], 2 * n, axis=1)
    if norm == "inf":  # the inf-ball is a box too: keep the tighter bound per side
        hi = np.minimum(hi, sigma - np.concatenate([p0, -p0], axis=1))
    blocks = [
        (np.concatenate([Jw, -np.ones((B, k, 1))], axis=2), b, used),
        (np.concatenate([-Jw, -np.ones((B, k, 1))], axis=2), -b, used),
        (np.broadcast_to(np.hstack([box, np.zeros((2 * n, 1))]), (B, 2 * n, n + 1)), hi, None),
    ]
    if norm == "1":
        signs = _signs(n)
        sp = sum(signs[None, :, i] * p0[:, None, i] for i in range(n))
        rows = np.hstack([signs, np.zeros((len(signs), 1))])
        blocks.append((np.broadcast_to(rows, (B, len(signs), n + 1)), sigma - sp, None))
    A = np.concatenate([blk[0] for blk in blocks], axis=1)
    c = np.concatenate([blk[1] for blk in blocks], axis=1)
    wt = np.concatenate(
        [np.ones(blk[1].shape) if blk[2] is None else blk[2].astype(float) for blk in blocks],
        axis=1,
    )
    return A, c, wt


def _slacks(A, c, z):
    return c - sum(A[..., j] * z[:, None, j] for j in range(z.shape[1]))


def _lp_fit(Jw, b, used, p0, delta, sigma, norm, scale, gap, target=None):
    """Batched ``argmin_u max_k |Jw_k u - b_k|`` with ``|u_i| <= delta``, ``p0 + u`` in ball.

    ``p0`` must lie strictly inside the ball; ``scale`` sets the starting bound's margin,
    ``gap`` the absolute accuracy; a row also stops once its linearized worst residual
    is at most its ``target`` (any such step will do), or when its slacks reach the
    rounding level of its data. Returns u, strictly feasible.
    """
    B, k = b.shape
    n = Jw.shape[-1]
    A, c, wt = _lp_rows(Jw, b, used, p0, delta, sigma, norm)
    two = norm == "2"
    nu = wt.sum(axis=1) + (1.0 if two else 0.0)
    z = np.zeros((B, n + 1))
    z[:, n] = np.where(used, np.abs(b), 0.0).max(axis=1) + scale
    t = nu / z[:, n]
    floor = 1e-14 * (np.abs(c).max(axis=1) + z[:, n])
    goal = np.full(B, -np.inf) if target is None else np.asarray(target, float)
    res_rows = wt[:, : 2 * k] > 0
    active = np.ones(B, bool)
    for _ in range(_LP_ITERS):
        rows = np.flatnonzero(active)
        if rows.size == 0:
            break
        Ar, wr, zr, tr = A[rows], wt[rows], z[rows], t[rows]
        s = _slacks(Ar, c[rows], zr)
        inv = wr / s
        g = np.stack([(inv * Ar[..., j]).sum(axis=1) for j in range(n + 1)], axis=1)
        g[:, n] += tr
        inv2 = inv / s
        H = np.empty((rows.size, n + 1, n + 1))
        for i in range(n + 1):
            for j in range(i + 1):
                H[:, i, j] = H[:, j, i] = (inv2 * Ar[..., i] * Ar[..., j]).sum(axis=1)
        if two:
            p = p0[rows] + zr[:, :n]
            q = sigma**2 - _sq_norm(p)
            g[:, :n] += 2.0 * p / q[:, None]
            for i in range(n):
                H[:, i, i] += 2.0 / q
                for j in range(n):
                    H[:, i, j] += 4.0 * p[:, i] * p[:, j] / q**2
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            dz = -spd_solve(H, g)
            dec = -sum(g[:, j] * dz[:, j] for j in range(n + 1))
            lam = np.sqrt(np.where(np.isfinite(dec), np.maximum(dec, 0.0), np.inf))
            # Damped Newton (step 1 / (1 + lambda)) stays in the domain of a
            # self-concordant barrier; near the centre the full step does too.
            step = np.where(lam < 0.25, 1.0, 1.0 / (1.0 + lam))
            z_new = zr + step[:, None] * dz
            s_new = _slacks(Ar, c[rows], z_new)
            ok = np.isfinite(z_new).all(axis=1) & (s_new.min(axis=1) > 0)
            if two:
                p = p0[rows] + z_new[:, :n]
                ok &= sigma**2 - _sq_norm(p) > 0
        z[rows[ok]] = z_new[ok]
        lin = z_new[:, n] - np.where(res_rows[rows], s_new[:, : 2 * k], np.inf).min(axis=1)
        centred = lam < _CENTRED
        done = ~ok | (centred & (nu[rows] / tr <= gap)) | (lin <= goal[rows])
        done |= s_new.min(axis=1) <= floor[rows]
        t[rows] = np.where(centred & ~done, tr * _MU, tr)
        active[rows[done]] = False
    return z[:, :n]


def _sq_norm(p: np.ndarray) -> np.ndarray:
    """Row-wise squared 2-norm, summed left to right (batch-independent)."""
    out = p[:, 0] ** 2 + p[:, 1] ** 2
    for i in range(2, p.shape[1]):
        out = out + p[:, i] ** 2
    return out


def _chebyshev_vertices(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Linearized ``argmin_x max_k |J_k x - b_k|`` by vertex enumeration (no ball).

    Kept for callers of the former estimator; the estimator itself uses
    :func:`planner.estimation.chebyshev.minimax_in_ball`. With 3 rows or fewer the fit is least
    squares (exact when J has full rank); when no 4-row vertex is regular (J of rank
    below 3), the least squares solution is returned instead of failing.
    """

    J = np.asarray(J, float)
    b = np.asarray(b, float)
    k = len(b)
    if k <= 3:
        return np.linalg.lstsq(J, b, rcond=None)[0]
    subsets = np.array(list(combinations(range(k), 4)), dtype=int)
    signs = np.array([(1, *rest) for rest in product((1, -1), repeat=3)], float)
    S = np.repeat(subsets, len(signs), axis=0)
    sg = np.tile(signs, (len(subsets), 1))
    A = np.concatenate([J[S], -sg[..., None]], axis=2)
    scale = np.abs(A).max()
    ok = np.abs(np.linalg.det(A)) > 1e-12 * scale**4 if scale > 0 else np.zeros(len(A), bool)
    if not ok.any():
        return np.linalg.lstsq(J, b, rcond=None)[0]
    sol = np.linalg.solve(A[ok], b[S[ok]][..., None])[..., 0]
    worst = np.abs(sol[:, :3] @ J.T - b).max(axis=1)
    return sol[int(np.argmin(worst)), :3]
