"""Gradient drift of probes on circular arcs, and of a planar plan's probes by feature kind.

:func:`arc_gradient_drift` has the contract of
:func:`planner.certificate.bound.gradient_drift` (a :class:`~planner.certificate.bound.Drift`
bounding how far each probe's weighted gradient moves over the sigma-ball), for a ray
meeting a circle; :func:`probe_drift` picks the rule by each probe's feature.

Derivation: docs/theory/arcs.md#theory-arc-drift

Examples
--------
>>> d = arc_gradient_drift([[0, -50.0]], [[0, 1.0]], [[0, 0.0]], [5.0], [0, 0], 10.0, 0.1)
>>> 0.0 < float(d.norm[0]) < 0.1 and bool((d.components[0] <= d.norm[0] + 1e-15).all())
True
"""

from __future__ import annotations

import math

import numpy as np

from planner.certificate.bound import DRIFT_CELLS, Drift, _slice_size, gradient_drift
from planner.core.displacement import parse_norm
from planner.core.interval import Interval

__all__ = ["arc_gradient_drift", "arc_nominal_gradients", "probe_drift"]

# Relative widening of the monotone tan(alpha) enclosure: covers its float rounding.
_WIDEN = 1e-13


def arc_nominal_gradients(starts, directions, centers, radii, centroid, radius: float):
    """Weighted gradients at the nominal pose of probes on circles, shape (k, 3).

    Parameters
    ----------
    starts, directions : array_like, shape (k, 2)
        Probe starts and unit travel directions.
    centers : array_like, shape (k, 2)
        Each target circle's center at the nominal pose.
    radii : array_like, shape (k,)
    centroid : array_like, shape (2,)
    radius : float
        The part radius R (rotation weight).

    Returns
    -------
    numpy.ndarray, shape (k, 3)
        ``(l + tan(alpha0) l_perp, (J q) . (l + tan(alpha0) l_perp) / R)``, q the center
        relative to the centroid (docs/theory/arcs.md#theory-arc-drift).

    Examples
    --------
    Beams down onto a circle of radius 10 about the origin (centroid (0, 5), R = 10):
    through the center, the reading sees translation along the beam only; offset by 6,
    the contact (6, 8) has normal (0.6, 0.8), so ``n / (n . l) = (-0.75, -1)``:

    >>> g = arc_nominal_gradients([[0.0, 20.0], [6.0, 20.0]], [[0.0, -1.0]] * 2,
    ...                           [[0.0, 0.0]] * 2, [10.0, 10.0], [0.0, 5.0], 10.0)
    >>> (np.round(g, 4) + 0.0).tolist()
    [[0.0, -1.0, 0.0], [-0.75, -1.0, -0.375]]
    """
    s = np.asarray(starts, float).reshape(-1, 2) - np.asarray(centroid, float)
    ell = np.asarray(directions, float).reshape(-1, 2)
    q = np.asarray(centers, float).reshape(-1, 2) - np.asarray(centroid, float)
    r = np.asarray(radii, float).ravel()
    lp = np.stack([-ell[:, 1], ell[:, 0]], axis=1)
    P0 = np.einsum("ij,ij->i", q - s, lp)
    # sin(alpha0) = P0 / r: tan(alpha0) = P0 / sqrt(r^2 - P0^2) (theory-arc-drift).
    tan0 = P0 / np.sqrt(np.maximum(r * r - P0 * P0, 0.0))
    v = np.stack([-q[:, 1], q[:, 0]], axis=1)  # J q
    # d h / d t = l + tan(alpha) l_perp = n / (n . l): the line formula at the contact.
    along = ell + tan0[:, None] * lp
    return np.column_stack([along, np.einsum("ij,ij->i", v, along) / radius])


