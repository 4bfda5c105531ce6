"""Vectorized interval arithmetic: rigorous enclosures of small explicit formulas.

The finite-sigma certificate (:mod:`planner.certificate.bound`) needs the supremum of how
far reading gradients move over a ball of poses. The gradients are explicit rational
functions of ``cos theta`` and ``sin theta``; evaluated on intervals of theta, these
operations give an enclosure of every value the formula takes there. Splitting the
theta range into many small cells keeps the enclosures tight (the overestimate of
interval arithmetic shrinks with the cell width).

Floating-point rounding is covered by widening every result outward by a few ulps
(:func:`numpy.nextafter`), so enclosures stay rigorous in floating point.

Examples
--------
>>> x = Interval(np.array([1.0]), np.array([2.0]))
>>> y = (x * x - x).hi  # x^2 - x on [1, 2] lies in [-1, 3] (dependency widens it)
>>> float(y[0]) >= 3.0
True
>>> float(Interval.point([0.5]).cos().lo[0]) <= math.cos(0.5)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Interval"]


def _down(x: np.ndarray) -> np.ndarray:
    return np.nextafter(np.nextafter(x, -np.inf), -np.inf)


def _up(x: np.ndarray) -> np.ndarray:
    return np.nextafter(np.nextafter(x, np.inf), np.inf)


@dataclass(frozen=True)
class Interval:
    """Arrays of closed intervals ``[lo, hi]`` (elementwise, broadcasting like numpy).

    Parameters
    ----------
    lo, hi : numpy.ndarray
        Lower and upper ends, ``lo <= hi``.

    Notes
    -----
    Every operation returns an enclosure: each value the formula takes for points in
    the operands lies in the result. Results are widened outward by two ulps, so the
    enclosure survives floating-point rounding; the price is a few ulps of width even
    on exact inputs. Repeated operands are treated as independent (``x * x`` is wider
    than ``x.square()``), the usual dependency effect of interval arithmetic.

    Examples
    --------
    >>> x = Interval(np.array([-1.0, 1.0]), np.array([2.0, 2.0]))
    >>> sq, prod = x.square(), x * x
    >>> np.round(sq.lo, 6).tolist(), np.round(sq.hi, 6).tolist()
    ([0.0, 1.0], [4.0, 4.0])
    >>> np.round(prod.lo, 6).tolist()  # dependency: x * x on [-1, 2] reaches -2
    [-2.0, 1.0]
    >>> c = Interval(np.array([0.0]), np.array([0.1])).cos()
    >>> bool(c.lo[0] <= math.cos(0.1) and c.hi[0] >= 1.0)
    True
    """

    lo: np.ndarray
    hi: np.ndarray

    # numpy arrays on the left defer to the reflected operators below.
    __array_ufunc__ = None

    @classmethod
    def point(cls, x) -> Interval:
        """The degenerate intervals ``[x, x]``."""
        x = np.asarray(x, float)
        return cls(x, x)

    @classmethod
    def of(cls, value) -> Interval:
        """``value`` if it is an Interval, else the point interval of the number(s)."""
        return value if isinstance(value, Interval) else cls.point(value)

    def __add__(self, other) -> Interval:
        o = Interval.of(other)
        return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __sub__(self, other) -> Interval:
        return self + (-Interval.of(other))

    def __rsub__(self, other) -> Interval:
        return Interval.of(other) + (-self)

    def __mul__(self, other) -> Interval:
        o = Interval.of(other)
        p = np.stack([self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi])
        return Interval(_down(p.min(axis=0)), _up(p.max(axis=0)))

    __rmul__ = __mul__

    def reciprocal(self) -> Interval:
        """``1 / x``; every interval must exclude 0 (checked)."""
        if not ((self.lo > 0) | (self.hi < 0)).all():
            raise ZeroDivisionError("interval reciprocal of an interval containing 0")
        return Interval(_down(1.0 / self.hi), _up(1.0 / self.lo))

    def __truediv__(self, other) -> Interval:
        return self * Interval.of(other).reciprocal()

    def __rtruediv__(self, other) -> Interval:
        return Interval.of(other) * self.reciprocal()

    def abs(self) -> Interval:
        """``|x|``."""
        lo = np.where(self.lo > 0, self.lo, np.where(self.hi < 0, -self.hi, 0.0))
        hi = np.maximum(np.abs(self.lo), np.abs(self.hi))
        return Interval(lo, hi)

    def square(self) -> Interval:
        """``x^2`` (tighter than ``x * x``: one variable)."""
        a = self.abs()
        return Interval(_down(a.lo * a.lo), _up(a.hi * a.hi))

    def sqrt(self) -> Interval:
        """``sqrt(x)`` for ``x >= 0`` (negative rounding noise clipped to 0)."""
        return Interval(_down(np.sqrt(np.maximum(self.lo, 0.0))), _up(np.sqrt(self.hi)))

    def sin(self) -> Interval:
        """``sin x`` for intervals inside ``[-pi/2, pi/2]``, where sin increases."""
        self._check_half_turn()
        return Interval(_down(np.sin(self.lo)), _up(np.sin(self.hi)))

    def cos(self) -> Interval:
        """``cos x`` for intervals inside ``[-pi/2, pi/2]`` (maximum 1 at 0)."""
        self._check_half_turn()
        ends = np.minimum(np.cos(self.lo), np.cos(self.hi))
        top = np.where(
            (self.lo <= 0) & (self.hi >= 0), 1.0, np.maximum(np.cos(self.lo), np.cos(self.hi))
        )
        return Interval(_down(ends), np.minimum(_up(top), 1.0))

    def _check_half_turn(self) -> None:
        if not ((self.lo >= -math.pi / 2) & (self.hi <= math.pi / 2)).all():
            raise ValueError("trigonometric enclosures need |x| <= pi/2")
