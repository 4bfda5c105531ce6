"""The drift bound of a cylinder probe: how far its gradient moves over the sigma-ball.

The facet drift of :mod:`planner.certificate.spatial` with the normal allowed to turn
along the cylinder (as an arc's does in 2-D, :mod:`planner.certificate.arc_drift`): a
radial probe's hit stays within an angle psi around the axis and an offset Z along it,
so each component of the normal's and the moment's change is bounded term by term.

Derivation: docs/theory/brep.md#theory-cylinder-drift

Examples
--------
>>> import numpy as np
>>> c, t = cylinder_drift(np.zeros(3), 20.0, [[10.0, 0, 0]], [[-1.0, 0, 0]], [[1.0, 0, 0]],
...                       [10.0], 0.5, "2")
>>> c.shape, bool(np.isfinite(t).all() and (t > 0).all() and (t < 1).all())
((1, 6), True)
"""

from __future__ import annotations

import math

import numpy as np

from planner.core.displacement import parse_norm
from planner.spatial.probes import max_rotation, spatial_motion_bound

__all__ = ["cylinder_drift"]

_WIDEN = 1.0 + 1e-9


def point_motion(sigma: float, R: float, rho, norm: str) -> np.ndarray:
    """Largest motion of a point at distance rho from the centroid over the sigma-ball:
    ``max |t| + rho |r|`` over ``||(t, R r)||_m <= sigma``.

    Examples
    --------
    >>> point_motion(1.0, 2.0, np.array([0.0, 2.0]), "2").round(6).tolist()  # 1 and sqrt(2)
    [1.0, 1.414214]
    """
    k = np.asarray(rho, float) / float(R)
    if norm == "1":
        f = np.maximum(1.0, k)
    elif norm == "2":
        f = np.sqrt(1.0 + k * k)
    else:
        f = math.sqrt(3.0) * (1.0 + k)
    return f * float(sigma)


def cylinder_drift(
    centroid, R, contacts, directions, normals, radii, sigma, norm, axes=None, origins=None
):
    """Drift rows (components (k, 6), total (k,)) of radial cylinder probes.

    Parameters
    ----------
    centroid : array_like, shape (3,)
    R : float
    contacts, directions, normals : array_like, shape (k, 3)
    radii : array_like, shape (k,)
    sigma : float
    norm : {"1", "2", "inf"}
    axes, origins : array_like, shape (k, 3), optional
        The cylinders' axes and axis points: with them, radial probes get the tighter
        per-component bound of :func:`_radial_rows` (the smaller of the two is kept).

    Examples
    --------
    A radial probe onto a boss of radius 10 (axis z through the centroid), R = 20:

    >>> c, t = cylinder_drift(np.zeros(3), 20.0, [[10.0, 0, 0]], [[-1.0, 0, 0]],
    ...                       [[1.0, 0, 0]], [10.0], 0.5, "2", axes=[[0, 0, 1.0]],
    ...                       origins=[[0, 0, 0.0]])
    >>> c.round(3).tolist()
    [[0.062, 0.132, 0.025, 0.004, 0.031, 0.001]]
    """
    norm = parse_norm(norm)
    theta = max_rotation(sigma, R, norm)
    ell = np.asarray(directions, float).reshape(-1, 3)
    n = np.asarray(normals, float).reshape(-1, 3)
    p = np.asarray(contacts, float).reshape(-1, 3) - np.asarray(centroid, float)
    rho = np.asarray(radii, float).reshape(-1)
    # Every point near the contact moves by at most h (its own distance from the
    # centroid, plus the reach of the hit, at most R + the margin below).
    h = np.minimum(
        spatial_motion_bound(sigma, norm),
        point_motion(sigma, R, np.minimum(np.linalg.norm(p, axis=1), R), norm),
    )
    c = np.abs(np.einsum("ij,ij->i", n, ell))
    d = math.sin(theta) + h / rho
    ok = d < 1.0
    psi = np.arcsin(np.clip(d, 0.0, 1.0)) + theta
    kappa = 2.0 * np.sin(psi / 2.0)
    alpha = 2.0 * math.sin(theta / 2.0)
    A = alpha + kappa
    angle = np.arcsin(np.clip(c, 0.0, 1.0)) - theta - psi
    ok &= angle > 0
    d_min = np.where(ok, np.sin(np.where(ok, angle, 1.0)), 1.0)
    e_b = h + (rho * psi + h) / math.cos(theta)
    E = e_b + np.linalg.norm(p, axis=1) * kappa
    beta = 0.5 * theta * math.sqrt(1.0 + theta * theta / 9.0) + alpha
    m0 = np.linalg.norm(np.cross(p, n), axis=1)
    trans = (A / d_min)[:, None] + np.abs(n) * (A / (d_min * c))[:, None]
    trans_norm = A / d_min + A / (d_min * c)
    rot = (beta * (m0 + E) + E + m0 * A / c) / (R * d_min)
    comps = np.hstack([trans, np.repeat(rot[:, None], 3, axis=1)])
    total = np.sqrt(trans_norm**2 + rot**2)
    if axes is not None:
        rc, rt = _radial_rows(p, n, ell, rho, np.asarray(axes, float).reshape(-1, 3),
                              np.asarray(origins, float).reshape(-1, 3) - centroid, h, theta,
                              psi, alpha, beta, R)  # fmt: skip
        comps = np.minimum(comps, rc)
        total = np.minimum(total, rt)
    comps = comps * _WIDEN
    total = total * _WIDEN
    comps[~ok] = np.inf
    total[~ok] = np.inf
    return comps, total


