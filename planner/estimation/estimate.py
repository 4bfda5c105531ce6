"""Pose estimation from break-beam readings (pure math: no simulator).

The exact reading model ``h(o)`` intersects each probe's ray with its target edge's
line at the displaced pose, with no small-angle approximation; its Jacobian is
analytic. Estimators:

``consistent`` (default)
    Gauss-Newton least squares on the exact model, vectorized over many trials, or,
    where that pose leaves the sigma-ball or a residual above eps, a pose of the ball
    that explains every reading within eps: Lawson's reweighted least squares finds
    one for most such rows in a few cheap iterations, and the trust-region Chebyshev
    fit decides the rest (both in :mod:`planner.estimation.chebyshev`).
``lsq``
    Linearized least squares about the nominal pose (one Gauss-Newton step).
``minimax``
    Chebyshev estimate: minimize ``max_k |h_k(o) - r_k|`` over the sigma-ball on the
    exact model (trust-region sequential LP). A consistent pose exists iff its
    optimum is <= eps.
``nonlinear``
    Least squares on the exact model iterated to convergence from the nominal pose.

Every result carries the pose, the residuals, Gamma of the probes actually read at the
estimate, and a consistency flag: readings that no pose of the sigma-ball explains
within eps (a bumped part, a wrong edge, a bad sensor) are flagged, never silently
absorbed. Missing readings (NaN) are estimated around. A reading of ``+inf`` (the
beam travelled its length and saw nothing) is evidence, not a gap: it is explained only
by a pose where the model's ray misses the part too, which no pose of a valid plan's
ball does, so there it makes the row inconsistent; ``-inf``, and readings farther than
any part point can be from the beam's start, are inconsistent before any fit
(:mod:`planner.estimation.screen`), and the pose is fitted to the row's other readings.
No numpy warning escapes, whatever the readings' size. Results are bit-identical
whatever the batch: every batched formula is elementwise or a sum over a small axis.

Every estimator is generic in the pose dimension ``model.dim``: 3 for the planar
models (:class:`ReadingModel`, the arc and plan models), 6 for spatial plans on the
exact mesh model (:class:`planner.spatial.reading_model.MeshReadingModel`, weighted coordinates
``(x, y, z, R rx, R ry, R rz)``); a row needs ``dim`` readings. On a mesh a ray can miss
the part at poses far outside the ball (the model reads NaN): such a probe sits out
that step, and a pose where a read probe misses explains nothing.

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> from planner.spatial.strategy import plan_mesh
>>> from planner.spatial.reading_model import MeshReadingModel
>>> s = plan_mesh(Mesh.builtin("tetrahedron"), 0.5, 0.025, method="greedy")
>>> m = MeshReadingModel.of(s)
>>> o = np.array([[0.2, -0.1, 0.1, 0.0, 0.01, -0.01]])
>>> b = estimate_batch(m, m.readings(o), s.eps, sigma=s.sigma, gamma=False)
>>> b.poses.shape, b.consistent.tolist(), bool(pose_error(b.poses[0], o[0], s.part.radius) < 1e-9)
((1, 6), [True], True)

Why a consistent estimate obeys the bound
-----------------------------------------
See :mod:`planner.core.linearization` (:func:`linearization_factor`, re-exported here).
"""

from __future__ import annotations

import math

import numpy as np

from planner.core.displacement import norm_values, parse_norm
from planner.core.gamma_batch import batch_gamma
from planner.core.linearization import linearization_factor, linearization_factors
from planner.core.pose import pose_scale, weighted
from planner.errors import PlanError
from planner.estimation.chebyshev import (  # noqa: F401 - _chebyshev_vertices: kept importable
    _chebyshev_vertices,
    _ridge,
    ball_norms,
    finite_jacobian,
    lawson_in_ball,
    minimax_in_ball,
    model_dim,
    spd_solve,
    worst_residuals,
)
from planner.estimation.polish import polish_in_ball
from planner.estimation.result import Estimate, EstimateBatch
from planner.estimation.screen import screen_readings
from planner.planar.reading_model import ReadingModel

