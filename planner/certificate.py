"""The finite-sigma certificate: a bound on the pose error that holds for the exact model.

Gamma(S) is first order: it bounds the error of the linearized readings. This module
bounds the error of the exact readings, for every pose in the sigma-ball.

The claim
---------
Let B be the sigma-ball of weighted displacements ``w = (x, y, R theta)``,
``||w||_m <= sigma``, and let the probes be valid over B (each one's first break lies
on its target edge for every pose in B, as :mod:`planner.probes` guarantees). For any
true pose ``o_t`` in B, any readings ``r`` with ``|r_k - h_k(o_t)| <= eps``, and any
pose ``o_e`` in B with ``|r_k - h_k(o_e)| <= eps`` for every probe k,

    ||w_e - w_t||_m <= gamma_certified.

Proof
-----
1. *Mean value form.* Each exact reading ``h_k`` is smooth on B (validity keeps the
   edge facing the beam, so its denominator ``n_theta . l`` never vanishes). B is
   convex, so the segment from ``w_t`` to ``w_e`` lies in B, and with ``d = w_e - w_t``
   the mean value theorem gives ``h_k(o_e) - h_k(o_t) = gbar_k . d`` with ``gbar_k``
   the weighted gradient at a point of that segment. Both poses explain ``r`` within
   eps, so ``|gbar_k . d| <= 2 eps``.
2. *How far gradients move.* With ``g_k`` the gradient at the nominal pose (the one
   the planner used) and ``delta_k = sup_{w in B} ||grad h_k(w) - g_k||_2``
   (:func:`gradient_drift`), ``|g_k . d| <= 2 eps + delta_k ||d||_2``.
3. *A polytope that shrinks to S.* So d lies in
   ``P(rho) = {d : |g_k . d| <= 2 eps + delta_k rho}`` for ``rho = ||d||_2``. P grows
   with rho; let ``F(rho) = max_{d in P(rho)} ||d||_2``: then ``rho <= F(rho)``.
4. *Iterating from above.* Both poses lie in B, so ``rho <= rho_0``, the 2-norm
   diameter of B. If ``rho <= rho_j`` then ``rho <= F(rho) <= F(rho_j) =: rho_{j+1}``
   (F is non-decreasing): every iterate bounds rho. The iterates decrease to a fixed
   point near ``||.||_2``-Gamma when the gradients move little (the contraction rate
   is about ``Gamma delta / (2 eps)``). Finally ``d in P(rho_J)``, so
   ``||d||_m <= max_{v in vertices P(rho_J)} ||v||_m =: gamma_certified``.

The certificate closes when the iteration contracts and ends below the m-diameter
``2 sigma`` of B (the trivial bound); otherwise there is none (``inf``) and
:func:`largest_closing_sigma` says which sigma would close for the same probes.

The drift bound
---------------
At a pose (t, theta) the weighted gradient of a probe (start s, unit direction l) on
an edge of outward normal n is ``(n_theta, -(J n) . b / R) / D`` with
``n_theta = Rot(theta) n``, ``D = n_theta . l``, J the quarter turn and b the contact
in the part's frame relative to the centroid. For fixed theta, ``(J n) . b`` is affine
in t with slope ``beta``, ``||beta||_2 = 1 / |D|`` and ``beta . l = 0`` (sliding along
the beam moves no contact). So the supremum over the t-slice of B at theta is bounded
by the translation part's deviation and the rotation part's deviation plus
``T(theta) ||beta||_* / (R |D|)``, T the slice's size in the norm dual to ``||beta||_*``.
The theta range ``|R theta| <= sigma`` is cut into cells, and every cell's value is
enclosed by interval arithmetic (:mod:`planner.interval`), rounding included.

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)
>>> c = certify(s)
>>> c.certified and 1.0 <= c.gamma_certified / s.gamma < 1.1
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.displacement import norm_values, parse_norm, vertices
from planner.interval import Interval

__all__ = [
    "Certificate",
    "gradient_drift",
    "certified_gamma",
    "certify",
    "largest_closing_sigma",
    "DRIFT_CELLS",
]

#: Cells the rotation range is cut into for the interval enclosures.
DRIFT_CELLS = 64
# Iterations of the top-down fixed point (it contracts geometrically when it closes).
_MAX_ITERATIONS = 200
_RTOL = 1e-10


@dataclass(frozen=True)
class Certificate:
    """A finite-sigma bound on the pose error, or the reason there is none.

    Attributes
    ----------
    gamma_certified : float
        Bound on ``||w_e - w_t||_m`` for the exact model (``inf`` when it does not close).
    certified : bool
        True when the bound closed below the trivial ``2 sigma``.
    drift : numpy.ndarray
        Per probe, the bound on how far its weighted gradient moves over the sigma-ball.
    rho : float
        The final bound on ``||w_e - w_t||_2`` of the iteration.
    note : str
        One line saying how it closed, or why not.
    """

    gamma_certified: float
    certified: bool
    drift: np.ndarray
    rho: float
    note: str


def _slice_size(sigma: float, R: float, theta: Interval, norm: str) -> np.ndarray:
    """Largest translation size in the t-slice of B over each theta cell."""
    closest = np.where(
        (theta.lo <= 0) & (theta.hi >= 0), 0.0, np.minimum(abs(theta.lo), abs(theta.hi))
    )
    rot = R * closest
    if norm == "2":
        return np.sqrt(np.maximum(sigma * sigma - rot * rot, 0.0))
    if norm == "1":
        return np.maximum(sigma - rot, 0.0)
    return np.full_like(rot, sigma)


def gradient_drift(
    starts,
    directions,
    points,
    normals,
    centroid,
    radius: float,
    sigma: float,
    norm: str = "2",
    cells: int = DRIFT_CELLS,
) -> np.ndarray:
    """``delta_k``: bound on ``||grad h_k(w) - grad h_k(0)||_2`` over the sigma-ball.

    Parameters
    ----------
    starts, directions : array_like, shape (k, 2)
        Probe starts and unit travel directions.
    points, normals : array_like, shape (k, 2)
        A point of each target edge's line and its outward unit normal, at the nominal pose.
    centroid : array_like, shape (2,)
    radius : float
        The part radius R (rotation weight).
    sigma : float
    norm : {"1", "2", "inf"}
    cells : int
        Cells of the rotation range (more: tighter, slower).

    Returns
    -------
    numpy.ndarray, shape (k,)
        ``inf`` for a probe whose edge could turn edge-on to the beam inside the ball.

    Examples
    --------
    >>> d = gradient_drift([[0, -50.0]], [[0, 1.0]], [[0, -10.0]], [[0, -1.0]], [0, 0], 10.0, 0.1)
    >>> 0.0 < float(d[0]) < 0.05
    True
    """
    norm = parse_norm(norm)
    s = np.asarray(starts, float).reshape(-1, 2) - np.asarray(centroid, float)
    ell = np.asarray(directions, float).reshape(-1, 2)
    a = np.asarray(points, float).reshape(-1, 2) - np.asarray(centroid, float)
    n = np.asarray(normals, float).reshape(-1, 2)
    m = np.stack([-n[:, 1], n[:, 0]], axis=1)  # J n, the quarter-turned normal
    R = float(radius)
    # Scalars of the nominal frame, one per probe: shape (k, 1) against cells (1, C).
    nl, ml = _dot(n, ell), _dot(m, ell)
    ns, ms = _dot(n, s), _dot(m, s)
    na = _dot(n, a)
    K0 = ms + ml / nl * (na - ns)  # (J n) . b at the nominal contact
    edges = np.linspace(-sigma / R, sigma / R, cells + 1)
    theta = Interval(edges[None, :-1], edges[None, 1:])
    if not (edges[-1] < math.pi / 2):
        return np.full(len(s), np.inf)
    C, S = theta.cos(), theta.sin()
    D = C * nl + S * ml  # n_theta . l
    facing = (D.lo > 0) | (D.hi < 0)
    out = np.full(len(s), np.inf)
    ok = facing.all(axis=1)
    if not ok.any():
        return out
    keep = np.flatnonzero(ok)

    def sel(v):
        return v[keep] if np.ndim(v) else v

    C1 = Interval(
        np.broadcast_to(C.lo, (len(keep), cells)), np.broadcast_to(C.hi, (len(keep), cells))
    )
    S1 = Interval(
        np.broadcast_to(S.lo, (len(keep), cells)), np.broadcast_to(S.hi, (len(keep), cells))
    )
    nl, ml, ns, ms, na, K0 = (sel(v) for v in (nl, ml, ns, ms, na, K0))
    D = C1 * nl + S1 * ml
    mtl = C1 * ml - S1 * nl  # m_theta . l
    K = (C1 * ms - S1 * ns) + mtl / D * (na - C1 * ns - S1 * ms)
    trans2 = (C1 / D - 1.0 / nl).square() + (S1 / D).square()
    rot = (K / D - K0 / nl).abs()
    # beta = ((m_theta . l) n_theta - D m_theta) / D, in world coordinates.
    nk, mk = n[keep][:, None, :], m[keep][:, None, :]
    bx = mtl * (C1 * nk[..., 0] + S1 * mk[..., 0]) - D * (C1 * mk[..., 0] - S1 * nk[..., 0])
    by = mtl * (C1 * nk[..., 1] + S1 * mk[..., 1]) - D * (C1 * mk[..., 1] - S1 * nk[..., 1])
    absD = D.abs()
    if norm == "2":
        beta = absD.reciprocal()  # ||beta||_2 = 1 / |D| exactly
    elif norm == "inf":  # the t-slice is a box: the dual norm is the 1-norm
        beta = (bx.abs() + by.abs()) / absD / absD
    else:  # the t-slice is a diamond: the dual norm is the inf-norm
        beta = Interval(np.zeros_like(bx.lo), np.maximum(bx.abs().hi, by.abs().hi)) / absD / absD
    T = _slice_size(sigma, R, theta, norm)
    rot_total = rot + beta * T / absD if norm == "2" else rot + beta * T
    bound = (trans2 + (rot_total / R).square()).sqrt()
    out[keep] = bound.hi.max(axis=1)
    return out


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", u, v)[:, None]


def _diameter_2(sigma: float, norm: str, dim: int) -> float:
    """2-norm diameter of the m-ball of radius sigma in ``dim`` dimensions."""
    return 2.0 * sigma * (math.sqrt(dim) if norm == "inf" else 1.0)


def certified_gamma(
    G: np.ndarray, drift: np.ndarray, eps: float, sigma: float, norm: str = "2"
) -> tuple[float, float]:
    """The top-down fixed point of the proof: ``(gamma_certified, rho)``.

    Parameters
    ----------
    G : array_like, shape (k, d)
        Weighted gradients at the nominal pose.
    drift : array_like, shape (k,)
        :func:`gradient_drift` of the same probes.
    eps, sigma : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    (float, float)
        ``(inf, inf)`` when the bound does not close.

    Examples
    --------
    >>> import numpy as np
    >>> g, r = certified_gamma(np.eye(3), np.zeros(3), eps=0.5, sigma=10.0, norm="inf")
    >>> round(g, 12)  # no drift: exactly Gamma, the cube |w_i| <= 1
    1.0
    """
    norm = parse_norm(norm)
    G = np.asarray(G, float)
    drift = np.asarray(drift, float).ravel()
    if len(G) == 0 or not np.isfinite(drift).all():
        return math.inf, math.inf
    dim = G.shape[1]
    rho = _diameter_2(sigma, norm, dim)
    v = None
    for _ in range(_MAX_ITERATIONS):
        v = _vertices(G, eps, drift, rho)
        if v is None:
            return math.inf, math.inf
        new = float(np.linalg.norm(v, axis=1).max())
        if new >= rho:  # no contraction: the iteration proves nothing below rho
            break
        converged = new > rho * (1.0 - _RTOL)
        rho = new
        if converged:
            break
    v = _vertices(G, eps, drift, rho)
    g = float(norm_values(v, norm).max()) if v is not None else math.inf
    if not g < 2.0 * sigma:
        return math.inf, math.inf
    return g, rho


def _vertices(G: np.ndarray, eps: float, drift: np.ndarray, rho: float):
    """Vertices of ``P(rho) = {d : |g_k . d| <= 2 eps + delta_k rho}``."""
    # Scale each row to a common right-hand side 2 eps: the same polytope.
    scale = (2.0 * eps) / (2.0 * eps + drift * rho)
    return vertices(G * scale[:, None], eps)


def certify(strategy, sigma: float | None = None) -> Certificate:
    """The certificate of a planar :class:`planner.Strategy` (at its sigma by default).

    Parameters
    ----------
    strategy : Strategy
    sigma : float, optional
        Certify for this ball instead (at most the plan's sigma: validity was proven
        for the plan's ball only).
    """
    s = strategy
    sig = s.sigma if sigma is None else float(sigma)
    if sig > s.sigma * (1 + 1e-12):
        raise ValueError(f"cannot certify sigma {sig:g} above the plan's {s.sigma:g}")
    P = s.probes
    part = s.part
    drift = gradient_drift(
        [p.start for p in P],
        [p.direction for p in P],
        [part.vertices[p.edge] for p in P],
        [part.normals[p.edge] for p in P],
        part.centroid,
        part.radius,
        sig,
        s.norm,
    )
    g, rho = certified_gamma(s.gradients, drift, s.eps, sig, s.norm)
    units = part.units
    if math.isfinite(g):
        note = (
            f"certified: pose error <= {g:.6g} {units} for the exact model over the "
            f"sigma-ball ({g / s.gamma:.4f} Gamma)"
        )
        return Certificate(g, True, drift, rho, note)
    best = largest_closing_sigma(s)
    hint = f"; it closes for sigma <= {best:.3g} {units}" if best > 0 else ""
    note = (
        f"no finite-sigma certificate at sigma {sig:g} {units}: the part is too small for it{hint}"
    )
    return Certificate(math.inf, False, drift, math.inf, note)


def largest_closing_sigma(strategy, steps: int = 30) -> float:
    """The largest sigma (at most the plan's) at which the same probes certify; 0 if none."""
    lo, hi = 0.0, strategy.sigma
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if mid <= 0:
            break
        if _closes(strategy, mid):
            lo = mid
        else:
            hi = mid
    return lo


def _closes(strategy, sigma: float) -> bool:
    P = strategy.probes
    part = strategy.part
    drift = gradient_drift(
        [p.start for p in P],
        [p.direction for p in P],
        [part.vertices[p.edge] for p in P],
        [part.normals[p.edge] for p in P],
        part.centroid,
        part.radius,
        sigma,
        strategy.norm,
    )
    return math.isfinite(
        certified_gamma(strategy.gradients, drift, strategy.eps, sigma, strategy.norm)[0]
    )
