"""The exact model's slack on the Gamma bound: :func:`linearization_factor`.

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

Examples
--------
>>> from planner import Part, plan
>>> from planner.reading_model import ReadingModel
>>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
>>> f = linearization_factor(ReadingModel.of(s), np.zeros(3), s.gamma, s.eps, s.norm, 0.4)
>>> 1.0 <= f < 1.1
True
"""

from __future__ import annotations

import math

import numpy as np

from planner.displacement import parse_norm
from planner.reading_model import ReadingModel

__all__ = ["linearization_factor", "linearization_factors"]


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
