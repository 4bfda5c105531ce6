"""The Chebyshev fit on the exact reading model, inside the sigma-ball, batched.

``minimax_in_ball`` minimizes ``F(o) = max_k |h_k(o) - r_k|`` over the ball
``{o : ||(x, y, R theta)||_m <= sigma}`` for many reading vectors at once, by Madsen's
trust-region method for minimax problems (K. Madsen, *An algorithm for minimax solution
of overdetermined systems of non-linear equations*, 1975): at the current pose, the
linearized fit is solved inside a box of half-width Delta and the ball; the step is
kept only if the exact F falls by at least 1% of what the linearization predicted, and
Delta grows or shrinks with that ratio. F never increases, so the iteration cannot
cycle, and every limit point is a stationary point of F on the ball (Madsen's
theorem); each row stops on its own when its predicted decrease vanishes.

The linearized subproblems are small LPs, solved by the batched log-barrier method of
:mod:`planner.estimation.chebyshev_lp` (where :func:`spd_solve` and :func:`ball_norms` live; they
are importable from here too).

Examples
--------
>>> import numpy as np
>>> ball_norms(np.array([[3.0, -4.0, 0.0]]), "2").tolist()
[5.0]
"""

from __future__ import annotations

import numpy as np

from planner.core.displacement import parse_norm
from planner.core.pose import pose_scale, weighted
from planner.estimation.chebyshev_lp import (  # noqa: F401 - _chebyshev_vertices: kept importable
    _chebyshev_vertices,
    _lp_fit,
    ball_norms,
    spd_solve,
)
from planner.planar.reading_model import ReadingModel

__all__ = [
    "spd_solve",
    "ball_norms",
    "minimax_in_ball",
    "lawson_in_ball",
    "worst_residuals",
    "finite_jacobian",
    "model_dim",
    "LAWSON_ITERS",
]

#: Lawson iterations before a row goes to the trust-region fit (most stop within 3).
LAWSON_ITERS = 6


def model_dim(model) -> int:
    """Pose coordinates of a reading model: its ``dim`` (3 for planar models without one).

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.reading_model import MeshReadingModel
    >>> tet = Mesh.builtin("tetrahedron")
    >>> model_dim(MeshReadingModel(tet, [tet.centroid - [0, 0, 50.0]], [[0, 0, 1.0]]))
    6
    >>> model_dim(object())  # no ``dim``: a planar model of an older interface
    3
    """
    return int(getattr(model, "dim", 3))


def worst_residuals(model: ReadingModel, poses, R: np.ndarray, used: np.ndarray) -> np.ndarray:
    """``max_k |h_k(o) - r_k|`` over the probes read, per row (0 with none read).

    A probe read whose ray misses the part at the pose (the model reads NaN, possible
    on meshes far outside the ball) counts as an infinite residual.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> R = m.readings(np.array([[0.1, 0.0, 0.0]]))  # the part shifted right by 0.1
    >>> worst_residuals(m, np.zeros((1, 3)), R, np.ones((1, 4), bool)).round(12).tolist()
    [0.1]
    >>> worst_residuals(m, np.zeros((1, 3)), R, np.array([[False, False, True, True]])).tolist()
    [0.0]
    """
    res = np.abs(model.readings(poses) - np.where(used, R, 0.0))
    res = np.where(np.isnan(res), np.inf, res)
    return np.where(used, res, 0.0).max(axis=-1)


def finite_jacobian(model: ReadingModel, poses, used: np.ndarray):
    """Weighted Jacobian and readings at ``poses`` with the rows of probes not read, or
    whose ray misses there, zeroed: (J, h, live) with ``live`` the rows kept.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> J, h, live = finite_jacobian(m, np.zeros((1, 3)), np.array([[True, True, True, False]]))
    >>> live.tolist(), h.tolist()
    ([[True, True, True, False]], [[1.0, 1.0, 1.0, 0.0]])
    >>> (np.round(J[0], 6) + 0.0).tolist()  # g = (n_x, n_y, (p_perp . n) / R) / (n . l)
    [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, -0.353553], [0.0, 0.0, 0.0]]
    """
    both = getattr(model, "readings_and_weighted_jacobian", None)  # one pass on meshes
    h, J = both(poses) if both is not None else (model.readings(poses), None)
    J = model.weighted_jacobian(poses) if J is None else J
    live = used & np.isfinite(h) & np.isfinite(J).all(axis=-1)
    return np.where(live[..., None], J, 0.0), np.where(live, h, 0.0), live


