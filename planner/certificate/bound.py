"""The finite-sigma certificate: a bound on the pose error that holds for the exact model.

Gamma(S) bounds the error of the linearized readings; ``gamma_certified`` bounds that of
the exact readings for every pose in the sigma-ball (mean value theorem, interval bounds
on how far each gradient moves, a polytope iterated down from the ball's diameter). This
module holds what every plan kind shares: :class:`Drift`, the polytope bounds
(:func:`certified_gamma`, generic in the dimension) and the line probes' drift
(:func:`gradient_drift`). Other features' drift sits above it (:mod:`.arc_drift`,
:mod:`.spatial`), as do the coupled bound (:mod:`.coupled`) and the entry point per plan
kind (:mod:`planner.certificate.dispatch`).

Derivation (claim, steps 1-4, orthant bound): docs/theory/certificate.md#theory-finite-sigma
Drift bound: docs/theory/certificate.md#theory-finite-sigma-drift

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)
>>> g = certified_gamma(s.gradients, s.certificate.drift, s.eps, s.sigma, s.norm)
>>> 1.0 <= g / s.gamma < 1.1
True
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import HalfspaceIntersection, QhullError

from planner.core.displacement import norm_values, parse_norm, vertices
from planner.core.interval import Interval
from planner.planar.probes import gradients

__all__ = [
    "Certificate",
    "Drift",
    "gradient_drift",
    "certified_gamma",
    "certified_for_subsets",
    "certify_probes",
    "subset_gamma",
    "with_slack",
    "DRIFT_CELLS",
    "rho_bound",
]

#: Cells the rotation range is cut into for the interval enclosures.
DRIFT_CELLS = 64
# Iterations of the top-down fixed point (it contracts geometrically when it closes).
_MAX_ITERATIONS = 200
# Converged when an iterate changes by less than this (each iterate is a bound: safe).
_RTOL = 1e-10


@dataclass(frozen=True)
class Drift:
    """How far reading gradients move over the sigma-ball, bounded two ways.

    Attributes
    ----------
    components : numpy.ndarray, shape (k, d)
        ``E_kj >= sup_{w in B} |d_j h_k(w) - g_kj|`` per weighted coordinate j.
    norm : numpy.ndarray, shape (k,)
        ``delta_k >= sup_{w in B} ||grad h_k(w) - g_k||_2``.

    Examples
    --------
    No drift leaves Gamma itself; a small drift widens the bound a little; a drift
    as large as the gradients leaves no bound at all:

    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0]])
    >>> def uniform(e):
    ...     return Drift(np.full((4, 3), e), np.full(4, e * math.sqrt(3)))
    >>> [round(certified_gamma(G, uniform(e), 0.5, 10.0, "inf"), 4) for e in (0.0, 0.05, 5.0)]
    [1.0, 1.1765, inf]
    >>> uniform(0.05).subset([True, False, True, False]).components.shape
    (2, 3)

    Planning x and y only (theta known), the drift keeps those columns and their own
    2-norm:

    >>> d = uniform(0.05)
    >>> xy = d.of_dofs([0, 1])
    >>> xy.components.shape, round(float(xy.norm[0]), 4), d.of_dofs([0, 1, 2]) is d
    ((4, 2), 0.0707, True)
    """

    components: np.ndarray
    norm: np.ndarray

    def subset(self, mask) -> Drift:
        """The drift of the probes selected by ``mask``."""
        return Drift(self.components[mask], self.norm[mask])

    def scaled(self, factor) -> Drift:
        """The drift of rows scaled by ``factor`` (per probe, shape (k,)): the rows of
        :func:`planner.core.displacement.per_probe_rows` drift by as much, scaled.

        Examples
        --------
        >>> d = Drift(np.ones((2, 3)), np.ones(2))
        >>> d.scaled(np.array([1.0, 0.5])).norm.tolist(), d.scaled(np.ones(2)) is d
        ([1.0, 0.5], True)
        """
        f = np.asarray(factor, float).ravel()
        if bool((f == 1.0).all()):
            return self
        return Drift(self.components * f[:, None], self.norm * f)

    def of_dofs(self, dofs) -> Drift:
        """The drift of the planned coordinates ``dofs`` only (the others taken as known).

        With every coordinate it is this drift; with fewer, the kept columns and the
        smaller of the whole 2-norm bound and theirs (both bound the kept part).
        """
        dofs = list(dofs)
        if len(dofs) == self.components.shape[1]:
            return self
        comps = self.components[:, dofs]
        # Both bound the kept columns' drift: the whole 2-norm bound and their own.
        return Drift(comps, np.minimum(self.norm, np.sqrt((comps * comps).sum(axis=1))))


@dataclass(frozen=True)
class Certificate:
    """A finite-sigma bound on the pose error, or the reason there is none.

    Attributes
    ----------
    gamma_certified : float
        Bound on ``||w_e - w_t||_m`` for the exact model (``inf`` when it does not close).
    certified : bool
        True when the bound closed below the trivial ``2 sigma``.
    drift : Drift
        Per probe, bounds on how far its weighted gradient moves over the sigma-ball.
    note : str
        One line saying how it closed, or why not.
    held_as : str or None
        How a plan of fewer coordinates (``--dofs``) holds the others:
        ``"unobservable"`` (the bound covers them moving over the ball) or ``"known"``
        (the bound assumes them at their nominal value); None when every coordinate is
        planned (:mod:`planner.certificate.held`).
    held_slack : numpy.ndarray or None
        Per probe, what an unobservable plan adds to eps for the held coordinates
        moving (:func:`planner.certificate.held.held_slack`); None otherwise.

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("rectangle"), 0.5, 0.025, method="exact")
    >>> c = s.certificate  # dispatch.certify(s), computed when the plan is made
    >>> c.certified, round(c.gamma_certified, 4), round(s.gamma, 4)
    (True, 0.0722, 0.0707)
    >>> c.drift.components.shape, np.round(c.drift.norm, 4).tolist()
    ((4, 3), [0.0285, 0.033, 0.033, 0.0285])
    >>> c.note
    'certified: pose error <= 0.0722435 mm ... (1.0217 Gamma, per-probe drift bound)'
    """

    gamma_certified: float
    certified: bool
    drift: Drift
    note: str
    held_as: str | None = None
    held_slack: np.ndarray | None = None


def _slice_size(sigma: float, R: float, theta: Interval, norm: str) -> np.ndarray:
    """Largest translation size in the t-slice of B over each theta cell."""
    # The cell's theta nearest 0 has the largest t-slice (theory-finite-sigma-drift).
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
    """Bounds on how far each probe's weighted gradient moves over the sigma-ball.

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
    Drift
        ``inf`` for a probe whose edge could turn edge-on to the beam inside the ball.

    Examples
    --------
    >>> d = gradient_drift([[0, -50.0]], [[0, 1.0]], [[0, -10.0]], [[0, -1.0]], [0, 0], 10.0, 0.1)
    >>> 0.0 < float(d.norm[0]) < 0.05 and bool((d.components[0] <= d.norm[0] + 1e-15).all())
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
    # The interval cos and sin need |theta| <= pi/2: beyond, no bound.
    if not (edges[-1] < math.pi / 2):
        return Drift(np.full((len(s), 3), np.inf), np.full(len(s), np.inf))
    C, S = theta.cos(), theta.sin()
    D = C * nl + S * ml  # n_theta . l
    # D must exclude 0: an edge turned edge-on breaks step 1's smoothness (inf).
    facing = (D.lo > 0) | (D.hi < 0)
    out = np.full((len(s), 4), np.inf)  # the three components and the 2-norm
    ok = facing.all(axis=1)
    if not ok.any():
        return Drift(out[:, :3], out[:, 3])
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
    # Translation part n_theta / D - n / D0 = (C/D - 1/D0) n + (S/D) m.
    along_n, along_m = C1 / D - 1.0 / nl, S1 / D
    trans2 = along_n.square() + along_m.square()
    nk0, mk0 = n[keep][:, None, :], m[keep][:, None, :]
    tx = along_n * nk0[..., 0] + along_m * mk0[..., 0]
    ty = along_n * nk0[..., 1] + along_m * mk0[..., 1]
    # Rotation part's deviation at t = 0; the slope term over the t-slice is added below.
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
    # Both are T ||beta||_* / |D|: the 2-norm's beta is 1/|D|, the others' hold 1/D^2.
    rot_total = rot + beta * T / absD if norm == "2" else rot + beta * T
    # delta_k: the 2-norm of the translation and weighted rotation deviations.
    bound = (trans2 + (rot_total / R).square()).sqrt()
    out[keep, 0] = tx.abs().hi.max(axis=1)
    out[keep, 1] = ty.abs().hi.max(axis=1)
    out[keep, 2] = (rot_total / R).hi.max(axis=1)
    out[keep, 3] = bound.hi.max(axis=1)
    return Drift(out[:, :3], out[:, 3])


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", u, v)[:, None]


