"""Baselines for a planned layout: a uniform light grid and random layouts, each grown
until the proof (:func:`planner.identify.proof.prove`) passes.

Examples
--------
>>> from planner.planar.part import Part
>>> s, d = light_grid(Part.builtin("rectangle"), 1.0, 4)
>>> s.shape, d[:2].tolist()
((4, 2), [[1.0, 0.0], [1.0, 0.0]])
"""

from __future__ import annotations

import numpy as np

from planner.identify.beams import _reach, beam_candidates
from planner.identify.proof import prove
from planner.identify.symmetry import symmetry_order

__all__ = ["light_grid", "beams_needed"]


def light_grid(part, window: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``k`` beams of a uniform light grid: half along x, half along y, evenly spaced
    across the reach of the part (a light curtain in each direction).

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> s, d = light_grid(Part.builtin("rectangle"), 1.0, 5)
    >>> len(s), int((d[:, 0] == 1).sum()), int((d[:, 1] == 1).sum())
    (5, 3, 2)
    """
    c = np.asarray(part.centroid, float)
    reach = float(window) + _reach(part)
    start = 1.1 * reach + 0.05 * part.radius
    kx, ky = (k + 1) // 2, k // 2
    starts, dirs = [], []
    for n, axis in ((kx, 0), (ky, 1)):
        for u in (np.arange(n) + 0.5) / max(n, 1) * 1.8 - 0.9:
            off = np.zeros(2)
            off[1 - axis] = u * reach
            off[axis] = -start
            starts.append(c + off)
            d = np.zeros(2)
            d[axis] = 1.0
            dirs.append(d)
    return np.array(starts).reshape(-1, 2), np.array(dirs).reshape(-1, 2)


def beams_needed(part, prior, eps, sigma_local, make, most: int = 40, **proof_options):
    """The fewest beams ``make(k)`` needs for the proof to pass (k = 2, 3, ... ``most``),
    or None.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.identify.prior import PosePrior
    >>> part = Part.builtin("l-bracket")
    >>> beams_needed(part, PosePrior(20.0, 1.0), 0.025, 6.0,
    ...              lambda k: light_grid(part, 1.0, k), most=3)
    3
    """
    n, dev = symmetry_order(part)
    for k in range(2, most + 1):
        s, d = make(k)
        if prove(part, s, d, prior, n, eps, sigma_local, deviation=dev, **proof_options).identifies:
            return k
    return None


def random_layout(part, window: float, k: int, rng: np.random.Generator):
    """``k`` distinct random candidate beams (:func:`beam_candidates`)."""
    s, d = beam_candidates(part, window)
    pick = rng.choice(len(s), k, replace=False)
    return s[pick], d[pick]
