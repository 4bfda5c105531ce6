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

Probes on arcs
--------------
A plan with arc probes has a :class:`planner.planar.arc_model.PlanModel`: its line probes keep
the bound above, its arc probes get their own. With w the circle's center relative to
the start, ``P = w . l_perp``, ``S = sqrt(r^2 - P^2)`` and weighted coordinates
``u = (x, y, R theta)``, the reading ``h = w . l - S`` has Hessian

    H = H(w . l) + tan(alpha) H(P) + (r^2 / S^3) grad P grad P^T,

where only the ``(R theta)^2`` entries of ``H(w . l)`` and ``H(P)`` are nonzero, each at
most ``|q| / R^2`` (q the center relative to the centroid), and
``||grad P||^2 <= 1 + |q|^2 / R^2``. Over the region ``|P| <= |P_0| + |t| + |q| |theta|``
(t, theta bounded by the estimate plus the region's radius), so with ``P_max`` that
bound and ``S_min = sqrt(r^2 - P_max^2)``,
``kappa <= |q| (1 + P_max / S_min) / R^2 + r^2 (1 + |q|^2 / R^2) / S_min^3``; no bound
(``inf``) once the region reaches ``P_max >= EXTEND r`` (the beam could leave the arc).

Examples
--------
>>> from planner import Part, plan
>>> from planner.planar.reading_model import ReadingModel
>>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
>>> f = linearization_factor(ReadingModel.of(s), np.zeros(3), s.gamma, s.eps, s.norm, 0.4)
>>> 1.0 <= f < 1.1
True
"""

from __future__ import annotations

import math

import numpy as np

from planner.core.displacement import parse_norm
from planner.planar.arc_model import EXTEND
from planner.planar.reading_model import ReadingModel

__all__ = ["linearization_factor", "linearization_factors"]


def linearization_factor(
    model: ReadingModel, o, gamma_est: float, eps: float, norm: str, region: float
) -> float:
    """Factor f >= 1 with ``||o_est - o_true||_m <= f Gamma`` under the exact model.

    Parameters
    ----------
    model : ReadingModel or planner.planar.arc_model.PlanModel
        The probes read (a plan with arc probes has a PlanModel).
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

    Notes
    -----
    The bound and its proof are in the module docstring: the small root of
    ``x <= Gamma (1 + a x^2)`` over Gamma. It is ``inf`` when the quadratic has no
    real root, when a probe could stop facing its beam over the region, or when the
    region is wide enough to hold the large root too.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from planner.planar.reading_model import ReadingModel
    >>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
    >>> m = ReadingModel.of(s)
    >>> round(linearization_factor(m, np.zeros(3), s.gamma, s.eps, s.norm, s.sigma + s.gamma), 3)
    1.044
    >>> linearization_factor(m, np.zeros(3), s.gamma, 1e-9, s.norm, 0.4)  # eps far too small
    inf
    """
    used = np.ones((1, len(model)), bool)
    return float(
        linearization_factors(model, np.atleast_2d(o), [gamma_est], used, eps, norm, [region])[0]
    )


def linearization_factors(model: ReadingModel, poses, gammas, used, eps, norm, regions):
    """:func:`linearization_factor` for B estimates at once; ``used`` masks each one's probes.

    Parameters
    ----------
    model : ReadingModel or planner.planar.arc_model.PlanModel
        The K probes that may be read.
    poses : array_like, shape (B, 3)
        The estimates.
    gammas : array_like, shape (B,)
        Gamma of each estimate's probes, taken at the estimate.
    used : array_like of bool, shape (B, K)
        Which probes each estimate used (the others do not enter its bound).
    eps : float
    norm : str
    regions : array_like, shape (B,)
        Radius of each estimate's region (weighted 2-norm), as in
        :func:`linearization_factor`.

    Returns
    -------
    numpy.ndarray, shape (B,)
        The factor per estimate, ``inf`` where its bound does not close.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from planner.planar.reading_model import ReadingModel
    >>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
    >>> m = ReadingModel.of(s)
    >>> used = np.ones((2, len(m)), bool)
    >>> f = linearization_factors(m, np.zeros((2, 3)), [s.gamma] * 2, used, s.eps, s.norm,
    ...                           [0.4, 50.0])
    >>> np.round(f, 3).tolist()  # a region of 50 mm lets a probe turn away from its beam
    [1.044, inf]
    """
    poses = np.asarray(poses, float)
    gammas = np.asarray(gammas, float)
    regions = np.asarray(regions, float)
    used = np.asarray(used, bool).reshape(len(poses), -1)
    if hasattr(model, "arc_idx"):  # a PlanModel: lines and arcs bounded apart
        kappa = np.zeros(len(poses))
        facing = np.ones(len(poses), bool)
        if len(model.line_idx):
            k_l, f_l = _line_kappa(model.lines, poses, used[:, model.line_idx], regions)
            kappa, facing = np.maximum(kappa, k_l), facing & f_l
        if len(model.arc_idx):
            k_a = _arc_kappa(model.arcs, poses, used[:, model.arc_idx], regions)
            kappa = np.maximum(kappa, k_a)
            facing &= np.isfinite(k_a)
    else:
        kappa, facing = _line_kappa(model, poses, used, regions)
    return _factor(kappa, facing, gammas, eps, norm, regions)


def _arc_kappa(arcs, poses, used, regions) -> np.ndarray:
    """Per estimate, the largest Hessian bound of its arc probes (module docstring)."""
    R = arcs.part.radius
    qn = np.hypot(*arcs.q.T)[None, :]
    w0 = arcs.part.centroid + arcs.q - arcs.starts
    P0 = np.abs(np.einsum("ij,ij->i", w0, arcs.perp))[None, :]
    t_max = (np.hypot(poses[:, 0], poses[:, 1]) + regions)[:, None]
    th_max = (np.abs(poses[:, 2]) + regions / R)[:, None]
    P_max = P0 + t_max + qn * th_max
    r = arcs.r[None, :]
    inside = P_max < EXTEND * r
    S = np.sqrt(np.maximum(r * r - np.minimum(P_max, r) ** 2, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        k = qn * (1.0 + P_max / S) / R**2 + r * r * (1.0 + qn * qn / R**2) / S**3
    k = np.where(inside, k, np.inf)
    return np.where(used, k, 0.0).max(axis=1, initial=0.0)


def _line_kappa(model: ReadingModel, poses, used, regions):
    """Per estimate, the Hessian bound of its line probes and whether all face their beams."""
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
        kappa = np.where(used, np.sqrt(2 * A**2 + B**2), 0.0).max(axis=1, initial=0.0)
    facing = np.where(used, D_min, 1.0).min(axis=1, initial=1.0) > 0
    return kappa, facing


def _factor(kappa, facing, gammas, eps, norm, regions) -> np.ndarray:
    """The small root of ``x <= Gamma (1 + a x^2)`` over Gamma, per estimate."""
    with np.errstate(divide="ignore", invalid="ignore"):
        c_m = {"1": 1.0, "2": 1.0, "inf": math.sqrt(3.0)}[parse_norm(norm)]
        a = kappa * c_m**2 / (2.0 * eps)
        disc = 1.0 - 4.0 * a * gammas**2
        root = np.sqrt(np.maximum(disc, 0.0))
        x = (1.0 - root) / (2.0 * a * gammas)
        # The large root ~ 1 / (a Gamma) is excluded when the poses lie within the region.
        closes = 2.0 * regions * c_m < (1.0 + root) / (2.0 * a * gammas)
        ok = facing & (disc > 0) & closes & np.isfinite(gammas)
        return np.where(ok, x / gammas, np.inf)