def _diameter_2(sigma: float, norm: str, dim: int) -> float:
    """2-norm diameter of the m-ball of radius sigma in ``dim`` dimensions."""
    # The inf-ball's 2-norm diameter is its diagonal.
    return 2.0 * sigma * (math.sqrt(dim) if norm == "inf" else 1.0)


def certified_gamma(
    G: np.ndarray, drift: Drift, eps: float, sigma: float, norm: str = "2"
) -> float:
    """``gamma_certified`` of the proof: the smaller of its two bounds (both proven).

    Parameters
    ----------
    G : array_like, shape (k, d)
        Weighted gradients at the nominal pose.
    drift : Drift
        :func:`gradient_drift` of the same probes.
    eps, sigma : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    float
        ``inf`` when neither bound closes below the trivial ``2 sigma``.

    Examples
    --------
    >>> import numpy as np
    >>> none = Drift(np.zeros((3, 3)), np.zeros(3))
    >>> round(certified_gamma(np.eye(3), none, eps=0.5, sigma=10.0, norm="inf"), 12)
    1.0
    """
    norm = parse_norm(norm)
    G = np.asarray(G, float)
    if G.ndim != 2 or len(G) == 0:
        return math.inf
    # An unbounded drift (an edge that can turn edge-on) leaves no bound.
    if not (np.isfinite(drift.norm).all() and np.isfinite(drift.components).all()):
        return math.inf
    # Both bounds are proven (docs/theory/certificate.md#theory-finite-sigma): keep the smaller.
    best = min(
        _orthant_bound(G, drift.components, eps, sigma, norm),
        _fixed_point_bound(G, drift.norm, eps, sigma, norm),
    )
    # Not below the ball's m-diameter 2 sigma: no better than the trivial bound.
    return best if best < 2.0 * sigma else math.inf


