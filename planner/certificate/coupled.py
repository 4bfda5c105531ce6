"""The coupled finite-sigma bound: every probe's gradient taken at one common midpoint.

The per-probe bound (:mod:`planner.certificate.bound`) takes each probe's drift at its
own worst point of the ball, although both poses share one segment. Here every line
probe's gradient is taken at the segment's midpoint with a second-order remainder, over
cells of midpoints refined by a branch and bound, and the ball itself bounds d given the
midpoint; arc probes join with per-cell rows (:mod:`planner.certificate.arc_cells`).

Derivation (claim, proof steps 1-7): docs/theory/certificate.md#theory-coupled

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"))
>>> g = coupled_gamma_of(s)
>>> bool(s.gamma <= g <= s.gamma_certified * (1 + 1e-9))
True
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from planner.certificate.arc_cells import ArcCellProbes
from planner.certificate.arc_drift import _feature, probe_drift
from planner.certificate.bound import rho_bound
from planner.certificate.polytope import _ball_rows, _bounds_with, _widen
from planner.core.displacement import norm_values, parse_norm
from planner.core.interval import Interval

__all__ = ["LineProbes", "coupled_gamma", "coupled_gamma_of", "COUPLED_CELLS"]

#: Most cells the branch and bound may evaluate (its time budget, deterministic).
COUPLED_CELLS = 8000
# Initial cells per axis (a split halves every axis).
_START = 4
# A cell is split while its bound stands more than this fraction above Gamma at the worst
# cells' centres (a search heuristic, never in the bound; see theory-coupled).
_SPLIT_ABOVE = 0.005


class LineProbes:
    """The nominal-frame scalars of line probes, relative to the centroid.

    Parameters
    ----------
    starts, directions, points, normals : array_like, shape (k, 2)
        Probe starts, unit directions, a point of each target line and its outward unit
        normal, in the part's frame at the nominal pose.
    centroid : array_like, shape (2,)
    radius : float
        The rotation weight R.

    Examples
    --------
    At the nominal pose (point intervals at 0) the enclosed gradient is the plan's:

    >>> from planner import Part, plan
    >>> from planner.core.interval import Interval
    >>> s = plan(Part.resolve("rectangle"), 0.5, 0.025, method="exact")
    >>> edges = [p.edge for p in s.probes]
    >>> lines = LineProbes([p.start for p in s.probes], [p.direction for p in s.probes],
    ...                    s.part.vertices[edges], s.part.normals[edges],
    ...                    s.part.centroid, s.part.radius)
    >>> zero = Interval.point(np.zeros(1))
    >>> gx, gy, g3 = lines.gradient(zero, zero, zero)
    >>> G = np.column_stack([gx.hi[:, 0], gy.hi[:, 0], g3.hi[:, 0]])
    >>> len(lines), bool(np.allclose(G, s.gradients, atol=1e-12))
    (4, True)
    >>> lines.facing(Interval(np.array([-0.02]), np.array([0.02]))).tolist()
    [True]
    """

    def __init__(self, starts, directions, points, normals, centroid, radius: float):
        c = np.asarray(centroid, float)
        s = np.asarray(starts, float).reshape(-1, 2) - c
        ell = np.asarray(directions, float).reshape(-1, 2)
        a = np.asarray(points, float).reshape(-1, 2) - c
        n = np.asarray(normals, float).reshape(-1, 2)
        m = np.stack([-n[:, 1], n[:, 0]], axis=1)
        col = lambda v: v[:, None]  # noqa: E731 - probes along rows, cells along columns
        self.R = float(radius)
        self.n, self.m = n, m
        self.nl = col(np.einsum("ij,ij->i", n, ell))
        self.ml = col(np.einsum("ij,ij->i", m, ell))
        self.na = col(np.einsum("ij,ij->i", n, a))
        # Step 4's constant kappa = (n . l) m - (m . l) n (theory-coupled).
        kappa = self.nl * m - self.ml * n
        self.kx, self.ky = col(kappa[:, 0]), col(kappa[:, 1])
        # kappa . s, so that kappa . (tm - s) is affine in the cell's translation tm.
        self.ks = col(np.einsum("ij,ij->i", kappa, s))

    def __len__(self) -> int:
        return len(self.n)

    def _trig(self, theta: Interval):
        C, S = theta.cos(), theta.sin()
        D = C * self.nl + S * self.ml
        Dp = C * self.ml - S * self.nl  # D' = m_theta . l
        return C, S, D, Dp

    def gradient(self, theta: Interval, tx: Interval, ty: Interval):
        """Enclosures of the weighted gradient (three Intervals, shape (k, N))."""
        C, S, D, Dp = self._trig(theta)
        n, m = self.n, self.m
        gx = (C * n[:, 0:1] + S * m[:, 0:1]) / D
        gy = (C * n[:, 1:2] + S * m[:, 1:2]) / D
        kq = tx * self.kx + ty * self.ky - self.ks
        # F'(thm) / R of step 4: (kappa . (tm - s) - (n . a) D') / D^2.
        g3 = (kq - Dp * self.na) / D.square() * (1.0 / self.R)
        return gx, gy, g3

    def cell_radius(self, theta: Interval, tx: Interval, ty: Interval, hth, hx, hy):
        """Step 5: bounds on how far the gradient moves over cells, shape (k, N, 3)."""
        C, S, D, Dp = self._trig(theta)
        D2 = D.square()
        kq = tx * self.kx + ty * self.ky - self.ks
        # d g3 / d theta = F'' / R (step 4).
        d3 = (self.na * (D2 + 2.0 * Dp.square()) - 2.0 * kq * Dp) / (D2 * D) * (1.0 / self.R)
        # |d u / d theta| = |kappa| / D^2 per coordinate, times the cell's half-width.
        ex = (Interval.point(np.abs(self.kx)) / D2 * hth).hi
        ey = (Interval.point(np.abs(self.ky)) / D2 * hth).hi
        lin = Interval.point(np.abs(self.kx)) * hx + Interval.point(np.abs(self.ky)) * hy
        # The rotation entry moves with theta (F'') and with tm (kappa / D^2).
        e3 = (d3.abs() * hth + lin / D2 * (1.0 / self.R)).hi
        return np.stack([ex, ey, e3], axis=-1)

    def remainder(self, theta: Interval, tx: Interval, ty: Interval) -> np.ndarray:
        """Step 3's ``(sup|u''_x|, sup|u''_y|, sup|F'''| / (3 R))``, shape (k, N, 3)."""
        C, S, D, Dp = self._trig(theta)
        D2, Dp2 = D.square(), Dp.square()
        D3 = D2 * D
        kq = tx * self.kx + ty * self.ky - self.ks
        ux = (Interval.point(2.0 * np.abs(self.kx)) * Dp.abs() / D3.abs()).hi
        uy = (Interval.point(2.0 * np.abs(self.ky)) * Dp.abs() / D3.abs()).hi
        # F''' of step 4; / (3 R) makes it the third entry of e_r (step 3).
        f3 = (-1.0 * self.na) * Dp * (5.0 * D2 + 6.0 * Dp2) + 2.0 * kq * (D2 + 3.0 * Dp2)
        f3 = (f3.abs() / D2.square()).hi / (3.0 * self.R)
        return np.stack([ux, uy, f3], axis=-1)

    def facing(self, theta: Interval) -> np.ndarray:
        """True per cell where no probe's edge can turn edge-on (D excludes 0)."""
        _, _, D, _ = self._trig(theta)
        return ((D.lo > 0) | (D.hi < 0)).all(axis=0)