def minimax_in_ball(
    model: ReadingModel,
    R: np.ndarray,
    used: np.ndarray,
    o0: np.ndarray,
    eps: float,
    sigma: float,
    norm: str,
    stop_below: float | None = None,
    max_iter: int = 40,
) -> tuple[np.ndarray, np.ndarray]:
    """Minimize ``max_k |h_k(o) - r_k|`` over the sigma-ball, for B reading vectors.

    Parameters
    ----------
    model : ReadingModel
    R : numpy.ndarray, shape (B, k)
        Readings (entries where ``used`` is False are ignored).
    used : numpy.ndarray of bool, shape (B, k)
    o0 : numpy.ndarray, shape (B, 3)
        Starting poses; moved strictly inside the ball if they are not. A start where a
        read ray misses the part (infinite F) is replaced by the nominal pose where F
        is finite there: from a miss the linearization cannot pull that probe back.
    eps : float
        Reading error bound: the scale of the stopping tolerances (1e-10 eps).
    sigma : float
    norm : {"1", "2", "inf"}
    stop_below : float, optional
        A row stops as soon as its F is at most this (any such pose will do).
    max_iter : int
        Trust-region iterations at most (F decreases monotonically in any case).

    Returns
    -------
    poses : numpy.ndarray, shape (B, 3)
        Poses inside the ball (the minimizers, or the first below ``stop_below``).
    values : numpy.ndarray, shape (B,)
        F at those poses, on the exact model.

    Examples
    --------
    A left reading 0.04 too long, against a right one that says the opposite: the best
    fit splits the difference (x = 0.02) and leaves 0.02 on both, more than eps = 0.01.

    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> R = m.readings(np.zeros((1, 3)))
    >>> R[0, 0] += 0.04
    >>> o, F = minimax_in_ball(m, R, np.ones((1, 4), bool), np.zeros((1, 3)), 0.01, 0.5, "2")
    >>> np.round(o, 9).tolist(), round(float(F[0]), 9)
    ([[0.02, 0.0, 0.0]], 0.02)
    """
    norm = parse_norm(norm)
    rad = model.part.radius
    n = model_dim(model)
    scale = pose_scale(n, rad)
    p = weighted(np.atleast_2d(o0), rad)
    # A strictly interior start keeps the barrier subproblems strictly feasible.
    nrm = ball_norms(p, norm)
    p = p * np.minimum(1.0, 0.999 * sigma / np.maximum(nrm, 1e-300))[:, None]
    o = p / scale
    F = worst_residuals(model, o, R, used)
    blind = np.flatnonzero(~np.isfinite(F))
    if blind.size:
        # A start where a read ray misses (an oversized ball, far from the part) gives
        # the linearization nothing to pull that probe back with: start those rows at
        # the nominal pose instead, where every ray of a valid plan meets the part.
        F0 = worst_residuals(model, np.zeros((blind.size, n)), R[blind], used[blind])
        back = blind[F0 < F[blind]]
        o[back], p[back], F[back] = 0.0, 0.0, F0[F0 < F[blind]]
    delta = np.full(len(o), 2.0 * sigma)
    tiny = 1e-10 * eps
    active = np.ones(len(o), bool)
    for it in range(max_iter):
        if stop_below is not None:
            active &= F > stop_below
        rows = np.flatnonzero(active)
        if rows.size == 0:
            break
        # Inside the ball every ray of a valid plan meets the part; a probe whose ray
        # misses anyway drops out of the linearization (its residual stays infinite).
        Jw, h, m = finite_jacobian(model, o[rows], used[rows])
        b = np.where(m, R[rows] - h, 0.0)
        # A first step only needs to clear stop_below with a little room for the second
        # order; later ones solve their LP fully, as the convergence theorem assumes.
        target = None if stop_below is None or it else np.full(rows.size, 0.99 * stop_below)
        u = _lp_fit(Jw, b, m, p[rows], delta[rows], sigma, norm, eps, 1e-3 * tiny, target)
        lin = sum(Jw[..., j] * u[:, None, j] for j in range(n)) - b
        pred = F[rows] - np.where(m, np.abs(lin), 0.0).max(axis=1)
        o_new = o[rows] + u / scale
        F_new = worst_residuals(model, o_new, R[rows], used[rows])
        stationary = pred <= tiny
        with np.errstate(divide="ignore", invalid="ignore"):
            ared = F[rows] - F_new  # inf - inf where both poses miss
            rho = np.where(stationary, 0.0, ared / pred)
        # From a pose where a read ray misses, reaching one where every ray hits is
        # progress; staying where one misses is not (inf / inf says neither).
        lost = ~np.isfinite(F[rows])
        rho = np.where(lost, np.where(np.isfinite(F_new), 1.0, 0.0), rho)
        accept = ~stationary & (rho >= 0.01)
        step = np.abs(u).max(axis=1)
        # Madsen's update: shrink on poor agreement, grow on good agreement.
        grown = np.where(rho > 0.75, np.maximum(delta[rows], 2 * step), delta[rows])
        new_delta = np.where(rho < 0.25, step / 4.0, grown)
        delta[rows] = np.minimum(new_delta, 2.0 * sigma)
        acc = rows[accept]
        o[acc], p[acc], F[acc] = o_new[accept], weighted(o_new[accept], rad), F_new[accept]
        active[rows[stationary | (delta[rows] <= 1e-13 * max(sigma, 1.0))]] = False
    return o, F