def rho_bound(G: np.ndarray, drift: Drift, eps: float, sigma: float, norm: str = "2") -> float:
    """A proven bound on ``||w_e - w_t||_2`` (the 2-norm of the two bounds; ``inf`` if none).

    Examples
    --------
    >>> import numpy as np
    >>> none = Drift(np.zeros((3, 3)), np.zeros(3))
    >>> round(rho_bound(np.eye(3), none, eps=0.5, sigma=10.0), 12)  # sqrt(3), S's corner
    1.732050807569
    """
    norm = parse_norm(norm)
    G = np.asarray(G, float)
    if G.ndim != 2 or len(G) == 0:
        return math.inf
    if not (np.isfinite(drift.norm).all() and np.isfinite(drift.components).all()):
        return math.inf
    best = min(
        # Both measured in the 2-norm: the rho the coupled bound starts from.
        _orthant_bound(G, drift.components, eps, sigma, "2"),
        _fixed_point_bound(G, drift.norm, eps, sigma, norm, measure="2"),
    )
    return best if best < _diameter_2(sigma, norm, G.shape[1]) else math.inf


def _orthant_bound(G, E, eps: float, sigma: float, norm: str) -> float:
    """Steps 2-3 with ``|(gbar_k - g_k) . d| <= sum_j E_kj |d_j|``, solved exactly.

    Inside an orthant (signs of d fixed) the right-hand side is linear in d, so the
    set of d it allows is a polytope; the bound is the largest m-norm of a vertex over
    the orthants (half of them, by the symmetry d -> -d), within ``|d_j| <= 2 sigma``.
    """
    k, dim = G.shape
    best = 0.0
    # First sign +1 only: d and -d give the same bound, so half the orthants suffice.
    for tail in itertools.product((1.0, -1.0), repeat=dim - 1):
        sign = np.array((1.0, *tail))
        # |g_k . d| <= 2 eps + E_k . |d| as two rows, d in the orthant, |d_j| <= 2 sigma.
        A = np.vstack([G - E * sign, -G - E * sign, -np.diag(sign), np.diag(sign)])
        b = np.concatenate([np.full(2 * k, 2.0 * eps), np.zeros(dim), np.full(dim, 2.0 * sigma)])
        # A point strictly inside this orthant's polytope, near the origin.
        tiny = 1e-3 * eps / (1.0 + np.abs(A).sum(axis=1).max())
        try:
            v = HalfspaceIntersection(np.hstack([A, -b[:, None]]), sign * tiny).intersections
        except (QhullError, ValueError):
            # Qhull refused the orthant: no bound from this one (the iteration's still holds).
            return math.inf
        best = max(best, float(norm_values(v, norm).max()))
    return best


