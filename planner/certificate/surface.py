"""Drift bounds for probes whose tube can reach several triangles (curved patches).

A probe on a curved patch (:mod:`planner.spatial.surface_probes`) reads a continuous,
piecewise linear function of the pose, so its mean-value gradient lies in the hull of
the gradients of the triangles it can hit; :func:`tube_drift_rows` bounds the drift of
each of those triangles (the 6-D drift of :mod:`planner.certificate.spatial`) and keeps
the largest, for the probes whose tube leaves their facet's plane.

Derivation: docs/theory/spatial.md#theory-surface-drift

Examples
--------
>>> import math
>>> import numpy as np
>>> from planner.spatial.mesh import Mesh
>>> from planner.spatial.surface_probes import patch_candidates
>>> m = Mesh.builtin("stepped-shaft")      # at sigma 1 the tube spans panels of its cylinders
>>> theta, h = 1.0 / m.radius, math.sqrt(2) * 1.0
>>> c = patch_candidates(m, m.patches.members[1], theta, h)
>>> n = m.face_normals[c["faces"]]
>>> rows, comps, total = tube_drift_rows(m, c["starts"], c["directions"], c["contacts"], n,
...                                      1.0, "2")
>>> bool(rows.all()), bool(np.isfinite(total).all() and (0.3 < total).all() and (total < 1).all())
(True, True)
"""

from __future__ import annotations

import math

import numpy as np

from planner.core.displacement import parse_norm
from planner.spatial.patches import faces_near

__all__ = ["tube_drift_rows"]

# Relative widening of each row: far above the rounding of these few operations.
_WIDEN = 1.0 + 1e-9
# The certificate's corridor ends this much (relative) beyond the candidates' ends.
_REACH_WIDEN = 1.0 + 1e-5
# Coplanar within float noise: the facet tolerances of planner.spatial.facets, a little wider.
_NORMAL_TOL = 2e-6
_OFFSET_RTOL = 1e-8


