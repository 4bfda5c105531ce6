"""Pose estimation from break-beam readings (pure math: no simulator).

The exact reading model ``h(o)`` intersects each probe's ray with its target edge's
line at the displaced pose, with no small-angle approximation; its Jacobian is
analytic. Estimators:

``consistent`` (default)
    Gauss-Newton least squares on the exact model, vectorized over many trials, or the
    Chebyshev estimate where least squares leaves a residual above eps.
``lsq``
    Linearized least squares about the nominal pose (one Gauss-Newton step).
``minimax``
    Chebyshev estimate: minimize ``max_k |h_k(o) - r_k|`` by LP, re-linearizing at the
    estimate until it settles. Any consistent pose exists iff its optimum is <= eps.
``nonlinear``
    Least squares on the exact model iterated to convergence from the nominal pose.

Every result carries the pose, the residuals, Gamma of the probes actually read at the
estimate, and a consistency flag: readings that no pose explains within eps (a bumped
part, a wrong edge, a bad sensor) are flagged, never silently absorbed. Missing
readings (NaN) are estimated around.

Why a consistent estimate obeys the bound
-----------------------------------------
If the estimate and the true pose both explain the readings within eps, then
``|h(o_est) - h(o_true)| <= 2 eps``; in the linear model their difference d lies in S,
so ``||d||_m <= Gamma``. :func:`linearization_factor` bounds what the exact model adds:
with Gamma and G taken at the estimate, the mean value theorem gives
``|G d| <= 2 eps + kappa ||d||_2^2`` (kappa: Lipschitz constant of the weighted
gradients, bounded from the Hessian of h below), hence ``x = ||d||_m`` satisfies
``x <= Gamma (1 + a x^2)``, ``a = kappa c_m^2 / (2 eps)``, ``c_m`` with
``||d||_2 <= c_m ||d||_m``; the small root of that quadratic is the bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from planner.displacement import gamma, norm_values, parse_norm
from planner.part import Part

__all__ = [
    "ReadingModel",
    "Estimate",
    "estimate",
    "estimate_many",
    "ESTIMATORS",
    "linearization_factor",
    "linearization_factors",
    "pose_error",
]

ESTIMATORS = ("consistent", "minimax", "lsq", "nonlinear")


class ReadingModel:
    """Exact readings of a set of probes on a part, as a function of pose displacement.

    Parameters
    ----------
    part : Part
    starts, directions : (k, 2) arrays
    edges : (k,) int array
        Target edge per probe.
    """

    def __init__(self, part: Part, starts, directions, edges) -> None:
        self.part = part
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self.edges = np.asarray(edges, int).ravel()
        self.rel = part.vertices[self.edges] - part.centroid  # edge start, centroid frame
        self.normals = part.normals[self.edges]

    @classmethod
    def of(cls, strategy) -> ReadingModel:
        """The model of a :class:`planner.Strategy`'s probes."""
        P = strategy.probes
        return cls(
            strategy.part,
            [p.start for p in P],
            [p.direction for p in P],
            [p.edge for p in P],
        )

    def __len__(self) -> int:
        return len(self.edges)

    def subset(self, mask: np.ndarray) -> ReadingModel:
        """The model of the probes selected by a boolean mask or index array."""
        return ReadingModel(self.part, self.starts[mask], self.dirs[mask], self.edges[mask])

    def _parts(self, o):
        """Terms of h = N / D at displacements ``o`` of shape (..., 3), each (..., k)."""
        o = np.asarray(o, float)
        x, y, th = o[..., 0:1], o[..., 1:2], o[..., 2:3]
        c, s = np.cos(th), np.sin(th)
        n = self.normals
        nx = c * n[:, 0] - s * n[:, 1]  # the rotated normal
        ny = s * n[:, 0] + c * n[:, 1]
        ux = self.part.centroid[0] + x - self.starts[:, 0]  # start -> displaced centroid
        uy = self.part.centroid[1] + y - self.starts[:, 1]
        N = np.einsum("ij,ij->i", n, self.rel) + nx * ux + ny * uy
        D = nx * self.dirs[:, 0] + ny * self.dirs[:, 1]
        return nx, ny, ux, uy, N, D

    def readings(self, o) -> np.ndarray:
        """Exact readings at displacement(s) ``o``: shape (k,) for one pose, (B, k) for B."""
        *_, N, D = self._parts(o)
        return N / D

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, theta), analytic: (k, 3) for one pose, (B, k, 3) for B."""
        nx, ny, ux, uy, N, D = self._parts(o)
        # d(nx, ny)/d theta = (-ny, nx): the rotated normal turned a quarter.
        dN_dth = -ny * ux + nx * uy
        dD_dth = -ny * self.dirs[:, 0] + nx * self.dirs[:, 1]
        return np.stack([nx / D, ny / D, (dN_dth * D - N * dD_dth) / (D * D)], axis=-1)

    def weighted_jacobian(self, o) -> np.ndarray:
        """Jacobian in weighted coordinates (x, y, R theta): the gradients g at ``o``."""
        J = self.jacobian(o)
        J[:, 2] /= self.part.radius
        return J


def linearization_factor(
    model: ReadingModel, o, gamma_est: float, eps: float, norm: str, region: float
) -> float:
    """Factor f >= 1 with ``||o_est - o_true||_m <= f Gamma`` under the exact model.

    Parameters
    ----------
    model : ReadingModel
        The probes read.
    o : array_like
        The estimate (Gamma and G are taken there).
    gamma_est : float
        Gamma at the estimate.
    eps : float
    norm : str
    region : float
        Radius (weighted 2-norm) of the region holding both poses, for the bounds on
        the rotation and the start distances (e.g. ``sigma + gamma``).

    Returns
    -------
    float
        ``inf`` if the bound does not close (far too nonlinear for this eps).
    """
    used = np.ones((1, len(model)), bool)
    return float(
        linearization_factors(model, np.atleast_2d(o), [gamma_est], used, eps, norm, [region])[0]
    )


def linearization_factors(model: ReadingModel, poses, gammas, used, eps, norm, regions):
    """:func:`linearization_factor` for B estimates at once; ``used`` masks each one's probes."""
    poses = np.asarray(poses, float)
    gammas = np.asarray(gammas, float)
    regions = np.asarray(regions, float)
    R = model.part.radius
    th_range = np.minimum(np.abs(poses[:, 2]) + regions / R, math.pi / 2)
    n_dot_l = np.abs(np.einsum("ij,ij->i", model.normals, model.dirs))
    D_min = n_dot_l[None, :] - np.sin(th_range)[:, None]
    u_max = (
        np.linalg.norm(model.part.centroid - model.starts, axis=1)[None, :]
        + (np.hypot(poses[:, 0], poses[:, 1]) + regions)[:, None]
    )
    N_max = np.abs(np.einsum("ij,ij->i", model.normals, model.rel))[None, :] + u_max
    with np.errstate(divide="ignore", invalid="ignore"):
        # Hessian of h_k in weighted coordinates (derivation in the module docstring):
        # d2/dT2 = 0; |d2/dT d(R theta)| <= (1/D + 1/D^2)/R; |d2/d(R theta)2| below.
        A = (1.0 / D_min + 1.0 / D_min**2) / R
        B = (u_max / D_min + 2 * u_max / D_min**2 + N_max / D_min + 2 * N_max / D_min**3) / R**2
        kappa = np.where(used, np.sqrt(2 * A**2 + B**2), 0.0).max(axis=1)
        facing = np.where(used, D_min, 1.0).min(axis=1) > 0
        c_m = {"1": 1.0, "2": 1.0, "inf": math.sqrt(3.0)}[parse_norm(norm)]
        a = kappa * c_m**2 / (2.0 * eps)
        disc = 1.0 - 4.0 * a * gammas**2
        root = np.sqrt(np.maximum(disc, 0.0))
        x = (1.0 - root) / (2.0 * a * gammas)
        # The large root ~ 1 / (a Gamma) is excluded when the poses lie within the region.
        closes = 2.0 * regions * c_m < (1.0 + root) / (2.0 * a * gammas)
        ok = facing & (disc > 0) & closes & np.isfinite(gammas)
        return np.where(ok, x / gammas, np.inf)