__all__ = [
    "ReadingModel",
    "Estimate",
    "EstimateBatch",
    "estimate",
    "estimate_batch",
    "estimate_many",
    "ESTIMATORS",
    "linearization_factor",
    "linearization_factors",
    "pose_error",
    "weighted",
]

ESTIMATORS = ("consistent", "minimax", "lsq", "nonlinear")


def _gauss_newton(model: ReadingModel, R: np.ndarray, used: np.ndarray, iters: int) -> np.ndarray:
    """Least-squares poses for B reading vectors at once (missing readings weigh 0).

    Each row stops on its own once its step is negligible, and the normal equations are
    formed by sums over the probe axis only: a row's pose does not depend on its batch.
    """
    rad = model.part.radius
    n = model_dim(model)
    scale = pose_scale(n, rad)
    o = np.zeros((len(R), n))
    r = np.where(used, R, 0.0)
    active = np.ones(len(R), bool)
    for _ in range(iters):
        rows = np.flatnonzero(active)
        if rows.size == 0:
            break
        # A probe whose ray misses the part at an iterate (meshes only, far outside the
        # ball) sits out that step.
        Jw, h, live = finite_jacobian(model, o[rows], used[rows])
        res = np.where(live, r[rows] - h, 0.0)
        A = np.empty((rows.size, n, n))
        for i in range(n):
            for j in range(i + 1):
                A[:, i, j] = A[:, j, i] = (Jw[..., i] * Jw[..., j]).sum(axis=1)
        # A relative ridge keeps rank-deficient rows solvable; they are flagged later.
        ridge = _ridge(A)
        for i in range(n):
            A[:, i, i] += ridge
        g = np.stack([(Jw[..., i] * res).sum(axis=1) for i in range(n)], axis=1)
        u = spd_solve(A, g)
        bad = ~np.isfinite(u).all(axis=1)
        u[bad] = 0.0
        o[rows] += u / scale
        active[rows[bad | (np.abs(u).max(axis=1) < 1e-13 * rad)]] = False
    return o


