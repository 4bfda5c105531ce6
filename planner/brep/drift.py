"""The drift bound of a cylinder probe: how far its gradient moves over the sigma-ball.

The facet drift of :mod:`planner.certificate.spatial` with the normal allowed to turn
along the cylinder (as an arc's does in 2-D, :mod:`planner.certificate.arc_drift`).
A radial probe (unit direction l = -n_0 at the contact p, radius rho) of a valid plan
meets only its own face over the ball. Pulled back into the part's frame the beam passes
within h of p with a direction within theta of l; in the plane normal to the axis its
distance from the axis is at most ``d = rho sin(theta) + h`` (< rho: it meets the
cylinder), so the hit b sits at most ``psi = asin(d / rho) + theta`` around the axis from
p. Its normal then turns by ``kappa = 2 sin(psi / 2)`` (``|n_b - n_0| <= kappa``), the
displaced normal ``n' = Q n_b`` by ``A = alpha + kappa``, and ``|b - p| <= e_b =
h + (rho psi + h) / cos(theta)``. The gradient at b is the tangent plane's (the first
derivative of a ray-surface distance sees only the tangent plane), so the terms of the
facet bound hold with alpha -> A in the normal's terms, ``D_min = sin(asin|D_0| - theta -
psi)`` and ``|m - m_0| <= E = e_b + |p - c| kappa`` for the moment ``m = (b - c) x n_b``:

- translation: ``|n'_j / D - n_0j / D_0| <= A / D_min + |n_0j| A / (D_min |D_0|)``;
- rotation: ``||v - v_0|| <= [beta (|m_0| + E) + E + |m_0| A / |D_0|] / (R D_min)``.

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


def cylinder_drift(centroid, R, contacts, directions, normals, radii, sigma, norm, extra=0.0):
    """Drift rows (components (k, 6), total (k,)) of radial cylinder probes.

    Parameters
    ----------
    centroid : array_like, shape (3,)
    R : float
    contacts, directions, normals : array_like, shape (k, 3)
    radii : array_like, shape (k,)
    sigma : float
    norm : {"1", "2", "inf"}
    extra : float
        Added to the motion bound h (the tessellation's deflection, for validity margins).
    """
    norm = parse_norm(norm)
    theta = max_rotation(sigma, R, norm)
    h = spatial_motion_bound(sigma, norm) + float(extra)
    ell = np.asarray(directions, float).reshape(-1, 3)
    n = np.asarray(normals, float).reshape(-1, 3)
    p = np.asarray(contacts, float).reshape(-1, 3) - np.asarray(centroid, float)
    rho = np.asarray(radii, float).reshape(-1)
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
    comps = np.hstack([trans, np.repeat(rot[:, None], 3, axis=1)]) * _WIDEN
    total = np.sqrt(trans_norm**2 + rot**2) * _WIDEN
    comps[~ok] = np.inf
    total[~ok] = np.inf
    return comps, total
