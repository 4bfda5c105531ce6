"""Pose estimation from break-beam readings (pure math: no simulator).

The exact reading model ``h(o)`` intersects each probe's ray with its target edge's
line at the displaced pose, with no small-angle approximation; its Jacobian is
analytic. Estimators:

``lsq``
    Linearized least squares about the nominal pose (one Gauss-Newton step).
``minimax``
    Chebyshev estimate: minimize ``max_k |h_k(o) - r_k|`` by LP, re-linearizing at the
    estimate until it settles. Any consistent pose exists iff its optimum is <= eps.
``nonlinear``
    ``scipy.optimize.least_squares`` on the exact model, from the nominal pose.

Every result carries the pose, the residuals, Gamma of the probes actually read at the
estimate, and a consistency flag: readings that no pose explains within eps (a bumped
part, a wrong edge, a bad sensor) are flagged, never silently absorbed. Missing
readings (NaN) are estimated around.

Why the minimax estimate obeys the bound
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
from scipy.optimize import least_squares, linprog

from planner.displacement import gamma, norm_values, parse_norm
from planner.part import Part

__all__ = [
    "ReadingModel",
    "Estimate",
    "estimate",
    "ESTIMATORS",
    "linearization_factor",
    "pose_error",
]

ESTIMATORS = ("minimax", "lsq", "nonlinear")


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
        x, y, th = (float(v) for v in o)
        c, s = math.cos(th), math.sin(th)
        n = self.normals
        n_rot = np.column_stack([c * n[:, 0] - s * n[:, 1], s * n[:, 0] + c * n[:, 1]])
        perp = np.column_stack([-n_rot[:, 1], n_rot[:, 0]])  # d n_rot / d theta
        u = self.part.centroid + np.array([x, y]) - self.starts  # start -> displaced centroid
        N = np.einsum("ij,ij->i", n, self.rel) + np.einsum("ij,ij->i", n_rot, u)
        D = np.einsum("ij,ij->i", n_rot, self.dirs)
        return n_rot, perp, u, N, D

    def readings(self, o) -> np.ndarray:
        """Exact readings at displacement ``o = (x, y, theta)`` (distance to the edge line)."""
        _, _, _, N, D = self._parts(o)
        return N / D

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, theta), shape (k, 3), analytic."""
        n_rot, perp, u, N, D = self._parts(o)
        dN_dth = np.einsum("ij,ij->i", perp, u)
        dD_dth = np.einsum("ij,ij->i", perp, self.dirs)
        J = np.empty((len(self), 3))
        J[:, 0] = n_rot[:, 0] / D
        J[:, 1] = n_rot[:, 1] / D
        J[:, 2] = (dN_dth * D - N * dD_dth) / (D * D)
        return J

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
    if not math.isfinite(gamma_est):
        return math.inf
    R = model.part.radius
    th_range = abs(float(o[2])) + region / R
    n_dot_l = np.abs(np.einsum("ij,ij->i", model.normals, model.dirs))
    D_min = n_dot_l - math.sin(min(th_range, math.pi / 2))
    if (D_min <= 0).any():
        return math.inf
    u_max = (
        np.linalg.norm(model.part.centroid - model.starts, axis=1) + np.hypot(o[0], o[1]) + region
    )
    N_max = np.abs(np.einsum("ij,ij->i", model.normals, model.rel)) + u_max
    # Hessian of h_k in weighted coordinates (derivation in the module docstring):
    # d2/dT2 = 0; |d2/dT d(R theta)| <= (1/D + 1/D^2)/R; |d2/d(R theta)2| below.
    A = (1.0 / D_min + 1.0 / D_min**2) / R
    B = (u_max / D_min + 2 * u_max / D_min**2 + N_max / D_min + 2 * N_max / D_min**3) / R**2
    kappa = float(np.sqrt(2 * A**2 + B**2).max())
    c_m = {"1": 1.0, "2": 1.0, "inf": math.sqrt(3.0)}[parse_norm(norm)]
    a = kappa * c_m**2 / (2.0 * eps)
    disc = 1.0 - 4.0 * a * gamma_est**2
    if disc <= 0:
        return math.inf
    x = (1.0 - math.sqrt(disc)) / (2.0 * a * gamma_est)
    # The large root ~ 1 / (a Gamma) is excluded when the poses lie within the region.
    if 2.0 * region * c_m >= (1.0 + math.sqrt(disc)) / (2.0 * a * gamma_est):
        return math.inf
    return x / gamma_est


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
    """

    pose: np.ndarray
    residuals: np.ndarray
    max_residual: float
    gamma: float
    consistent: bool
    used: np.ndarray
    method: str
    chebyshev: float = math.nan


def _minimax(model: ReadingModel, r: np.ndarray, o0: np.ndarray, iters: int = 8):
    """Sequential-LP Chebyshev estimate; returns (pose, linearized optimum)."""
    o = np.array(o0, float)
    tau = math.inf
    for _ in range(iters):
        h0 = model.readings(o)
        J = model.jacobian(o)
        # Variables (dx, dy, dth, tau): min tau s.t. |h0 + J d - r| <= tau.
        k = len(r)
        A = np.vstack([np.hstack([J, -np.ones((k, 1))]), np.hstack([-J, -np.ones((k, 1))])])
        b = np.concatenate([r - h0, h0 - r])
        res = linprog(
            [0, 0, 0, 1], A_ub=A, b_ub=b, bounds=[(None, None)] * 3 + [(0, None)], method="highs"
        )
        if res.status != 0:
            break
        step = res.x[:3]
        o = o + step
        tau = float(res.x[3])
        if np.abs(step).max() < 1e-13 * max(1.0, model.part.radius):
            break
    return o, tau


def estimate(
    model: ReadingModel,
    readings,
    eps: float,
    norm: str = "2",
    method: str = "minimax",
    rtol: float = 1e-9,
) -> Estimate:
    """Estimate the pose displacement from readings (NaN = missing).

    Parameters
    ----------
    model : ReadingModel
    readings : array_like, shape (k,)
    eps : float
        Reading error bound: readings within eps of h(o) are consistent with o.
    norm : str
        Norm of Gamma.
    method : {"minimax", "lsq", "nonlinear"}
    rtol : float
        Relative slack of the consistency test (floating point only).

    Raises
    ------
    ValueError
        Unknown method, or a readings array of the wrong length.
    """
    if method not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {method!r}")
    r_all = np.asarray(readings, float).ravel()
    if len(r_all) != len(model):
        raise ValueError(f"{len(r_all)} readings for {len(model)} probes")
    used = np.isfinite(r_all)
    sub = model.subset(used)
    r = r_all[used]
    zero = np.zeros(3)
    if len(r) < 3:
        res = np.full(len(model), np.nan)
        return Estimate(zero, res, math.nan, math.inf, False, used, method)
    # The Chebyshev optimum decides consistency whatever the estimator.
    o_mm, _ = _minimax(sub, r, zero)
    if method == "minimax":
        o = o_mm
    elif method == "lsq":
        J = sub.jacobian(zero)
        o = np.linalg.lstsq(J, r - sub.readings(zero), rcond=None)[0]
    else:
        fit = least_squares(
            lambda p: sub.readings(p) - r, zero, jac=sub.jacobian, method="lm", xtol=1e-15
        )
        o = fit.x
    residuals = np.full(len(model), np.nan)
    residuals[used] = sub.readings(o) - r
    cheb = float(np.abs(sub.readings(o_mm) - r).max())
    consistent = cheb <= eps * (1.0 + rtol) + 1e-12 * model.part.radius
    g = gamma(sub.weighted_jacobian(o), eps, norm)
    return Estimate(
        o, residuals, float(np.nanmax(np.abs(residuals))), g, bool(consistent), used, method, cheb
    )


def pose_error(o_est, o_true, radius: float, norm: str = "2") -> float:
    """``||o_est - o_true||_m`` in the weighted metric (theta scaled by R)."""
    d = np.asarray(o_est, float) - np.asarray(o_true, float)
    d = d * np.array([1.0, 1.0, radius])
    return float(norm_values(d, norm))
