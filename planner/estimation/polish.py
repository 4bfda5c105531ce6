"""An exact last word on readings the batched fit leaves just above eps.

The batched trust-region fit (:func:`planner.estimation.chebyshev.minimax_in_ball`) keeps its
iterates strictly inside the sigma-ball (its LP steps use a barrier), so when the only
poses that explain the readings lie on the ball's surface it stops a hair above eps
and would call consistent readings inconsistent. For those few rows this module runs
a sequential LP solved by HiGHS with the ball's exact faces (the 1- and inf-balls are
polytopes; the 2-ball gets tangent cuts and a radial pull-back onto it), accepting a
step only where the exact worst residual falls.

Examples
--------
>>> from planner import Part, plan
>>> from planner.planar.reading_model import ReadingModel
>>> s = plan(Part.builtin("star"), norm="inf")
>>> m = ReadingModel.of(s)
>>> o_true = np.array([s.sigma, -s.sigma, s.sigma / s.part.radius])  # a corner of the ball
>>> R = m.readings(o_true)[None] + 0.999 * s.eps
>>> o, F = polish_in_ball(m, R, np.ones_like(R, bool), np.zeros((1, 3)), s.sigma, "inf")
>>> bool(F[0] <= s.eps)
True
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import linprog

from planner.core.displacement import parse_norm
from planner.core.pose import pose_scale, weighted
from planner.estimation.chebyshev import ball_norms, finite_jacobian, model_dim, worst_residuals
from planner.planar.reading_model import ReadingModel

__all__ = ["polish_in_ball", "POLISH_ITERS"]

#: Sequential LP steps per row at most.
POLISH_ITERS = 30


def _ball_rows(p: np.ndarray, sigma: float, norm: str) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``A u <= b`` keeping ``p + u`` in the m-ball (tangent cut for m = 2)."""
    d = len(p)
    if norm == "inf":
        eye = np.eye(d)
        A = np.vstack([eye, -eye])
        return A, np.concatenate([sigma - p, sigma + p])
    if norm == "1":
        signs = np.array(list(itertools.product((1.0, -1.0), repeat=d)))
        return signs, sigma - signs @ p
    n = float(np.linalg.norm(p))
    direction = p / n if n > 0 else np.eye(d)[0]
    return direction[None], np.array([sigma - direction @ p])


def polish_in_ball(
    model: ReadingModel,
    R: np.ndarray,
    used: np.ndarray,
    o0: np.ndarray,
    sigma: float,
    norm: str,
    iters: int = POLISH_ITERS,
) -> tuple[np.ndarray, np.ndarray]:
    """Per row, decrease ``max_k |h_k(o) - r_k|`` over the closed sigma-ball by exact LPs.

    Parameters
    ----------
    model : ReadingModel
    R, used : numpy.ndarray, shape (B, k)
    o0 : numpy.ndarray, shape (B, 3)
        Starting poses (pulled back onto the ball where outside it).
    sigma : float
    norm : {"1", "2", "inf"}
    iters : int

    Returns
    -------
    poses : numpy.ndarray, shape (B, 3)
        Poses of the closed ball, never worse than ``o0``.
    values : numpy.ndarray, shape (B,)
        The exact worst residual there.

    Examples
    --------
    Readings of the part shifted right by 0.15, beyond the inf-ball of radius 0.1: the
    left and right probes pull x onto the ball's face, and a little y with a turn
    (``x + y tan(theta)`` is what those two probes see) lowers the worst residual below
    the 0.05 that x = 0.1 alone leaves, where the trust-region fit stops:

    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> R = m.readings(np.array([[0.15, 0.0, 0.0]]))
    >>> used = np.ones((1, 4), bool)
    >>> o, F = polish_in_ball(m, R, used, np.zeros((1, 3)), 0.1, "inf")
    >>> round(float(o[0, 0]), 9), round(float(F[0]), 3)
    (0.1, 0.049)
    >>> from planner.estimation.chebyshev import minimax_in_ball
    >>> round(float(minimax_in_ball(m, R, used, np.zeros((1, 3)), 0.01, 0.1, "inf")[1][0]), 6)
    0.05
    """
    norm = parse_norm(norm)
    rad = model.part.radius
    d = model_dim(model)
    scale = pose_scale(d, rad)
    poses = np.array(o0, float).reshape(-1, d)
    # A start outside the ball is pulled back onto it radially: the values returned
    # are always the worst residual at a pose of the closed ball.
    size = ball_norms(weighted(poses, rad), norm)
    out = size > sigma
    poses[out] *= (sigma * (1.0 - 1e-15) / size[out])[:, None]
    values = worst_residuals(model, poses, R, used)
    for b in range(len(poses)):
        o, F = poses[b].copy(), float(values[b])
        delta = sigma
        for _ in range(iters):
            p = weighted(o[None], rad)[0]
            J_all, h, live = finite_jacobian(model, o[None], used[b][None])
            m = live[0]
            J = J_all[0][m]
            res = R[b, m] - h[0][m]
            A_ball, b_ball = _ball_rows(p, sigma, norm)
            # Variables (u, t): minimise t with |J u - res| <= t, the ball, |u| <= delta.
            k = int(m.sum())
            A = np.vstack(
                [
                    np.hstack([J, -np.ones((k, 1))]),
                    np.hstack([-J, -np.ones((k, 1))]),
                    np.hstack([A_ball, np.zeros((len(A_ball), 1))]),
                ]
            )
            rhs = np.concatenate([res, -res, b_ball])
            bounds = [(-delta, delta)] * d + [(0, None)]
            cost = np.zeros(d + 1)
            cost[d] = 1.0
            lp = linprog(cost, A_ub=A, b_ub=rhs, bounds=bounds, method="highs")
            if lp.status != 0:
                break
            u = lp.x[:d]
            cand = p + u
            # HiGHS meets the ball's faces to its feasibility tolerance (and the 2-ball's
            # tangent cut lets a step out a little): pull the step back onto the ball.
            n = float(ball_norms(cand[None], norm)[0])
            cand = cand * min(1.0, sigma * (1.0 - 1e-15) / n) if n > 0 else cand
            o_new = cand / scale
            F_new = float(worst_residuals(model, o_new[None], R[b : b + 1], used[b][None])[0])
            if F_new < F:
                o, F = o_new, F_new
                delta = min(2.0 * delta, sigma)
            else:
                delta /= 4.0
                if delta < 1e-12 * sigma:
                    break
        inside = ball_norms(weighted(o[None], rad), norm)[0] <= sigma * (1.0 + 1e-12)
        if inside:
            poses[b], values[b] = o, F
    return poses, values