def _fixed_point_bound(G, delta, eps: float, sigma: float, norm: str, measure=None) -> float:
    """Steps 2-4 with ``|(gbar_k - g_k) . d| <= delta_k ||d||_2``: the top-down iteration.

    The ball is the ``norm`` ball; the bound is in the ``measure`` norm (default ``norm``).
    """
    # Step 4 of docs/theory/certificate.md#theory-finite-sigma: start from B's 2-norm diameter.
    rho = _diameter_2(sigma, norm, G.shape[1])
    for _ in range(_MAX_ITERATIONS):
        v = _vertices(G, eps, delta, rho)
        if v is None:  # P(rho) unbounded: the probes leave a direction free
            return math.inf
        new = float(np.linalg.norm(v, axis=1).max())
        if new >= rho:  # no contraction: the iteration proves nothing below rho
            break
        # Every iterate bounds rho (step 4), so stopping once it settles is sound.
        converged = new > rho * (1.0 - _RTOL)
        rho = new
        if converged:
            break
    # Step 4's end: d lies in P(rho_J), whose vertices bound ||d|| in the measure norm.
    v = _vertices(G, eps, delta, rho)
    out = norm if measure is None else measure
    return float(norm_values(v, out).max()) if v is not None else math.inf


def _vertices(G: np.ndarray, eps: float, delta: np.ndarray, rho: float):
    """Vertices of ``P(rho) = {d : |g_k . d| <= 2 eps + delta_k rho}``."""
    # Scale each row to a common right-hand side 2 eps: the same polytope.
    scale = (2.0 * eps) / (2.0 * eps + delta * rho)
    return vertices(G * scale[:, None], eps)


def certify_probes(
    part, starts, directions, edges, eps: float, sigma: float, norm: str = "2"
) -> float:
    """The per-probe ``gamma_certified`` of probes valid over the sigma-ball (``inf`` if none).

    The coupled bound of :func:`planner.certificate.dispatch.certify` is not tried here:
    this is the cheaper of the two, for callers that certify many probe sets (conveyor
    layouts).

    Parameters
    ----------
    part : Part
    starts, directions : array_like, shape (k, 2)
    edges : array_like of int, shape (k,)
        Target edge of each probe.
    eps, sigma : float
    norm : {"1", "2", "inf"}

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.builtin("star"))
    >>> g = certify_probes(s.part, [p.start for p in s.probes], [p.direction for p in s.probes],
    ...                    [p.edge for p in s.probes], s.eps, s.sigma)
    >>> bool(abs(g - s.gamma_certified) < 1e-12 * g)
    True
    """
    starts = np.asarray(starts, float).reshape(-1, 2)
    directions = np.asarray(directions, float).reshape(-1, 2)
    edges = np.asarray(edges, int).ravel()
    n = part.normals[edges]
    a = part.vertices[edges]
    # Contacts on each edge's line at the nominal pose, for the nominal gradients.
    lam = np.einsum("ij,ij->i", n, a - starts) / np.einsum("ij,ij->i", n, directions)
    G = gradients(part, starts + lam[:, None] * directions, directions, n)
    drift = gradient_drift(starts, directions, a, n, part.centroid, part.radius, sigma, norm)
    return certified_gamma(G, drift, eps, sigma, norm)


