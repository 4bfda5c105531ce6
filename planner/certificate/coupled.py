"""The coupled finite-sigma bound: every probe's gradient taken at one common midpoint.

:mod:`planner.certificate.bound` bounds each probe's gradient drift at its own worst point of
the sigma-ball, although the true pose and the estimate share one segment for all
probes. This module couples them: it takes every line probe's gradient at the
segment's midpoint ``m``, with a second-order remainder in the segment's length, and
cuts the set of possible midpoints into cells (a branch and bound over the ball).

The claim
---------
Under the hypotheses of :mod:`planner.certificate.bound` (probes valid over the ball B, both
poses in B explaining the readings within eps), with ``rho`` any proven bound on
``||w_e - w_t||_2`` (the diameter of B will do), ``||w_e - w_t||_m <= coupled_gamma``.

Proof
-----
1. *Exact form of a line reading.* Relative to the centroid, a beam from s along unit l
   meets the line ``{p : n . (p - a) = 0}`` of the part moved by (t, theta) at
   ``h(t, theta) = f(theta) + u(theta) . t`` with ``D = n_theta . l``,
   ``u = n_theta / D`` and ``f = (n . a - n_theta . s) / D``: affine in t. Validity
   keeps D away from 0 on the theta range of B (checked below by interval arithmetic).
2. *Midpoint identity.* For poses (t1, th1), (t2, th2) with midpoint (tm, thm),
   ``dt = t2 - t1``, ``dth = th2 - th1``, exactly
   ``h2 - h1 = [F(th2) - F(th1)] + ubar . dt`` with ``F = f + u . tm`` and
   ``ubar = (u(th1) + u(th2)) / 2`` (expand ``u2 . t2 - u1 . t1``).
3. *Taylor at the midpoint.* ``F(thm + dth/2) - F(thm - dth/2) = F'(thm) dth + dth^3/24
   F'''(xi)`` and ``ubar = u(thm) + dth^2/8 u''(xi')`` (Lagrange remainders, xi, xi'
   in the segment's theta range, per component). With ``g(m) = (u(thm), F'(thm)/R)``
   the weighted gradient at the midpoint and ``d = (dt, R dth)``,
   ``|g(m) . d| <= 2 eps + |dth|^3/24 sup|F'''| + dth^2/8 sum_j sup|u''_j| |dt_j|``.
   With ``|d_3| <= rho_3 = min(rho, 2 sigma)`` this is at most ``2 eps + e_r . |d|``,
   ``e_r = rho_3^2 / (8 R^2) (sup|u''_x|, sup|u''_y|, sup|F'''| / (3 R))``.
4. *Closed forms.* With ``m = J n``, ``D' = m_theta . l`` and the constant vector
   ``kappa = (n . l) m - (m . l) n``: ``u' = kappa / D^2``, ``u'' = -2 kappa D' / D^3``,
   ``F' = (-(n . a) D' + kappa . (tm - s)) / D^2``,
   ``F'' = ((n . a)(D^2 + 2 D'^2) - 2 kappa . (tm - s) D') / D^3`` and
   ``F''' = (-(n . a) D' (5 D^2 + 6 D'^2) + 2 kappa . (tm - s)(D^2 + 3 D'^2)) / D^4``
   (a ratio of two sinusoids has derivative constant / D^2).
5. *Cells of midpoints.* The midpoint lies in B (convex). Cut the box ``[-sigma, sigma]^3``
   of weighted coordinates into cells, keep those meeting B. Over a cell Q (center q,
   half-widths h), by the mean value theorem ``g(m) in g(q) +- E_Q`` with
   ``E_Q = |dg/dth| h_th + |dg/dt| h_t`` enclosed over Q by interval arithmetic
   (:mod:`planner.core.interval`, outward rounded; g(q) itself enclosed the same way).
   Arc probes get their own per-cell rows (:class:`planner.certificate.arc_cells.ArcCellProbes`):
   the gradient at the cell's center, and the bound on how far the gradient moves over
   the cell dilated by ``rho / 2`` (where every segment with midpoint in the cell
   lies), which bounds their mean gradient; where the whole-ball drift from the
   nominal gradient is smaller, that row and drift are used instead (both hold). Rows
   given as ``fixed_rows`` keep a whole-ball drift, for every cell.
6. *A polytope per cell.* So for pairs whose midpoint lies in Q,
   ``|c_k . d| <= 2 eps + delta_k rho`` with ``c_k`` the center and
   ``delta_k = ||E_Qk + e_rk||_2``: d lies in that polytope, whose vertices (every
   triple of planes, kept when feasible within a relative 1e-9, which only adds points)
   bound ``||d||``. The largest over the cells is a bound (every midpoint lies in some
   cell); in 2-norm it is a new rho, and the pass repeats. Cells whose bound stands
   above the rest are split in eight (a branch and bound) within a budget; a child
   keeps the smaller of its bound and its parent's (both hold for its midpoints).
7. *The ball given the midpoint.* Both ``m +- d/2`` lie in B. In the 2-norm,
   ``|m|^2 +- m . d + |d|^2/4 <= sigma^2`` gives ``||d||_2 <= 2 sqrt(sigma^2 - |m|^2)``
   and ``|q . d| <= sigma^2 - |m|^2 + |q - m|_2 rho``; for the polytope balls, every
   facet normal tau gives ``|tau . d| <= 2 (sigma - |tau . m|)``, with the least
   ``|m|`` or ``|tau . m|`` over the cell. These rows join the cell's polytope
   (:mod:`planner.certificate.polytope`).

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
# Initial cells per axis, split factor is 2 per axis; how much above the best cell
# center's Gamma a cell may stand before it is split.
_START = 4
_SPLIT_ABOVE = 0.005
# Cells whose bound is within this fraction of Gamma are not split further.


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
        kappa = self.nl * m - self.ml * n
        self.kx, self.ky = col(kappa[:, 0]), col(kappa[:, 1])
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
        g3 = (kq - Dp * self.na) / D.square() * (1.0 / self.R)
        return gx, gy, g3

    def cell_radius(self, theta: Interval, tx: Interval, ty: Interval, hth, hx, hy):
        """Step 5: bounds on how far the gradient moves over cells, shape (k, N, 3)."""
        C, S, D, Dp = self._trig(theta)
        D2 = D.square()
        kq = tx * self.kx + ty * self.ky - self.ks
        d3 = (self.na * (D2 + 2.0 * Dp.square()) - 2.0 * kq * Dp) / (D2 * D) * (1.0 / self.R)
        ex = (Interval.point(np.abs(self.kx)) / D2 * hth).hi
        ey = (Interval.point(np.abs(self.ky)) / D2 * hth).hi
        lin = Interval.point(np.abs(self.kx)) * hx + Interval.point(np.abs(self.ky)) * hy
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
            th = Interval(_widen(lo[None, :, 2] / R, False), _widen(hi[None, :, 2] / R, True))
            tx, ty = (
                Interval(lo[None, :, 0], hi[None, :, 0]),
                Interval(lo[None, :, 1], hi[None, :, 1]),
            )
            rho3 = min(rho, 2.0 * sigma)
            half = rho3 / (2.0 * R) * (1.0 + 1e-15)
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
                w = 0.5 * (hi[ok] - lo[ok]) * (1.0 + 1e-15)
                thc = mid[None, :, 2] / R
                center = L.gradient(
                    Interval(_widen(thc, False), _widen(thc, True)),
                    Interval.point(mid[None, :, 0]),
                    Interval.point(mid[None, :, 1]),
                )
                cen = np.stack([0.5 * (g.lo + g.hi) for g in center], axis=-1)
                rad = np.stack([0.5 * (g.hi - g.lo) for g in center], axis=-1)
                hth = _widen(w[None, :, 2] / R, True)
                rad = rad + L.cell_radius(tho, txo, tyo, hth, w[None, :, 0], w[None, :, 1])
                rem = L.remainder(exto, txo, tyo) * (rho3 * rho3 / (8.0 * R * R) * (1.0 + 1e-14))
                c[:, ok] = cen
                e[:, ok] = rad + rem
            rows.append(np.transpose(c, (1, 0, 2)))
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
        ball, cap = _ball_rows(lo[good], hi[good], sigma, rho, self.norm)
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
    """The coupled bound of the module's proof, and its 2-norm companion.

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
    if k < 3 or k > 40:
        return math.inf, math.inf
    diameter = 2.0 * sigma * (math.sqrt(3.0) if norm == "inf" else 1.0)
    rho = diameter if rho is None or not math.isfinite(rho) else min(float(rho), diameter)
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
        split = bm > max(level * (1.0 + _SPLIT_ABOVE), enough)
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
    rho = rho_bound(G[idx], drift.subset(idx), s.eps, sig, s.norm)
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
        s.eps,
        sig,
        s.norm,
        rho,
        until=until,
        enough=enough,
        arcs=arcs,
        arc_ball=(G[other].reshape(-1, 3), drift.norm[other]),
    )
    return g