def estimate_batch(
    model: ReadingModel,
    readings,
    eps: float,
    norm: str = "2",
    method: str = "consistent",
    rtol: float = 1e-9,
    sigma: float | None = None,
    gamma: bool = True,
) -> EstimateBatch:
    """Estimate poses for many reading vectors, as columns (rows of ``readings``; NaN = missing).

    Consistency means that some pose in the sigma-ball explains every reading within
    eps (up to the slack ``eps rtol + 1e-12 R`` for floating point). It is settled by
    the method's own estimate when that lies in the ball and explains the readings
    (the fast path: Gauss-Newton on the exact model); only the other rows go to
    :func:`planner.estimation.chebyshev.minimax_in_ball`, a monotone trust-region iteration that
    cannot cycle, restarted once from a second start where it ends at an infinite
    residual (a read ray missing the part). That search is local: a consistent
    verdict is proven (a pose is exhibited), an inconsistent one is the best found.
    Where every residual of true readings sits at exactly +-eps (noise at the corners
    of its box), the feasible poses can shrink to the truth alone and a local minimum
    ~1e-4 eps above eps can remain: such rows may still be flagged. Everything runs
    vectorized over the rows, and each row's result is bit-identical whatever the batch
    it is estimated in.

    Parameters
    ----------
    model : ReadingModel or MeshReadingModel
        Any model with ``len``, ``readings``, ``weighted_jacobian``, ``part.radius``
        and ``dim`` (3 when absent).
    readings : array_like, shape (B, k)
        NaN: missing (estimated around). ``+inf``: the beam saw nothing, consistent
        only with a pose where the model's ray misses too (never in a valid plan's
        ball). ``-inf`` or beyond reach (:func:`planner.estimation.screen.reading_reach`):
        inconsistent, ``chebyshev`` inf; the pose comes from the other readings.
        Residuals of ``+inf`` readings are ``-inf`` where the model hits, of ``-inf``
        ones ``inf``; both count in ``max_residual``. ``used`` marks finite readings.
    eps : float
    norm : str
        Norm of Gamma and of the sigma-ball.
    method : {"consistent", "minimax", "lsq", "nonlinear"}
        ``consistent`` (the default): Gauss-Newton least squares on the exact model when
        it lies in the ball and explains every reading within eps, else a pose of the
        ball that does (the Chebyshev fit in the ball when none does), so the Gamma
        bound applies whenever the readings are consistent. ``minimax``: the Chebyshev
        fit in the ball. ``lsq`` and ``nonlinear`` report their least-squares pose as
        is (it may lie outside the ball); their consistency flag is decided as above.
    rtol : float
        Relative slack of the consistency test (floating point only).
    sigma : float, optional
        Radius of the prior ball ``||(x, y, R theta)||_m <= sigma``. Without it the
        ball of radius R is used (poses that move the part by about its own size).
        Give the plan's sigma: inside it every beam meets its own facet in every pose
        (the candidates' validity proof) and the readings are smooth in the pose. In a
        wider ball beams can miss or reach other faces, and a row the local search
        flags inconsistent there (above all one with a blind ``+inf`` beam) may be
        explained by a pose it did not find (review: on meshes at 3 sigma, 26-45% of
        true rows); the simulation always passes the plan's sigma.
    gamma : bool
        Compute Gamma of the probes read at each estimate (vertex enumeration per row,
        most of the cost for few-probe strategies). ``False`` leaves the column NaN,
        for callers that bound the error otherwise (the trial runner uses the
        certificate and the nominal gradients, one value per set of probes read).

    Raises
    ------
    PlanError
        Unknown method, a readings array of the wrong width, or eps, sigma not
        positive and finite.

    Examples
    --------
    Three rows: exact readings of a displaced part, a left reading bumped by 0.04 (no
    pose of the ball explains it within eps = 0.01: its Chebyshev optimum is 0.02), and
    the first row with its last reading missing.

    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> o_true = np.array([0.1, -0.05, 0.02])
    >>> R = m.readings(np.array([o_true, np.zeros(3), o_true]))
    >>> R[1, 0] += 0.04
    >>> R[2, 3] = np.nan
    >>> b = estimate_batch(m, R, 0.01, sigma=0.5)
    >>> b.consistent.tolist(), b.used[2].tolist()
    ([True, False, True], [True, True, True, False])
    >>> np.round(b.poses, 9).tolist()
    [[0.1, -0.05, 0.02], [0.02, 0.0, 0.0], [0.1, -0.05, 0.02]]
    >>> np.round(b.chebyshev, 9).tolist(), np.round(b.gamma, 4).tolist()
    ([nan, 0.02, nan], [0.0606, 0.06, 1.5526])
    """
    if method not in ESTIMATORS:
        raise PlanError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {method!r}")
    norm = parse_norm(norm)
    R = np.atleast_2d(np.asarray(readings, float))
    if R.ndim != 2 or R.shape[1] != len(model):
        raise PlanError(f"{R.shape[-1]} readings for {len(model)} probes")
    rad = model.part.radius
    ball = rad if sigma is None else float(sigma)
    if not (math.isfinite(eps) and eps > 0 and math.isfinite(ball) and ball > 0):
        raise PlanError(f"eps and sigma must be positive and finite, got {eps} and {sigma}")
    n = model_dim(model)
    # Coordinates the model holds at nominal (planner.estimation.held): not fitted, so
    # a row needs readings for the others only.
    held = list(getattr(model, "held", ()))
    used = np.isfinite(R)
    kinds = screen_readings(model, R, eps, ball, norm)
    fit = kinds.fit  # the finite readings within reach (all of them, in the usual case)
    enough = used.sum(axis=1) >= n - len(held)
    tol = eps * (1.0 + rtol) + 1e-12 * rad
    B = len(R)
    cheb = np.full(B, np.nan)
    if method == "minimax":
        poses = np.zeros((B, n))
        todo = np.flatnonzero(enough)
        consistent = np.zeros(B, bool)
    else:
        iters = {"lsq": 1, "consistent": 8, "nonlinear": 20}[method]
        poses = _gauss_newton(model, R, fit, iters)
        in_ball = ball_norms(weighted(poses, rad), norm) <= ball
        consistent = enough & in_ball & (worst_residuals(model, poses, R, fit) <= tol)
        todo = np.flatnonzero(enough & ~consistent)
    if todo.size and method != "minimax":
        # Any pose of the ball within tol settles consistency: Lawson's cheap iteration
        # finds one for most rows; the trust-region fit decides the rest.
        o_l, f_l = lawson_in_ball(model, R[todo], fit[todo], poses[todo], ball, norm, tol)
        settled = f_l <= tol
        done = todo[settled]
        consistent[done] = True
        cheb[done] = f_l[settled]
        if method == "consistent":
            poses[done] = o_l[settled]
        todo = todo[~settled]
    if todo.size:
        o_mm, f_mm = _fit_in_ball(model, R, fit, todo, poses[todo], eps, ball, norm, method, tol)
        cheb[todo] = f_mm
        consistent[todo] = f_mm <= tol
        if method in ("consistent", "minimax"):
            poses[todo] = o_mm
    # A reading out of reach: no pose explains it (the pose is the other readings' fit).
    cheb[kinds.out_of_reach] = math.inf
    consistent &= ~kinds.out_of_reach
    poses[~enough] = 0.0
    # Where a fit moved a held coordinate (no reading sees it), back to nominal: the
    # same readings, a pose no farther out in the ball.
    poses[:, held] = 0.0
    h = model.readings(poses)
    blind = kinds.blind & enough[:, None]
    if blind.any():
        # A beam that saw nothing is explained only by a pose where the model's ray
        # misses the part too (never at a pose of a valid plan's ball).
        seen = (np.isnan(h) | ~blind).all(axis=1)
        cheb[~seen] = math.inf  # F is infinite at the estimate: that beam's residual
        consistent &= seen
    with np.errstate(invalid="ignore"):  # a ray that misses reads NaN: so is its residual
        residuals = np.where(used, h - np.where(used, R, 0.0), np.nan)
    # A blind beam's residual is -inf where the model's ray hits (NaN where it misses
    # too); a reading of -inf is infinitely far from any.
    residuals = np.where(blind & ~np.isnan(h), -np.inf, residuals)
    residuals = np.where(R == -np.inf, np.inf, residuals)
    residuals[~enough] = np.nan
    # Row maxima over the probes read (NaN rows: too few readings), without nanmax's
    # per-row warnings and copies.
    counted = used | (R == -np.inf) | blind
    worst = np.where(counted, np.abs(np.where(counted, residuals, 0.0)), -np.inf)
    worst = np.where(np.isnan(worst) & used, np.inf, worst)
    worst = np.where(np.isnan(worst), -np.inf, worst).max(axis=1)
    worst[~enough] = np.nan
    if gamma:
        gammas = batch_gamma(model.weighted_jacobian(poses), used & enough[:, None], eps, norm)
    else:
        gammas = np.where(enough, np.nan, np.inf)
    fitted = n - len(held) if held else None
    return EstimateBatch(poses, residuals, worst, gammas, consistent, used, method, cheb, n, fitted)


