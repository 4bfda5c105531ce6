"""Per-cell gradient rows and drift of probes on circular arcs (the coupled certificate).

:mod:`planner.certificate.coupled` cuts the set of possible segment midpoints m into
cells and, per cell, needs each probe's mean gradient along any segment ``[a, b]`` of
poses in the ball with midpoint in the cell and ``||b - a||_2 <= rho``. For a probe on
a circle, :class:`ArcCellProbes` gives a row ``c`` (the weighted gradient at the cell's
center) and a bound ``e`` on how far the gradient can be from it over the region such
segments sweep.

Proof
-----
Work in weighted pose coordinates ``p = (tx, ty, R theta)`` relative to the centroid,
with the notation of :mod:`planner.certificate.arc_drift`: a beam from s along unit l,
``l_perp = J l``, a circle of radius r with center q at the nominal pose,
``w(p) = Rot(theta) q + t - s``, ``P(p) = w . l_perp``. Where ``|P| < r`` the reading
``h(p) = w . l - sqrt(r^2 - P^2)`` is smooth with weighted gradient

    g(p) = (l + tan(alpha) l_perp, (J Rot(theta) q) . (l + tan(alpha) l_perp) / R),
    tan(alpha) = P / sqrt(r^2 - P^2).

1. *Where a segment lies.* A point of a segment with midpoint m and
   ``||b - a||_2 <= rho`` is within ``rho / 2`` of m in the 2-norm, so within
   ``rho / 2`` in every coordinate; it lies in the ball, hence in
   ``[-sigma, sigma]^3`` (for every norm of :mod:`planner.core.displacement`, the ball
   lies in that box). So every such segment lies in the region ``D``: the poses of
   the ball B in ``Q + [-rho/2, rho/2]^3``, for the cell Q of its midpoint.
2. *The mean gradient.* ``h(b) - h(a) = gbar . (b - a)`` with ``gbar`` the mean of g
   along the segment (h is smooth there: step 3 keeps ``|P| < r`` on D), and ``gbar``
   lies in the convex hull of g over the segment, so ``||gbar - c||_2 <= sup_D ||g -
   c||_2`` for any fixed c (the norm is convex).
3. *Enclosure over D.* theta, tx and ty range over intervals; ``P = (Rot(theta) q) .
   l_perp + t . l_perp - s . l_perp`` is enclosed by interval arithmetic
   (:mod:`planner.core.interval`, outward rounded), its translation part also by the
   t-slice of the ball (``|t . l_perp| <= ||t||_2 <= T2(theta)``, as in
   :mod:`planner.certificate.arc_drift`). Where ``|P| < EXTEND r`` over D (else ``e = inf``:
   the beam might miss the circle or meet it where the reading model tangent-continues
   it), ``tan(alpha)`` increases with P, so its values at the ends of the P enclosure
   (widened by a relative 1e-13 for their rounding) enclose it; g's components are
   then enclosed by interval arithmetic, ``g - c`` per component, and ``e`` is the
   outward-rounded 2-norm of the largest absolute values. The rotation range of D is
   cut into pieces (they cover it) and ``e`` is the largest of their bounds.

The bound shrinks with the cell and with rho (interval enclosures of Lipschitz
formulas converge linearly in the width), so a branch and bound on the cells closes
once rho has contracted.

Examples
--------
>>> import numpy as np
>>> arcs = ArcCellProbes([[0, -50.0]], [[0, 1.0]], [[0, 0.0]], [5.0], [0, 0], 10.0)
>>> lo, hi = np.full((2, 3), -0.05), np.full((2, 3), 0.05)
>>> hi[1] = 0.01  # a smaller cell
>>> c, e = arcs.rows_and_drift(lo, hi, rho=0.02, sigma=0.1, norm="2")
>>> c.shape, e.shape
((2, 1, 3), (2, 1))
>>> bool(0.0 < e[1, 0] < e[0, 0] < 0.1)
True
"""

from __future__ import annotations

import math

import numpy as np

from planner.certificate.bound import _slice_size
from planner.core.displacement import parse_norm
from planner.core.interval import Interval
from planner.planar.arc_model import EXTEND

__all__ = ["ArcCellProbes"]

# Relative widening of the monotone tan(alpha) enclosure: covers its float rounding.
_WIDEN = 1e-13
# Pieces the rotation range of each region is cut into.
_THETA_PIECES = 4


def _out(x: np.ndarray, up: bool) -> np.ndarray:
    """``x`` moved two ulps outward (covers one rounding of the operation that made it)."""
    d = np.inf if up else -np.inf
    return np.nextafter(np.nextafter(x, d), d)