@dataclass
class Estimate:
    """A pose estimate.

    Attributes
    ----------
    pose : numpy.ndarray, shape (3,)
        Estimated displacement (x, y, theta) from nominal.
    residuals : numpy.ndarray
        ``h(pose) - readings`` for every probe (NaN where the reading was missing).
    max_residual : float
        Largest absolute residual over the probes read.
    gamma : float
        Gamma(S) of the probes read, at the estimate: the bound on the pose error.
    consistent : bool
        True when some pose explains every reading within eps.
    used : numpy.ndarray of bool
        Which probes had readings.
    method : str
    chebyshev : float
        The minimax optimum over poses, where it was computed (NaN when the method's
        own estimate already explained every reading within eps, which settles it).
    """

    pose: np.ndarray
    residuals: np.ndarray
    max_residual: float
    gamma: float
    consistent: bool
    used: np.ndarray
    method: str
    chebyshev: float = math.nan


# Up to this many readings the linearized Chebyshev fit is solved by vertex enumeration.
_ENUMERATE_MAX = 10


def _chebyshev_vertices(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact ``argmin_x max_k |J_k x - b_k|`` for 3 unknowns and few rows.

    The LP over (x, tau) attains its optimum at a vertex where 4 constraints are tight:
    ``J_S x - b_S = s tau`` for a 4-row subset S and signs s (s and -s give the same x,
    so the first sign is fixed). All such vertices are solved in one batch; the one with
    the smallest worst residual is the optimum.
    """
    from itertools import combinations, product

    k = len(b)
    if k <= 3:  # as many readings as unknowns: the fit is exact (tau = 0)
        return np.linalg.lstsq(J, b, rcond=None)[0]
    subsets = np.array(list(combinations(range(k), 4)), dtype=int)
    signs = np.array([(1, *rest) for rest in product((1, -1), repeat=3)], float)
    S = np.repeat(subsets, len(signs), axis=0)
    sg = np.tile(signs, (len(subsets), 1))
    A = np.concatenate([J[S], -sg[..., None]], axis=2)
    ok = np.abs(np.linalg.det(A)) > 1e-12 * np.abs(A).max() ** 4
    sol = np.linalg.solve(A[ok], b[S[ok]][..., None])[..., 0]
    worst = np.abs(sol[:, :3] @ J.T - b).max(axis=1)
    return sol[int(np.argmin(worst)), :3]


def _chebyshev_lp(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The same fit by LP (HiGHS), for many rows."""
    k = len(b)
    A = np.vstack([np.hstack([J, -np.ones((k, 1))]), np.hstack([-J, -np.ones((k, 1))])])
    res = linprog(
        [0, 0, 0, 1],
        A_ub=A,
        b_ub=np.concatenate([b, -b]),
        bounds=[(None, None)] * 3 + [(0, None)],
        method="highs",
    )
    return res.x[:3] if res.status == 0 else np.zeros(3)


def _minimax(model: ReadingModel, r: np.ndarray, o0: np.ndarray, iters: int = 8):
    """Chebyshev estimate on the exact model by sequential linearization.

    Returns (pose, the exact model's largest residual there).
    """
    o = np.array(o0, float)
    fit = _chebyshev_vertices if len(r) <= _ENUMERATE_MAX else _chebyshev_lp
    for _ in range(iters):
        step = fit(model.jacobian(o), r - model.readings(o))
        o = o + step
        if np.abs(step).max() < 1e-12 * max(1.0, model.part.radius):
            break
    return o, float(np.abs(model.readings(o) - r).max())


def _gauss_newton(model: ReadingModel, R: np.ndarray, used: np.ndarray, iters: int) -> np.ndarray:
    """Least-squares poses for B reading vectors at once (missing readings weigh 0)."""
    B = len(R)
    o = np.zeros((B, 3))
    w = used.astype(float)
    r = np.where(used, R, 0.0)
    ridge = 1e-12 * np.eye(3)  # keeps rank-deficient trials solvable; they are flagged
    for _ in range(iters):
        J = model.jacobian(o) * w[..., None]
        res = (r - model.readings(o)) * w
        A = np.einsum("bki,bkj->bij", J, J) + ridge
        step = np.linalg.solve(A, np.einsum("bki,bk->bi", J, res)[..., None])[..., 0]
        o = o + step
        if np.abs(step).max() < 1e-13 * model.part.radius:
            break
    return o


def _lawson(J: np.ndarray, b: np.ndarray, mask: np.ndarray, target: float, iters: int = 60):
    """Lawson's reweighted least squares toward ``min_x max_k |J_k x - b_k|``, batched.

    Stops per row as soon as every residual is within ``target``: any such x will do,
    since it makes the row consistent. Returns (x, settled mask).
    """
    B = len(b)
    w = mask / mask.sum(axis=1, keepdims=True)
    x = np.zeros((B, 3))
    done = np.zeros(B, bool)
    ridge = 1e-14 * np.eye(3)
    for _ in range(iters):
        Jw = J * w[..., None]
        A = np.einsum("bki,bkj->bij", Jw, J) + ridge
        trial = np.linalg.solve(A, np.einsum("bki,bk->bi", Jw, b)[..., None])[..., 0]
        res = np.abs(np.einsum("bki,bi->bk", J, trial) - b) * mask
        ok = (res.max(axis=1) <= target) & ~done
        x[ok] = trial[ok]
        done |= ok
        if done.all():
            break
        w = w * res
        w /= np.maximum(w.sum(axis=1, keepdims=True), 1e-300)
    return x, done


def _worst_residuals(model: ReadingModel, poses: np.ndarray, R: np.ndarray, used: np.ndarray):
    return np.where(used, np.abs(model.readings(poses) - np.where(used, R, 0.0)), 0.0).max(axis=1)


def estimate_many(
    model: ReadingModel,
    readings,
    eps: float,
    norm: str = "2",
    method: str = "consistent",
    rtol: float = 1e-9,
) -> list[Estimate]:
    """Estimate poses for many reading vectors (rows of ``readings``; NaN = missing).

    Everything but Gamma runs vectorized over the rows. Consistency is settled by the
    method's own estimate when it explains every reading within eps; otherwise by a
    batched Lawson iteration toward the Chebyshev fit (linearized at that estimate,
    verified on the exact model); only rows still unsettled pay for the exact
    Chebyshev solve, which decides them.

    Parameters
    ----------
    model : ReadingModel
    readings : array_like, shape (B, k)
    eps : float
    norm : str
        Norm of Gamma.
    method : {"consistent", "minimax", "lsq", "nonlinear"}
        ``consistent`` (the default): Gauss-Newton least squares on the exact model, or a
        pose that explains every reading within eps where least squares does not, so
        the estimate is consistent whenever any pose is, and the Gamma bound applies.
    rtol : float
        Relative slack of the consistency test (floating point only).
    """
    if method not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {method!r}")
    R = np.atleast_2d(np.asarray(readings, float))
    if R.shape[1] != len(model):
        raise ValueError(f"{R.shape[1]} readings for {len(model)} probes")
    used = np.isfinite(R)
    enough = used.sum(axis=1) >= 3
    tol = eps * (1.0 + rtol) + 1e-12 * model.part.radius
    if method == "minimax":
        poses = np.zeros((len(R), 3))
        settled = np.zeros(len(R), bool)
    else:
        iters = {"lsq": 1, "consistent": 8, "nonlinear": 20}[method]
        poses = _gauss_newton(model, R, used, iters)
        settled = enough & (_worst_residuals(model, poses, R, used) <= tol)
    consistent = settled.copy()
    cheb = np.full(len(R), np.nan)
    todo = np.flatnonzero(enough & ~settled & (method != "minimax"))
    if todo.size:
        # Lawson on the linearization at each unsettled estimate; keep what the exact
        # model confirms (aiming a little inside eps leaves room for the second order).
        o = poses[todo]
        m = used[todo]
        J = model.jacobian(o) * m[..., None]
        b = np.where(m, R[todo] - model.readings(o), 0.0)
        step, ok = _lawson(J, b, m.astype(float), eps * (1.0 - 1e-6), iters=200)
        cand = o + step
        ok &= _worst_residuals(model, cand, R[todo], m) <= tol
        consistent[todo[ok]] = True
        if method == "consistent":
            poses[todo[ok]] = cand[ok]
    for b_ in np.flatnonzero(enough & ~consistent):
        # Nothing cheaper settled it: the exact Chebyshev optimum decides.
        u = used[b_]
        sub = model if u.all() else model.subset(u)
        o_mm, cheb[b_] = _minimax(sub, R[b_, u], poses[b_])
        consistent[b_] = cheb[b_] <= tol
        if method in ("consistent", "minimax"):
            poses[b_] = o_mm
    residuals = np.where(used, model.readings(poses) - np.where(used, R, 0.0), np.nan)
    out = []
    for b_ in range(len(R)):
        u = used[b_]
        if not enough[b_]:
            nan = np.full(len(model), np.nan)
            out.append(Estimate(np.zeros(3), nan, math.nan, math.inf, False, u, method))
            continue
        sub = model if u.all() else model.subset(u)
        out.append(
            Estimate(
                poses[b_],
                residuals[b_],
                float(np.nanmax(np.abs(residuals[b_]))),
                gamma(sub.weighted_jacobian(poses[b_]), eps, norm),
                bool(consistent[b_]),
                u,
                method,
                float(cheb[b_]),
            )
        )
    return out


def estimate(
    model: ReadingModel,
    readings,
    eps: float,
    norm: str = "2",
    method: str = "consistent",
    rtol: float = 1e-9,
) -> Estimate:
    """Estimate the pose displacement from one reading vector (NaN = missing).

    See :func:`estimate_many` for the methods.

    Raises
    ------
    ValueError
        Unknown method, or a readings array of the wrong length.
    """
    r = np.asarray(readings, float)
    if r.ndim != 1:
        raise ValueError("estimate() takes one reading vector; use estimate_many() for several")
    return estimate_many(model, r[None, :], eps, norm, method, rtol)[0]


def pose_error(o_est, o_true, radius: float, norm: str = "2") -> float:
    """``||o_est - o_true||_m`` in the weighted metric (theta scaled by R)."""
    d = np.asarray(o_est, float) - np.asarray(o_true, float)
    d = d * np.array([1.0, 1.0, radius])
    return float(norm_values(d, norm))