def arc_gradient_drift(
    starts,
    directions,
    centers,
    radii,
    centroid,
    radius: float,
    sigma: float,
    norm: str = "2",
    cells: int = DRIFT_CELLS,
) -> Drift:
    """Bounds on how far each arc probe's weighted gradient moves over the sigma-ball.

    Parameters
    ----------
    starts, directions : array_like, shape (k, 2)
        Probe starts and unit travel directions.
    centers : array_like, shape (k, 2)
        Each target circle's center at the nominal pose.
    radii : array_like, shape (k,)
    centroid : array_like, shape (2,)
    radius : float
        The part radius R (rotation weight).
    sigma : float
    norm : {"1", "2", "inf"}
    cells : int
        Cells of the rotation range.

    Returns
    -------
    Drift
        ``inf`` for a probe whose beam could miss its circle inside the ball.

    Examples
    --------
    The beam down onto the top of a half disc's arc: the contact slides, so the
    x component drifts most; a beam grazing the circle's edge may miss it:

    >>> from planner.planar.part import Part
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> arc = half_disc.boundary[0]  # radius 10 about the origin; centroid (0, 4.24)
    >>> args = ([arc.center], [arc.radius], half_disc.centroid, half_disc.radius, 0.5)
    >>> d = arc_gradient_drift([[0.0, 20.0]], [[0.0, -1.0]], *args)
    >>> np.round(d.components, 4).tolist(), np.round(d.norm, 4).tolist()
    ([[0.0544, 0.0, 0.0227]], [0.0589])
    >>> arc_gradient_drift([[9.99, 20.0]], [[0.0, -1.0]], *args).norm.tolist()
    [inf]
    """
    norm = parse_norm(norm)
    s = np.asarray(starts, float).reshape(-1, 2) - np.asarray(centroid, float)
    ell = np.asarray(directions, float).reshape(-1, 2)
    q = np.asarray(centers, float).reshape(-1, 2) - np.asarray(centroid, float)
    r = np.asarray(radii, float).ravel()[:, None]
    k = len(s)
    R = float(radius)
    out = np.full((k, 4), np.inf)
    edges = np.linspace(-sigma / R, sigma / R, cells + 1)
    # The interval cos and sin need |theta| <= pi/2: beyond, no bound.
    if not (edges[-1] < math.pi / 2) or k == 0:
        return Drift(out[:, :3], out[:, 3])
    theta = Interval(edges[None, :-1], edges[None, 1:])
    C, S = theta.cos(), theta.sin()
    lp = np.stack([-ell[:, 1], ell[:, 0]], axis=1)
    g0 = arc_nominal_gradients(s, ell, q, r.ravel(), np.zeros(2), R)
    P0 = np.einsum("ij,ij->i", q - s, lp)[:, None]
    tan0 = g0[:, 0:1] * lp[:, 0:1] + g0[:, 1:2] * lp[:, 1:2]  # tan(alpha0) = g0 . l_perp

    def rotated_dot(vec: np.ndarray, axis: np.ndarray) -> Interval:
        # (Rot(theta) vec) . axis = C (vec . axis) + S ((J vec) . axis), per probe (k, 1)
        # and cell (1, C).
        a = (vec[:, 0] * axis[:, 0] + vec[:, 1] * axis[:, 1])[:, None]
        b = (vec[:, 0] * axis[:, 1] - vec[:, 1] * axis[:, 0])[:, None]
        return C * a + S * b

    # Translation slice: ||t||_2 <= T2 (the 1-ball's t-slice lies in the 2-ball of its
    # radius; the inf-ball's in sqrt(2) times it).
    T = _slice_size(sigma, R, theta, norm)
    T2 = T * (math.sqrt(2.0) if norm == "inf" else 1.0) * (1.0 + 1e-15)
    # P = P0 + (Rot(theta) q - q) . l_perp + [-T2, T2]
    P = rotated_dot(q, lp) - Interval.point((q * lp).sum(1)[:, None]) + P0
    P = Interval(P.lo - T2, P.hi + T2)
    # |P| < r with a margin: else the beam may miss or graze the circle (inf).
    inside = (np.maximum(np.abs(P.lo), np.abs(P.hi)) < r * (1.0 - 1e-12)).all(axis=1)
    if not inside.any():
        return Drift(out[:, :3], out[:, 3])
    with np.errstate(invalid="ignore", divide="ignore"):
        # tan(alpha) increases with P: its values at P's ends enclose it.
        f_lo = P.lo / np.sqrt(np.maximum(r * r - P.lo * P.lo, 0.0))
        f_hi = P.hi / np.sqrt(np.maximum(r * r - P.hi * P.hi, 0.0))
    tiny = np.finfo(float).tiny
    tan = Interval(f_lo - _WIDEN * np.abs(f_lo) - tiny, f_hi + _WIDEN * np.abs(f_hi) + tiny)
    v = np.stack([-q[:, 1], q[:, 0]], axis=1)  # J q: Rot(theta) J q = J Rot(theta) q
    A = rotated_dot(v, ell)
    B = rotated_dot(v, lp)
    # d h / d (R theta) = (J Rot q) . (l + tan l_perp) / R, less the nominal entry.
    rot = (A + tan * B) * (1.0 / R) - Interval.point(g0[:, 2:3])
    # The translation part deviates by (tan - tan0) l_perp.
    dtan = (tan - Interval.point(tan0)).abs()
    bound = (dtan.square() + rot.square()).sqrt()
    comp_x = (dtan * np.abs(lp[:, 0:1])).hi.max(axis=1)
    comp_y = (dtan * np.abs(lp[:, 1:2])).hi.max(axis=1)
    keep = inside
    out[keep, 0] = comp_x[keep]
    out[keep, 1] = comp_y[keep]
    out[keep, 2] = rot.abs().hi.max(axis=1)[keep]
    out[keep, 3] = bound.hi.max(axis=1)[keep]
    return Drift(out[:, :3], out[:, 3])