def with_slack(G: np.ndarray, drift: Drift, eps: float, slack) -> tuple[np.ndarray, Drift]:
    """Gradients and drift scaled so that the bound at ``eps`` is the bound with each
    probe's eps raised by ``slack`` (``|g . d| <= 2 (eps + s) + E |d|`` divided by
    ``(eps + s) / eps``: the same polytope).

    Examples
    --------
    >>> G = np.array([[1.0, 0], [0, 2.0]])
    >>> Gs, ds = with_slack(G, Drift(np.ones((2, 2)), np.ones(2)), 0.5, [0.0, 0.5])
    >>> Gs.tolist(), ds.norm.tolist()
    ([[1.0, 0.0], [0.0, 1.0]], [1.0, 0.5])
    """
    if slack is None:
        return np.asarray(G, float), drift
    s = np.asarray(slack, float)
    if not s.any():
        return np.asarray(G, float), drift
    f = float(eps) / (float(eps) + s)
    comps = np.asarray(drift.components, float) * f[:, None]
    return np.asarray(G, float) * f[:, None], Drift(comps, np.asarray(drift.norm, float) * f)


def subset_gamma(G, drift: Drift, slack, mask, eps: float, sigma: float, norm: str) -> float:
    """The per-probe bound of the probes ``mask`` selects, each probe's eps raised by its
    ``slack`` (a plan's held coordinates moving, :mod:`planner.certificate.held`; None:
    none).

    Examples
    --------
    >>> none = Drift(np.zeros((3, 3)), np.zeros(3))
    >>> round(subset_gamma(np.eye(3), none, None, [True] * 3, 0.5, 10.0, "inf"), 12)
    1.0
    >>> round(subset_gamma(np.eye(3), none, [0.5, 0, 0], [True] * 3, 0.5, 10.0, "inf"), 12)
    2.0
    """
    mask = np.asarray(mask, bool)
    G, drift = np.asarray(G, float)[mask], drift.subset(mask)
    if slack is not None:
        G, drift = with_slack(G, drift, eps, np.asarray(slack, float)[mask])
    return certified_gamma(G, drift, eps, sigma, norm)


def certified_for_subsets(strategy, used: np.ndarray) -> np.ndarray:
    """``gamma_certified`` of the probes each trial actually read (lost readings drop out).

    Parameters
    ----------
    strategy : Strategy
    used : array_like of bool, shape (B, k)
        Per trial, which of the strategy's probes were read.

    Returns
    -------
    numpy.ndarray, shape (B,)
        ``inf`` where the subset leaves a direction unconstrained or does not certify.
        The full set has the plan's ``gamma_certified``; a strict subset the per-probe
        bound (the coupled one per subset would cost a branch and bound each).

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.builtin("rectangle"))
    >>> full = np.ones((1, s.count), bool)
    >>> bool(certified_for_subsets(s, full)[0] == s.gamma_certified)
    True
    """
    used = np.asarray(used, bool).reshape(-1, strategy.count)
    # Rows scaled to the common eps (each probe's own bound, planner.plans.base); a held
    # coordinate's slack is in reading units, so it scales with its probe's row.
    scale = strategy.eps / strategy.probe_eps
    drift = strategy.certificate.drift.scaled(scale)
    G = strategy.bound_gradients
    slack = strategy.certificate.held_slack
    slack = None if slack is None else np.asarray(slack, float) * scale
    out = np.empty(len(used))
    # One certificate per distinct subset of read probes, not per trial.
    masks, inverse = np.unique(used, axis=0, return_inverse=True)
    for j, mask in enumerate(masks):
        # The full set keeps the plan's bound (coupled included); subsets the per-probe one.
        if mask.all():
            value = strategy.gamma_certified
        else:
            value = subset_gamma(G, drift, slack, mask, strategy.eps, strategy.sigma, strategy.norm)
        out[inverse.ravel() == j] = value
    return out