def _fit_in_ball(model, R, fit, todo, starts, eps, ball, norm, method, tol):
    """The Chebyshev fit in the ball for rows ``todo`` (the trust-region fit, then an
    exact LP where it stops just above eps), restarted once where it ends unsettled.

    The fit is local: where it ends at an infinite worst residual (the search stayed
    where a read ray misses the part, in a ball wider than the plan's), it runs again
    from a second start, the nominal pose (or, when it started there, the
    least-squares pose), and the better result is kept. Rows that end just above eps
    are not restarted: on 3600 rows of 12 plans that changed no verdict and doubled
    the cost of inconsistent rows.
    """
    stop = None if method == "minimax" else tol  # only the minimax method needs the optimum
    o, f = _fit_once(model, R[todo], fit[todo], starts, eps, ball, norm, stop, tol)
    again = np.flatnonzero(~np.isfinite(f))
    if again.size:
        rows = todo[again]
        nominal = ~(np.abs(starts[again]) > 0).any(axis=1)
        second = np.zeros((again.size, starts.shape[1]))
        if nominal.any():
            least = _gauss_newton(model, R[rows[nominal]], fit[rows[nominal]], 8)
            second[nominal] = least
        o2, f2 = _fit_once(model, R[rows], fit[rows], second, eps, ball, norm, stop, tol)
        better = f2 < f[again]
        o[again[better]], f[again[better]] = o2[better], f2[better]
    return o, f