def tube_drift_rows(mesh, starts, directions, contacts, normals, sigma: float, norm: str):
    """Drift rows for the probes whose tube can reach a triangle off their facet's plane.

    Parameters
    ----------
    mesh : Mesh
    starts, directions, contacts, normals : array_like, shape (k, 3)
    sigma : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    (rows, components, total)
        ``rows`` (k,) bool: the probes that need this bound; ``components`` (k, 6) and
        ``total`` (k,) hold it on those rows (zero elsewhere; ``inf`` where a reachable
        triangle could turn edge-on).

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.probes import spatial_candidates
    >>> c = spatial_candidates(Mesh.builtin("block-pocket"), 0.5)
    >>> rows, comps, total = tube_drift_rows(
    ...     c.mesh, c.starts, c.directions, c.contacts, c.normals, 0.5, "2"
    ... )
    >>> int(rows.sum()), comps.shape   # planar facets: every tube stays on its facet's plane
    (0, (88, 6))
    """
    from planner.spatial.probes import max_rotation, spatial_motion_bound

    norm = parse_norm(norm)
    R = mesh.radius
    theta = max_rotation(sigma, R, norm)
    # h a little larger: a margin against rounding (theory-surface-drift).
    h = spatial_motion_bound(sigma, norm) * (1.0 + 1e-9) + 1e-12 * R
    s = np.asarray(starts, float).reshape(-1, 3)
    ell = np.asarray(directions, float).reshape(-1, 3)
    c_pt = np.asarray(contacts, float).reshape(-1, 3)
    n0 = np.asarray(normals, float).reshape(-1, 3)
    k = len(s)
    rows = np.zeros(k, bool)
    comps = np.zeros((k, 6))
    total = np.zeros(k)
    if not k:
        return rows, comps, total
    c0 = np.abs(np.einsum("ij,ij->i", n0, ell))
    # D_min of the probe's own facet; nan where it could turn edge-on (no bound then).
    ang0 = np.arcsin(np.clip(c0, 0.0, 1.0)) - theta
    d0 = np.where(ang0 > 0, np.sin(np.maximum(ang0, 1e-300)), np.nan)
    # e = c + (h + h / D_min) l, beyond both validity rules' ends: every hit is on [s, e].
    reach = (h + h / d0) * _REACH_WIDEN
    ends = c_pt + np.where(np.isfinite(reach), reach, 0.0)[:, None] * ell
    sin_th = math.sin(theta)
    fn = mesh.face_normals

    def can_face(ci, tj):
        # Triangles that can face the beam in some pose (kept slivers count): H.
        return (np.einsum("ij,ij->i", fn[tj], ell[ci]) < sin_th + 1e-12) | mesh.degenerate[tj]

    ci, tj = faces_near(mesh, s, ends, h, select=can_face)
    nj = fn[tj]
    a = mesh.triangles[tj, 0]
    delta = np.abs(np.einsum("ij,ij->i", nj, c_pt[ci] - a))
    chord = np.linalg.norm(nj - n0[ci], axis=1)
    # Off the facet's plane beyond float noise: only those probes need the tube bound.
    off_plane = (chord > _NORMAL_TOL) | (delta > _OFFSET_RTOL * R) | mesh.degenerate[tj]
    rows[ci[off_plane]] = True
    rows |= ~np.isfinite(reach)
    keep = rows[ci]
    ci, tj, nj, delta = ci[keep], tj[keep], nj[keep], delta[keep]
    cj = -np.einsum("ij,ij->i", nj, ell[ci])
    ang = np.arcsin(np.clip(cj, 0.0, 1.0)) - theta
    # A triangle that may turn edge-on (or a sliver) has no finite gradient: inf.
    ok = (ang > 0) & ~mesh.degenerate[tj]
    d_min = np.where(ok, np.sin(np.where(ok, ang, 1.0)), 1.0)
    cj_safe = np.where(ok, cj, 1.0)
    # The 6-D drift's alpha and beta (docs/theory/spatial.md#theory-surface-drift).
    alpha = 2.0 * math.sin(theta / 2.0)
    beta = 0.5 * theta * math.sqrt(1.0 + theta * theta / 9.0) + alpha
    # |b - c| <= e_j: the hit's part-frame point on j's plane, near the beam line.
    t_par = (delta + h * np.sqrt(np.maximum(0.0, 1.0 - cj_safe**2))) / cj_safe
    e_b = np.sqrt(t_par**2 + h * h)
    p = c_pt[ci] - mesh.centroid
    pxn = np.linalg.norm(np.cross(p, nj), axis=1)
    # The 6-D drift with n_j, c_j for |D_0| and e_b = e_j (theory-surface-drift).
    trans = alpha / d_min[:, None] + np.abs(nj) * (alpha / (d_min * cj_safe))[:, None]
    trans_norm = alpha / d_min + alpha / (d_min * cj_safe)
    rot = (beta * (pxn + e_b) + e_b + pxn * alpha / cj_safe) / (R * d_min)
    drift_c = np.hstack([trans, np.repeat(rot[:, None], 3, axis=1)])
    drift_n = np.sqrt(trans_norm**2 + rot**2)
    # The offset of triangle j's nominal gradient at c from the probe's g_0.
    g_j = _gradient(mesh, c_pt[ci], ell[ci], nj)
    g_0 = _gradient(mesh, c_pt[ci], ell[ci], n0[ci])
    with np.errstate(invalid="ignore"):  # inf - inf: an edge-on triangle (see _gradient)
        offset = np.where(np.isfinite(g_j) & np.isfinite(g_0), g_j - g_0, np.inf)
    diff = np.abs(offset)
    # |g_j(w) - g_0| <= |G(c, n_j) - g_0| + drift: the triangle inequality, widened.
    pair_c = (diff + drift_c) * _WIDEN
    pair_n = (np.linalg.norm(offset, axis=1) + drift_n) * _WIDEN
    pair_c[~ok] = np.inf
    pair_n[~ok] = np.inf
    # The probe's row is the largest over its triangles H (the hull holds its gradient).
    np.maximum.at(comps, ci, pair_c)
    np.maximum.at(total, ci, pair_n)
    comps[~np.isfinite(reach)] = np.inf
    total[~np.isfinite(reach)] = np.inf
    return rows, comps, total


def _gradient(mesh, contacts, directions, normals) -> np.ndarray:
    """``(n, (p x n) / R) / (n . l)`` (as :func:`planner.spatial.probes.spatial_gradients`)."""
    p = contacts - mesh.centroid
    nl = np.einsum("ij,ij->i", normals, directions)
    g = np.hstack([normals, np.cross(p, normals) / mesh.radius])
    # A triangle edge-on to the beam (its plane along it) has no finite gradient: its
    # pair's drift is infinite, and the certificate does not close (found by review: a
    # plan file read at a larger sigma reached such triangles with numpy's warnings).
    with np.errstate(divide="ignore", invalid="ignore"):
        out = g / nl[:, None]
    out[~np.isfinite(out).all(axis=1)] = np.inf
    return out