def probe_drift(part, probes, sigma: float, norm: str) -> Drift:
    """The drift of a plan's probes, each bounded by the rule of its feature's kind.

    Line probes use :func:`planner.certificate.bound.gradient_drift` on their edge, arc
    probes :func:`arc_gradient_drift` on their circle.

    Parameters
    ----------
    part : Part
    probes : list of Probe
        Each names its target edge and, where known, its boundary feature.
    sigma : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    Drift
        In the order of ``probes``.

    Examples
    --------
    A half disc's plan: two probes on the flat side (feature 1), one on the arc:

    >>> from planner.planar.part import Part
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> arc = half_disc.boundary[0]  # radius 10 about the origin; centroid (0, 4.24)
    >>> from planner import plan
    >>> s = plan(half_disc, 0.5, 0.025)
    >>> [p.feature for p in s.probes]
    [1, 1, 0]
    >>> d = probe_drift(s.part, s.probes, s.sigma, s.norm)
    >>> np.round(d.norm, 4).tolist()
    [0.0584, 0.0584, 0.0502]
    >>> bool(np.array_equal(d.norm, s.certificate.drift.norm))
    True
    """
    k = len(probes)
    comps, norms = np.full((k, 3), np.inf), np.full(k, np.inf)
    kinds = [_feature(part, p).kind for p in probes]
    lines = [i for i in range(k) if kinds[i] == "line"]
    arcs = [i for i in range(k) if kinds[i] == "arc"]
    if lines:
        d = gradient_drift(
            [probes[i].start for i in lines],
            [probes[i].direction for i in lines],
            [part.vertices[probes[i].edge] for i in lines],
            [part.normals[probes[i].edge] for i in lines],
            part.centroid,
            part.radius,
            sigma,
            norm,
        )
        comps[lines], norms[lines] = d.components, d.norm
    if arcs:
        feats = [_feature(part, probes[i]) for i in arcs]
        d = arc_gradient_drift(
            [probes[i].start for i in arcs],
            [probes[i].direction for i in arcs],
            [f.center for f in feats],
            [f.radius for f in feats],
            part.centroid,
            part.radius,
            sigma,
            norm,
        )
        comps[arcs], norms[arcs] = d.components, d.norm
    return Drift(comps, norms)


def _feature(part, probe):
    index = probe.feature if probe.feature >= 0 else int(part.edge_feature[probe.edge])
    return part.boundary[index]