def _in_ball(lo: np.ndarray, hi: np.ndarray, sigma: float, norm: str) -> np.ndarray:
    """Cells (boxes) that meet the m-ball: their point nearest the origin lies in it."""
    near = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return norm_values(near, norm) <= sigma


def _grid(sigma: float, per_axis: int) -> tuple[np.ndarray, np.ndarray]:
    edges = np.linspace(-sigma, sigma, per_axis + 1)
    idx = np.array(list(itertools.product(range(per_axis), repeat=3)))
    return edges[idx], edges[idx + 1]


def _split(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mid = 0.5 * (lo + hi)
    pick = np.array(list(itertools.product((0, 1), repeat=3)), bool)  # (8, 3)
    new_lo = np.where(pick[None], mid[:, None], lo[:, None]).reshape(-1, 3)
    new_hi = np.where(pick[None], hi[:, None], mid[:, None]).reshape(-1, 3)
    return new_lo, new_hi


class _Problem:
    """The rows of one certificate: line probes by cells, other rows fixed."""

    def __init__(self, lines, fixed_rows, fixed_drift, eps, sigma, norm, arcs=None, arc_ball=None):
        self.lines, self.eps, self.sigma, self.norm = lines, eps, sigma, norm
        self.arcs = arcs if arcs is not None and len(arcs) else None
        # The arcs' nominal rows and whole-ball drift, (j, 3) and (j,), if known.
        self.arc_ball = None
        if self.arcs is not None and arc_ball is not None:
            self.arc_ball = tuple(np.asarray(v, float) for v in arc_ball)
        self.fixed = np.asarray(fixed_rows, float).reshape(-1, 3)
        self.fixed_drift = np.asarray(fixed_drift, float).ravel()

    def evaluate(self, lo, hi, rho: float, chunk: int, centers: bool = False):
        """Per cell: its m-norm and 2-norm bounds; with ``centers``, Gamma at its center."""
        out = [np.empty(len(lo)) for _ in range(2)]
        for start in range(0, len(lo), chunk):
            sl = slice(start, start + chunk)
            for arr, val in zip(out, self._evaluate(lo[sl], hi[sl], rho, centers), strict=True):
                arr[sl] = val
        return out

    def _evaluate(self, lo, hi, rho: float, centers: bool):
        L, R, sigma, eps = self.lines, self.lines.R, self.sigma, self.eps
        N = len(lo)
        rows, drift = [], []
        facing = np.ones(N, bool)
        if len(L):
            # theta = (R theta) / R, widened outward: the division rounds.
            th = Interval(_widen(lo[None, :, 2] / R, False), _widen(hi[None, :, 2] / R, True))
            tx, ty = (
                Interval(lo[None, :, 0], hi[None, :, 0]),
                Interval(lo[None, :, 1], hi[None, :, 1]),
            )
            # Step 3: |d_3| <= rho_3 = min(rho, 2 sigma) (the ball's theta extent).
            rho3 = min(rho, 2.0 * sigma)
            # Step 3: the segment's theta lies within the midpoint's +- rho_3 / (2 R).
            half = rho3 / (2.0 * R) * (1.0 + 1e-15)
            # Capped at the ball's own theta range, |theta| <= sigma / R.
            top = _widen(np.full(N, sigma / R), True)[None]
            ext = Interval(np.maximum(th.lo - half, -top), np.minimum(th.hi + half, top))
            facing = L.facing(th) & L.facing(ext)
            # Cells where an edge could turn edge-on get no bound (they are split).
            ok = np.flatnonzero(facing)
            c = np.zeros((len(L), N, 3))
            e = np.full((len(L), N, 3), np.inf)
            if len(ok):
                pick = lambda v: Interval(v.lo[:, ok], v.hi[:, ok])  # noqa: E731
                tho, txo, tyo, exto = pick(th), pick(tx), pick(ty), pick(ext)
                mid = 0.5 * (lo[ok] + hi[ok])
                # Half-widths rounded up (they scale the bound of step 5).
                w = 0.5 * (hi[ok] - lo[ok]) * (1.0 + 1e-15)
                thc = mid[None, :, 2] / R
                # Step 5: g(q) enclosed like the rest; its centre is the row, its radius joins E_Q.
                center = L.gradient(
                    Interval(_widen(thc, False), _widen(thc, True)),
                    Interval.point(mid[None, :, 0]),
                    Interval.point(mid[None, :, 1]),
                )
                cen = np.stack([0.5 * (g.lo + g.hi) for g in center], axis=-1)
                rad = np.stack([0.5 * (g.hi - g.lo) for g in center], axis=-1)
                hth = _widen(w[None, :, 2] / R, True)
                rad = rad + L.cell_radius(tho, txo, tyo, hth, w[None, :, 0], w[None, :, 1])
                # Step 3's e_r, its sups over the segment's theta range (ext), factor rounded up.
                rem = L.remainder(exto, txo, tyo) * (rho3 * rho3 / (8.0 * R * R) * (1.0 + 1e-14))
                c[:, ok] = cen
                e[:, ok] = rad + rem
            rows.append(np.transpose(c, (1, 0, 2)))
            # Step 6: delta_k = ||E_Q + e_r||_2, rounded up.
            delta = np.sqrt((e * e).sum(axis=-1)) * (1.0 + 1e-15)
            drift.append(delta.T)
        if self.arcs is not None:  # a second family of per-cell rows
            c, e = self.arcs.rows_and_drift(lo, hi, rho, sigma, self.norm)
            if self.arc_ball is not None:  # either bound holds: keep the smaller per cell
                g0, d0 = self.arc_ball
                worse = d0[None] < e
                c = np.where(worse[..., None], g0[None], c)
                e = np.where(worse, d0[None], e)
            rows.append(c)
            drift.append(e)
        if len(self.fixed):
            rows.append(np.broadcast_to(self.fixed[None], (N, *self.fixed.shape)))
            drift.append(np.broadcast_to(self.fixed_drift[None], (N, len(self.fixed))))
        A = np.concatenate(rows, axis=1)
        delta = np.concatenate(drift, axis=1)
        bm, b2 = np.full(N, np.inf), np.full(N, np.inf)
        good = facing & np.isfinite(delta).all(axis=1)
        if not good.any():
            return bm, b2
        if centers:  # at the cell's center point, no drift: where splitting leads
            mid = 0.5 * (lo[good] + hi[good])
            ball, cap = _ball_rows(mid, mid, sigma, 0.0, self.norm)
            at = _bounds_with(A[good], ball, 0.5 * sigma, eps, self.norm)[0]
            at = at if cap is None else np.minimum(at, cap)
            # Only centers inside the ball are midpoints.
            bm[good] = np.where(norm_values(mid, self.norm) <= sigma, at, 0.0)
            return bm, bm
        # Step 7: the ball given the midpoint (rows, and for the 2-ball a cap on |d|_2).
        ball, cap = _ball_rows(lo[good], hi[good], sigma, rho, self.norm)
        # Step 6's polytope with the common right-hand side 2 eps (as bound._vertices).
        scale = (2.0 * eps) / (2.0 * eps + delta[good] * rho)
        bm[good], b2[good] = _bounds_with(A[good] * scale[..., None], ball, rho, eps, self.norm)
        if cap is not None:  # the 2-ball: also |d|_2 <= cap
            b2[good] = np.minimum(b2[good], cap)
            bm[good] = np.minimum(bm[good], cap)
        return bm, b2


def coupled_gamma(
    lines: LineProbes,
    eps: float,
    sigma: float,
    norm: str = "2",
    rho: float | None = None,
    fixed_rows=None,
    fixed_drift=None,
    budget: int | None = None,
    until: float | None = None,
    enough: float = 0.0,
    arcs=None,
    arc_ball=None,
) -> tuple[float, float]:
    """The coupled bound (docs/theory/certificate.md#theory-coupled) and its 2-norm companion.

    Parameters
    ----------
    lines : LineProbes
        The line probes (their gradients are taken per cell of midpoints).
    eps, sigma : float
    norm : {"1", "2", "inf"}
    rho : float, optional
        A proven bound on ``||w_e - w_t||_2`` (default: the 2-norm diameter of the ball).
    fixed_rows, fixed_drift : array_like, shape (j, 3) and (j,), optional
        Other probes (arcs): nominal weighted gradients and 2-norm drift over the ball.
    budget : int, optional
        Most cells evaluated (default :data:`COUPLED_CELLS`).
    until : float, optional
        Stop splitting once the bound is below this (it only decreases as cells split).
    enough : float
        Cells whose bound is at most this are not split (good enough for the caller).
    arcs : ArcCellProbes, optional
        Arc probes, with rows and drift per cell (:mod:`planner.certificate.arc_cells`).
    arc_ball : (array_like, array_like), optional
        The arcs' nominal weighted gradients (j, 3) and 2-norm drift over the ball (j,):
        per cell and arc, the row with the smaller drift is used (both are proven).

    Returns
    -------
    (float, float)
        Bounds on ``||w_e - w_t||_m`` and ``||w_e - w_t||_2`` (``inf`` when none).

    Examples
    --------
    The rectangle's four probes (Gamma 0.0707 mm): the default budget refines the cells
    down to 1.004 Gamma; 64 cells leave a looser bound, still a proven one:

    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("rectangle"), 0.5, 0.025, method="exact")
    >>> edges = [p.edge for p in s.probes]
    >>> lines = LineProbes([p.start for p in s.probes], [p.direction for p in s.probes],
    ...                    s.part.vertices[edges], s.part.normals[edges],
    ...                    s.part.centroid, s.part.radius)
    >>> [round(b, 4) for b in coupled_gamma(lines, s.eps, s.sigma, s.norm)]
    [0.071, 0.071]
    >>> round(coupled_gamma(lines, s.eps, s.sigma, s.norm, budget=64)[0], 4)
    0.0857
    >>> coupled_gamma(lines, s.eps, s.sigma, s.norm, fixed_rows=np.zeros((40, 3)),
    ...               fixed_drift=np.zeros(40))  # more than 40 probes: not attempted
    (inf, inf)
    """
    norm = parse_norm(norm)
    budget = COUPLED_CELLS if budget is None else int(budget)
    fixed_rows = np.zeros((0, 3)) if fixed_rows is None else fixed_rows
    fixed_drift = np.zeros(0) if fixed_drift is None else fixed_drift
    problem = _Problem(
        lines, fixed_rows, fixed_drift, float(eps), float(sigma), norm, arcs, arc_ball
    )
    k = len(lines) + len(problem.fixed) + (0 if problem.arcs is None else len(problem.arcs))
    # Under 3 rows nothing is bounded in 3-D; over 40, step 6's triples cost too much.
    if k < 3 or k > 40:
        return math.inf, math.inf
    # B's 2-norm diameter (the inf-ball's is its diagonal): rho may start there.
    diameter = 2.0 * sigma * (math.sqrt(3.0) if norm == "inf" else 1.0)
    rho = diameter if rho is None or not math.isfinite(rho) else min(float(rho), diameter)
    # Cells per batch: bounds the memory of step 6's vertex enumeration.
    chunk = max(1, 2_000_000 // (4 * math.comb(k + 4, 3) * (k + 4)))
    lo, hi = _grid(sigma, _START)
    keep = _in_ball(lo, hi, sigma, norm)
    lo, hi = lo[keep], hi[keep]
    parent_m, parent_2 = np.full(len(lo), np.inf), np.full(len(lo), np.inf)
    done_m, done_2 = [0.0], [0.0]
    level = 0.0
    used = 0
    while len(lo):
        bm, b2 = problem.evaluate(lo, hi, rho, chunk)
        # A child's bound is also its parent's (both hold): keep the smaller.
        bm, b2 = np.minimum(bm, parent_m), np.minimum(b2, parent_2)
        used += len(lo)
        # Gamma at the centers of the worst cells: what splitting can reach (a heuristic
        # for where to stop; it does not enter the bound).
        top = np.argsort(-bm, kind="stable")[: max(8, len(bm) // 8)]
        gc = problem.evaluate(lo[top], hi[top], rho, chunk, centers=True)[0]
        level = max(level, float(gc[np.isfinite(gc)].max(initial=0.0)))
        # Split only cells above what splitting could reach, and above the caller's need.
        split = bm > max(level * (1.0 + _SPLIT_ABOVE), enough)
        # Each split evaluates 8 children.
        room = (budget - used) // 8
        if until is not None and (max(max(done_m), float(bm.max())) < until or level >= until):
            split[:] = False  # below ``until`` already, or never (a center reaches it)
        elif split.sum() > room:  # split the worst cells the budget allows
            order = np.argsort(-bm, kind="stable")
            split[:] = False
            split[order[: max(room, 0)]] = True
        done_m.append(float(bm[~split].max(initial=0.0)))
        done_2.append(float(b2[~split].max(initial=0.0)))
        # Every midpoint lies in a finished cell or in one about to be split.
        rho = min(rho, max(max(done_2), float(b2[split].max(initial=0.0))))
        lo, hi = _split(lo[split], hi[split])
        parent_m, parent_2 = np.repeat(bm[split], 8), np.repeat(b2[split], 8)
        keep = _in_ball(lo, hi, sigma, norm)
        lo, hi, parent_m, parent_2 = lo[keep], hi[keep], parent_m[keep], parent_2[keep]
    # Both bound ||d||_2: the finished cells' largest and the running rho.
    return max(done_m), min(max(done_2), rho)


def coupled_gamma_of(
    strategy,
    sigma: float | None = None,
    drift=None,
    mask=None,
    until: float | None = None,
    enough: float = 0.0,
) -> float:
    """The coupled bound of a planar plan's probes (all of them, or those in ``mask``).

    Parameters
    ----------
    strategy : Strategy
        A planar plan of the three pose coordinates (``inf`` for plans of fewer).
    sigma : float, optional
        The ball (default: the plan's).
    drift : Drift, optional
        The drift of the plan's probes at that sigma (it bounds the arcs' rows).
    mask : array_like of bool, optional
        The probes to certify.
    until, enough : float, optional
        Passed to :func:`coupled_gamma`.

    Returns
    -------
    float
        The bound on ``||w_e - w_t||_m``; ``inf`` when the probes do not bound every
        direction, a drift is unbounded, or the plan drops a coordinate.

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("rectangle"), 0.5, 0.025, method="exact")
    >>> round(coupled_gamma_of(s, until=1.05 * s.gamma), 4), round(s.gamma, 4)  # stop early
    (0.0718, 0.0707)
    >>> round(coupled_gamma_of(s, mask=[True, True, True, False], enough=1.0), 3)  # one lost
    0.174
    >>> round(coupled_gamma_of(s, sigma=0.01), 6)  # no better than the ball's diameter
    0.02
    """
    s = strategy
    # The cells are 3-D: plans of fewer coordinates are not covered.
    if tuple(getattr(s, "dofs", (0, 1, 2))) != (0, 1, 2):
        return math.inf
    sig = s.sigma if sigma is None else float(sigma)
    probes = list(s.probes)
    G = s.gradients
    if drift is None:
        drift = probe_drift(s.part, probes, sig, s.norm)
    idx = np.arange(len(probes)) if mask is None else np.flatnonzero(np.asarray(mask, bool))
    if not np.isfinite(drift.norm[idx]).all():
        return math.inf
    # Probes with their own reading bounds (fitted curves, planner.planar.fit_error):
    # the cells take one bound for all, so the largest (a sound, looser bound).
    eps = float(np.max(s.probe_eps[idx])) if hasattr(s, "probe_eps") else s.eps
    # Start from the per-probe rho (proven, and tighter than B's diameter).
    rho = rho_bound(G[idx], drift.subset(idx), eps, sig, s.norm)
    line = [i for i in idx if _feature(s.part, probes[i]).kind == "line"]
    other = [i for i in idx if _feature(s.part, probes[i]).kind == "arc"]
    if len(line) + len(other) < len(idx):
        return math.inf  # a feature kind with no per-cell rule
    feats = [_feature(s.part, probes[i]) for i in other]
    arcs = ArcCellProbes(
        np.array([probes[i].start for i in other]).reshape(-1, 2),
        np.array([probes[i].direction for i in other]).reshape(-1, 2),
        np.array([f.center for f in feats]).reshape(-1, 2),
        np.array([f.radius for f in feats]),
        s.part.centroid,
        s.part.radius,
    )
    lines = LineProbes(
        np.array([probes[i].start for i in line]).reshape(-1, 2),
        np.array([probes[i].direction for i in line]).reshape(-1, 2),
        s.part.vertices[[probes[i].edge for i in line]].reshape(-1, 2),
        s.part.normals[[probes[i].edge for i in line]].reshape(-1, 2),
        s.part.centroid,
        s.part.radius,
    )
    g, _ = coupled_gamma(
        lines,
        eps,
        sig,
        s.norm,
        rho,
        until=until,
        enough=enough,
        arcs=arcs,
        arc_ball=(G[other].reshape(-1, 3), drift.norm[other]),
    )
    return g