class ArcCellProbes:
    """Probes on circles, for per-cell rows of the coupled certificate.

    Parameters
    ----------
    starts, directions : array_like, shape (k, 2)
        Probe starts and unit travel directions, in the part's frame at the nominal pose.
    centers : array_like, shape (k, 2)
        Each target circle's center at the nominal pose.
    radii : array_like, shape (k,)
        The circles' radii.
    centroid : array_like, shape (2,)
        The rotation center (the area centroid).
    radius : float
        The part radius R (rotation weight).

    Examples
    --------
    A beam straight down onto the top of a half disc's arc, and one cell of midpoints
    around the nominal pose:

    >>> from planner.planar.part import Part
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> arc = half_disc.boundary[0]  # radius 10 about the origin; centroid (0, 4.24)
    >>> cells = ArcCellProbes([[0.0, 20.0]], [[0.0, -1.0]], [arc.center], [arc.radius],
    ...                       half_disc.centroid, half_disc.radius)
    >>> lo = np.full((1, 3), -0.05)
    >>> c, e = cells.rows_and_drift(lo, -lo, rho=0.1, sigma=0.5)
    >>> len(cells), c.shape, (np.round(c[0, 0], 4) + 0.0).tolist()
    (1, (1, 1, 3), [0.0, -1.0, 0.0])
    >>> round(float(e[0, 0]), 4)  # the normal turns over the dilated cell
    0.0155
    """

    def __init__(self, starts, directions, centers, radii, centroid, radius: float):
        c = np.asarray(centroid, float)
        s = np.asarray(starts, float).reshape(-1, 2) - c
        ell = np.asarray(directions, float).reshape(-1, 2)
        q = np.asarray(centers, float).reshape(-1, 2) - c
        col = lambda v: np.asarray(v, float)[:, None]  # noqa: E731 - probes along rows
        self.R = float(radius)
        self.r = col(np.asarray(radii, float).ravel())
        self.ell = ell
        self.lp = np.stack([-ell[:, 1], ell[:, 0]], axis=1)
        self.q = q
        self.v = np.stack([-q[:, 1], q[:, 0]], axis=1)  # J q (Rot J q = J Rot q)
        self.s_lp = col(np.einsum("ij,ij->i", s, self.lp))

    def __len__(self) -> int:
        return len(self.r)

    @staticmethod
    def _dots(vec: np.ndarray, axis: np.ndarray):
        # (Rot(theta) vec) . axis = cos (vec . axis) + sin (vec_x axis_y - vec_y axis_x)
        a = vec[:, 0] * axis[:, 0] + vec[:, 1] * axis[:, 1]
        b = vec[:, 0] * axis[:, 1] - vec[:, 1] * axis[:, 0]
        return a[:, None], b[:, None]

    def _center_rows(self, mid: np.ndarray) -> np.ndarray:
        """Weighted gradients at the cells' center poses (floats), shape (k, N, 3)."""
        th = mid[None, :, 2] / self.R
        C, S = np.cos(th), np.sin(th)
        a, b = self._dots(self.q, self.lp)
        P = C * a + S * b + mid[None, :, 0] * self.lp[:, 0:1]
        P = P + mid[None, :, 1] * self.lp[:, 1:2] - self.s_lp
        Pin = np.clip(P, -EXTEND * self.r, EXTEND * self.r)  # e is inf where clipped
        tan = Pin / np.sqrt(self.r * self.r - Pin * Pin)
        gx = self.ell[:, 0:1] + tan * self.lp[:, 0:1]
        gy = self.ell[:, 1:2] + tan * self.lp[:, 1:2]
        va, vb = self._dots(self.v, self.ell)
        wa, wb = self._dots(self.v, self.lp)
        g3 = (C * va + S * vb + tan * (C * wa + S * wb)) / self.R
        return np.stack([gx, gy, g3], axis=-1)

    def rows_and_drift(self, lo, hi, rho: float, sigma: float, norm: str = "2"):
        """Rows at the cells' centers and rigorous bounds on the gradient's distance from them.

        Parameters
        ----------
        lo, hi : array_like, shape (N, 3)
            Cells of midpoints, in weighted coordinates (tx, ty, R theta).
        rho : float
            A proven bound on the segment's 2-norm length.
        sigma : float
            The ball's radius.
        norm : {"1", "2", "inf"}
            The ball's norm.

        Returns
        -------
        c : numpy.ndarray, shape (N, k, 3)
            Each probe's weighted gradient at each cell's center pose.
        e : numpy.ndarray, shape (N, k)
            Bounds on ``||g(p) - c||_2`` over the poses of the ball in the cell dilated by
            ``rho / 2`` (``inf`` where the beam could leave ``|P| < EXTEND r`` there).
        """
        norm = parse_norm(norm)
        lo, hi = np.asarray(lo, float).reshape(-1, 3), np.asarray(hi, float).reshape(-1, 3)
        N, k, R = len(lo), len(self), self.R
        c = np.transpose(self._center_rows(0.5 * (lo + hi)), (1, 0, 2))
        e = np.full((N, k), np.inf)
        if N == 0 or k == 0:
            return c, e
        half = _out(np.asarray(0.5 * float(rho)), True)
        top = float(sigma)
        dlo = np.maximum(_out(lo - half, False), -top)
        dhi = np.minimum(_out(hi + half, True), top)
        if not (np.maximum(-dlo[:, 2], dhi[:, 2]) / R < 1.5).all():
            return c, e  # rotations near a quarter turn: no enclosure (never at usable sigma)
        # The rotation range is cut into pieces (the enclosure's dependency on theta
        # shrinks with their width); the bound is the largest over the pieces.
        n = _THETA_PIECES
        frac = np.linspace(0.0, 1.0, n + 1)
        plo, phi = np.repeat(dlo, n, axis=0), np.repeat(dhi, n, axis=0)
        span = dhi[:, 2] - dlo[:, 2]
        cut = dlo[:, 2:3] + span[:, None] * frac[None]  # (N, n + 1)
        plo[:, 2], phi[:, 2] = cut[:, :-1].ravel(), cut[:, 1:].ravel()
        phi[n - 1 :: n, 2] = dhi[:, 2]  # the last piece ends exactly at the region's end
        cc = np.repeat(c, n, axis=0)
        sup = self._sup(plo, phi, cc, sigma, norm)  # (k, N n)
        e[:] = sup.reshape(k, N, n).max(axis=2).T
        return c, e

    def _sup(self, dlo, dhi, c, sigma: float, norm: str) -> np.ndarray:
        """Step 3: ``sup ||g - c||_2`` over the ball's poses in boxes, (k, M); inf if unsure."""
        R = self.R
        th_lo, th_hi = _out(dlo[None, :, 2] / R, False), _out(dhi[None, :, 2] / R, True)
        theta = Interval(th_lo, th_hi)
        C, S = theta.cos(), theta.sin()
        tx, ty = (
            Interval(dlo[None, :, 0], dhi[None, :, 0]),
            Interval(dlo[None, :, 1], dhi[None, :, 1]),
        )

        def rot(vec, axis) -> Interval:
            a, b = self._dots(vec, axis)
            return C * a + S * b

        # t . l_perp: by the box, and by the ball's t-slice (its 2-ball of radius T2).
        tl = tx * self.lp[:, 0:1] + ty * self.lp[:, 1:2]
        T2 = _slice_size(sigma, R, theta, norm) * (math.sqrt(2.0) if norm == "inf" else 1.0)
        T2 = _out(T2, True)
        tl = Interval(np.maximum(tl.lo, -T2), np.minimum(tl.hi, T2))
        P = rot(self.q, self.lp) + tl - self.s_lp
        pc = EXTEND * self.r * (1.0 - 1e-12)
        inside = np.maximum(np.abs(P.lo), np.abs(P.hi)) < pc
        safe_lo, safe_hi = np.clip(P.lo, -pc, pc), np.clip(P.hi, -pc, pc)
        f_lo = safe_lo / np.sqrt(self.r * self.r - safe_lo * safe_lo)
        f_hi = safe_hi / np.sqrt(self.r * self.r - safe_hi * safe_hi)
        tiny = np.finfo(float).tiny
        tan = Interval(f_lo - _WIDEN * np.abs(f_lo) - tiny, f_hi + _WIDEN * np.abs(f_hi) + tiny)
        # Every operation on Intervals rounds outward, subtracting c included.
        dx = tan * self.lp[:, 0:1] + (Interval.point(self.ell[:, 0:1]) - c[..., 0].T)
        dy = tan * self.lp[:, 1:2] + (Interval.point(self.ell[:, 1:2]) - c[..., 1].T)
        d3 = (rot(self.v, self.ell) + tan * rot(self.v, self.lp)) * (1.0 / R) - c[..., 2].T
        bound = (dx.abs().square() + dy.abs().square() + d3.abs().square()).sqrt()
        return np.where(inside, bound.hi, np.inf)