def _fit_once(model, R, fit, starts, eps, ball, norm, stop, tol):
    """One trust-region Chebyshev fit, then the exact LP on rows just above ``tol``."""
    o, f = minimax_in_ball(model, R, fit, starts, eps, ball, norm, stop_below=stop)
    # The batched fit stays strictly inside the ball: where it stops just above eps,
    # an exact LP on the ball's faces has the last word.
    near = np.flatnonzero((f > tol) & (f <= 1.05 * tol))
    if near.size:
        o_p, f_p = polish_in_ball(model, R[near], fit[near], o[near], ball, norm)
        better = f_p < f[near]
        o[near[better]], f[near[better]] = o_p[better], f_p[better]
    return o, f


def estimate_many(
    model: ReadingModel,
    readings,
    eps: float,
    norm: str = "2",
    method: str = "consistent",
    rtol: float = 1e-9,
    sigma: float | None = None,
) -> list[Estimate]:
    """Estimate poses for many reading vectors (rows of ``readings``; NaN = missing).

    :func:`estimate_batch` (Gamma at the estimate included), one :class:`Estimate`
    per row; see it for the methods, the parameters and the errors raised.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> R = m.readings(np.array([[0.1, -0.05, 0.02], [0.0, 0.0, 0.0]]))
    >>> R[1, 0] += 0.04  # a bumped left reading
    >>> [(e.consistent, round(e.max_residual, 9)) for e in estimate_many(m, R, 0.01, sigma=0.5)]
    [(True, 0.0), (False, 0.02)]
    """
    return estimate_batch(model, readings, eps, norm, method, rtol, sigma).rows()


def estimate(
    model: ReadingModel,
    readings,
    eps: float,
    norm: str = "2",
    method: str = "consistent",
    rtol: float = 1e-9,
    sigma: float | None = None,
) -> Estimate:
    """Estimate the pose displacement from one reading vector (NaN = missing).

    See :func:`estimate_many` for the methods and the parameters; the result is the
    same as that row's in any batch.

    Raises
    ------
    PlanError
        Unknown method, a readings array of the wrong shape, or bad eps, sigma.

    Examples
    --------
    The exact model recovers the pose; one linearized step (``lsq``) is off by about
    the square of the displacement:

    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])  # left, right, bottom
    >>> o_true = np.array([0.1, -0.05, 0.02])
    >>> e = estimate(m, m.readings(o_true), 0.01, sigma=0.5)
    >>> e.consistent, np.round(e.pose, 9).tolist(), round(e.gamma, 4)
    (True, [0.1, -0.05, 0.02], 0.0606)
    >>> lsq = estimate(m, m.readings(o_true), 0.01, sigma=0.5, method="lsq")
    >>> round(pose_error(lsq.pose, o_true, square.radius), 4)
    0.0024
    """
    r = np.asarray(readings, float)
    if r.ndim != 1:
        raise PlanError("estimate() takes one reading vector; use estimate_many() for several")
    return estimate_many(model, r[None, :], eps, norm, method, rtol, sigma)[0]


def pose_error(o_est, o_true, radius: float, norm: str = "2") -> float:
    """``||o_est - o_true||_m`` in the weighted metric (rotations scaled by R), for
    planar poses (3 coordinates) and spatial ones (6).

    Examples
    --------
    >>> pose_error([0, 0, 0, 0, 0, 0.1], np.zeros(6), 10.0)
    1.0
    """
    d = np.asarray(o_est, float) - np.asarray(o_true, float)
    d = d * pose_scale(d.shape[-1], radius)
    return float(norm_values(d, norm))