def _radial_rows(p, n, ell, rho, a, P, h, theta, psi, alpha, beta, R):
    """The per-component bound of radial probes (``l = -n_0``): docs in the module.

    In the frame e1 = u_0 (the contact's radial direction), e2 = a x e1, a hit at angle
    phi (|phi| <= psi) and axial offset z (|z - z_0| <= Z) has ``n_b = s u(phi)``,
    ``m = s [P x u + z a x u]`` (P the axis point from the centroid), so each component
    of ``n_b - n_0`` and ``m - m_0`` is a sum of ``(cos phi - 1)``, ``sin phi`` and
    ``z - z_0`` terms, bounded one by one; ``n_b . l = -cos phi``.
    """
    k = len(p)
    inf = np.full((k, 6), np.inf), np.full(k, np.inf)
    radial = np.abs(np.abs(np.einsum("ij,ij->i", n, ell)) - 1.0) < 1e-9
    if not radial.any():
        return inf
    s = np.sign(np.einsum("ij,ij->i", n, (p - P) - np.einsum("ij,ij->i", p - P, a)[:, None] * a))
    e1 = n * s[:, None]
    e2 = np.cross(a, e1)
    z0 = np.einsum("ij,ij->i", p - P, a)
    sin_t, cos_t = math.sin(theta), math.cos(theta)
    Z = h + sin_t * (rho * psi + h) / cos_t
    one_c, sin_p = 1.0 - np.cos(psi), np.sin(np.minimum(psi, np.pi / 2))
    # D = Q n_b . l: |D - D_0| <= alpha + 1 - cos psi, |D| >= D_min.
    a_d = alpha + one_c
    d_min = np.maximum(np.cos(psi) - alpha, np.cos(np.minimum(theta + psi, np.pi / 2)))
    ok = radial & (d_min > 0)
    d_min = np.where(ok, d_min, 1.0)
    N = np.abs(e1) * one_c[:, None] + np.abs(e2) * sin_p[:, None]  # |n_b - n_0| per component
    trans = (alpha + N) / d_min[:, None] + np.abs(n) * (a_d / d_min)[:, None]
    Pe1, Pe2 = np.cross(P, e1), np.cross(P, e2)
    M = (
        np.abs(Pe1 + z0[:, None] * e2) * one_c[:, None]
        + (np.abs(Pe2 - z0[:, None] * e1) + Z[:, None] * np.abs(e1)) * sin_p[:, None]
        + Z[:, None] * np.abs(e2)
    )
    m0 = np.cross(p, n)
    m_norm = np.linalg.norm(m0, axis=1) + np.linalg.norm(M, axis=1)
    rot = (beta * m_norm[:, None] + M + np.abs(m0) * a_d[:, None]) / (R * d_min[:, None])
    comps = np.hstack([trans, rot])
    # The 2-norm of the deviation is at most that of its component bounds.
    total = np.linalg.norm(comps, axis=1)
    comps[~ok] = np.inf
    total[~ok] = np.inf
    return comps, total
