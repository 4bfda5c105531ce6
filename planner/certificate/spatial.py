"""The finite-sigma certificate for spatial probes: the planar proof in six dimensions.

The claim and its proof are those of :mod:`planner.certificate.bound` with weighted
displacements ``w = (x, y, z, R r)`` in the 6-D sigma-ball B: the mean value theorem on
each exact reading, a bound ``delta_k`` (and per-coordinate bounds ``E_kj``) on how far
probe k's weighted gradient moves over B, and :func:`planner.certificate.bound.certified_gamma`
(generic in the dimension) iterated down from B's diameter. Only the drift bound is new;
:func:`planner.certificate.dispatch.certify` is the entry point for spatial plans too.

The drift bound
---------------
Write ``theta`` for the largest rotation angle over B (:func:`max_rotation`), h for the
largest motion of a part point (:func:`spatial_motion_bound`) and
``alpha = 2 sin(theta / 2)``, which bounds ``|Q n - n|`` and ``||Q - I||``. At a pose
(t, Q = exp[r]) a probe (unit direction l) meeting its facet (outward normal n) at the
part-frame point b (relative to the centroid) reads
``lambda = (n . b_0 + n' . (t - s)) / (n' . l)`` with ``n' = Q n``; its gradient is

    d lambda / d t = n' / D,    d lambda / d r = J(r)^T Q (b x n) / D,    D = n' . l,

J the left Jacobian of exp (``d Q = [J dr] Q``), whose deviation from the identity is
``||J - I|| <= (theta / 2) sqrt(1 + theta^2 / 9)`` (on the plane normal to r, J - I has
entries ``(1 - cos theta) / theta <= theta / 2`` and ``(theta - sin theta) / theta <=
theta^2 / 6``). Validity keeps ``|D| >= D_min = sin(asin|D_0| - theta) > 0`` with
``D_0 = n . l``, and ``|D - D_0| <= alpha``. The pulled-back beam passes within h of the
nominal contact p and meets the facet's plane within ``h / D_min`` of that point, so
``|b - p| <= e_b = h (1 + 1 / D_min)``. Then, term by term,

- translation: ``|n'_j / D - n_j / D_0| <= alpha / D_min + |n_j| alpha / (D_min |D_0|)``;
- rotation (weighted by 1/R): ``||v - v_0|| <= [beta (|p x n| + e_b) + e_b +
  |p x n| alpha / |D_0|] / (R D_min)`` with ``beta = ||J^T Q - I|| <= ||J - I|| + alpha``.

Each is an upper bound by the triangle inequality, evaluated in floating point and
widened by a relative 1e-9 (far above the rounding of these few operations).

That bound assumes the beam meets the probe's facet plane in every pose. A probe whose
tube can reach a triangle off that plane (a curved patch, :mod:`planner.spatial.surface_probes`)
gets instead the bound over every triangle it can hit
(:func:`planner.certificate.surface.tube_drift_rows`); which probes those are is found
from the mesh, so plans read back from files are certified the same way.

Examples
--------
>>> import numpy as np
>>> from planner.spatial.mesh import Mesh
>>> from planner.spatial.probes import spatial_candidates
>>> c = spatial_candidates(Mesh.builtin("tetrahedron"), sigma=0.5)
>>> d = spatial_drift(c.mesh, c.starts, c.directions, c.contacts, c.normals, 0.5)
>>> d.components.shape, bool((d.norm > 0).all() and (d.norm < 0.2).all())
((12, 6), True)
"""

from __future__ import annotations

import math

import numpy as np

from planner.certificate.bound import Drift
from planner.certificate.surface import tube_drift_rows
from planner.core.displacement import parse_norm
from planner.spatial.probes import max_rotation, spatial_motion_bound

__all__ = ["spatial_drift"]

_WIDEN = 1.0 + 1e-9


def spatial_drift(mesh, starts, directions, contacts, normals, sigma: float, norm: str = "2"):
    """Bounds on how far each probe's weighted 6-D gradient moves over the sigma-ball.

    Parameters
    ----------
    mesh : Mesh
    starts, directions, contacts, normals : array_like, shape (k, 3)
        The probes, their nominal contacts and their facets' outward normals.
    sigma : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    planner.certificate.bound.Drift
        ``inf`` rows for a probe whose facet could turn edge-on inside the ball.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.probes import spatial_candidates
    >>> c = spatial_candidates(Mesh.builtin("tetrahedron"), sigma=0.5)
    >>> d = spatial_drift(c.mesh, c.starts, c.directions, c.contacts, c.normals, 0.5)
    >>> d.components.shape
    (12, 6)
    """
    norm = parse_norm(norm)
    R = mesh.radius
    theta = max_rotation(sigma, R, norm)
    h = spatial_motion_bound(sigma, norm)
    ell = np.asarray(directions, float).reshape(-1, 3)
    n = np.asarray(normals, float).reshape(-1, 3)
    p = np.asarray(contacts, float).reshape(-1, 3) - mesh.centroid
    c = np.abs(np.einsum("ij,ij->i", n, ell))
    k = len(ell)
    angle = np.arcsin(np.clip(c, 0.0, 1.0)) - theta
    ok = angle > 0
    d_min = np.where(ok, np.sin(np.where(ok, angle, 1.0)), 1.0)
    alpha = 2.0 * math.sin(theta / 2.0)
    j_dev = 0.5 * theta * math.sqrt(1.0 + theta * theta / 9.0)
    beta = j_dev + alpha
    e_b = h * (1.0 + 1.0 / d_min)
    pxn = np.linalg.norm(np.cross(p, n), axis=1)
    trans = alpha / d_min[:, None] + np.abs(n) * (alpha / (d_min * c))[:, None]
    trans_norm = alpha / d_min + alpha / (d_min * c)
    rot = (beta * (pxn + e_b) + e_b + pxn * alpha / c) / (R * d_min)
    components = np.hstack([trans, np.repeat(rot[:, None], 3, axis=1)]) * _WIDEN
    total = np.sqrt(trans_norm**2 + rot**2) * _WIDEN
    components[~ok] = np.inf
    total[~ok] = np.inf
    # Probes whose tube can reach triangles off their facet's plane (curved patches):
    # the bound over every triangle the tube can hit (planner.certificate.surface).
    rows, comps, tot = tube_drift_rows(mesh, starts, ell, p + mesh.centroid, n, sigma, norm)
    components[rows] = comps[rows]
    total[rows] = tot[rows]
    return Drift(components.reshape(k, 6), total)