def lawson_in_ball(
    model: ReadingModel,
    R: np.ndarray,
    used: np.ndarray,
    o0: np.ndarray,
    sigma: float,
    norm: str,
    stop_below: float,
    iters: int = LAWSON_ITERS,
) -> tuple[np.ndarray, np.ndarray]:
    """Lawson's reweighted least squares toward the Chebyshev fit, for B reading vectors.

    Each iteration multiplies each probe's weight by its absolute residual (Lawson,
    1961: the weights converge to the minimax fit's multipliers) and takes one
    Gauss-Newton step of the weighted least squares on the exact model. It is cheap
    (one 3x3 solve per row and iteration) and, where the readings are consistent,
    usually finds a pose within ``stop_below`` in a few iterations; it proves nothing
    when it does not (:func:`minimax_in_ball` decides those rows).

    Parameters
    ----------
    model : ReadingModel
    R, used : numpy.ndarray, shape (B, k)
    o0 : numpy.ndarray, shape (B, 3)
        Starting poses (the least-squares fit, say).
    sigma : float
    norm : {"1", "2", "inf"}
    stop_below : float
        A row stops at its first pose of the ball with F at most this.
    iters : int

    Returns
    -------
    poses : numpy.ndarray, shape (B, 3)
        Per row the pose of the ball with the least F visited (``o0`` if none was).
    values : numpy.ndarray, shape (B,)
        F there on the exact model (``inf`` where no visited pose lies in the ball).

    Examples
    --------
    Exact readings of a displaced part, from the nominal pose: a pose that explains
    them is found.

    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> o_true = np.array([[0.1, -0.05, 0.02]])
    >>> R = m.readings(o_true)
    >>> o, F = lawson_in_ball(m, R, np.ones((1, 4), bool), np.zeros((1, 3)), 0.5, "2", 1e-9)
    >>> np.round(o, 9).tolist(), bool(F[0] <= 1e-9)
    ([[0.1, -0.05, 0.02]], True)
    """
    norm = parse_norm(norm)
    rad = model.part.radius
    n = model_dim(model)
    scale = pose_scale(n, rad)
    o = np.array(o0, float).reshape(-1, n)
    r = np.where(used, R, 0.0)
    inside = ball_norms(weighted(o, rad), norm) <= sigma
    best_o = o.copy()
    best_F = np.where(inside, worst_residuals(model, o, R, used), np.inf)
    w = used.astype(float)
    active = best_F > stop_below
    for _ in range(iters):
        rows = np.flatnonzero(active)
        if rows.size == 0:
            break
        J, h, live = finite_jacobian(model, o[rows], used[rows])
        res = np.where(live, r[rows] - h, 0.0)
        wr = w[rows] * np.abs(res)
        total = wr.sum(axis=1)
        # Zero residuals everywhere: the row is already exact and stopped above.
        wr = wr / np.where(total > 0, total, 1.0)[:, None]
        w[rows] = np.where(live, wr, w[rows])  # a ray that missed keeps its weight
        A = np.empty((rows.size, n, n))
        for i in range(n):
            for j in range(i + 1):
                A[:, i, j] = A[:, j, i] = (wr * J[..., i] * J[..., j]).sum(axis=1)
        ridge = _ridge(A)
        for i in range(n):
            A[:, i, i] += ridge
        g = np.stack([(wr * J[..., i] * res).sum(axis=1) for i in range(n)], axis=1)
        o[rows] += spd_solve(A, g) / scale
        F = worst_residuals(model, o[rows], R[rows], used[rows])
        better = (ball_norms(weighted(o[rows], rad), norm) <= sigma) & (F < best_F[rows])
        best_o[rows[better]] = o[rows[better]]
        best_F[rows[better]] = F[better]
        active[rows[best_F[rows] <= stop_below]] = False
    return best_o, best_F


def _ridge(A: np.ndarray) -> np.ndarray:
    """A relative ridge for batched normal equations (B, n, n): 1e-12 of the mean
    diagonal (keeps rank-deficient rows solvable; they are flagged elsewhere)."""
    n = A.shape[-1]
    trace = A[:, 0, 0] + A[:, 1, 1]
    for i in range(2, n):
        trace = trace + A[:, i, i]
    return 1e-12 * trace / float(n) + 1e-300
