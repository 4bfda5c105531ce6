"""Poses to cast rays at: displacements uniform in the sigma-ball of a weighted norm.

Examples
--------
>>> import numpy as np
>>> sample_ball(np.random.default_rng(0), 2, 0.5, 10.0).shape
(2, 3)
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from planner.core.displacement import norm_values, parse_norm
from planner.errors import PlanError

__all__ = ["sample_ball"]


def sample_ball(
    rng: np.random.Generator,
    n: int,
    sigma: float,
    radius: float,
    norm: str = "2",
    surface: bool = False,
) -> np.ndarray:
    """Pose displacements (x, y, theta) uniform in the sigma-ball of the weighted norm.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
    sigma : float
    radius : float
        Part radius R: the ball is ``||(x, y, R theta)||_m <= sigma``.
    norm : {"1", "2", "inf"}
    surface : bool
        Sample the ball's surface instead (the poses that move points the most).

    Raises
    ------
    PlanError
        ``n`` not a non-negative integer, ``sigma`` negative or not finite, ``radius``
        not positive and finite, or an unknown norm.

    Examples
    --------
    >>> w = sample_ball(np.random.default_rng(0), 3, 0.5, 10.0, surface=True)
    >>> w.shape, [round(float(x), 12) for x in np.linalg.norm(w * [1, 1, 10.0], axis=1)]
    ((3, 3), [0.5, 0.5, 0.5])
    """
    if not isinstance(n, numbers.Integral) or isinstance(n, bool) or n < 0:
        raise PlanError(f"n must be a non-negative integer, got {n!r}")
    if not (isinstance(sigma, numbers.Real) and math.isfinite(sigma) and sigma >= 0):
        raise PlanError(f"sigma must be a non-negative finite number, got {sigma!r}")
    if not (isinstance(radius, numbers.Real) and math.isfinite(radius) and radius > 0):
        raise PlanError(f"radius must be a positive finite number, got {radius!r}")

    norm = parse_norm(norm)
    if norm == "2":
        w = rng.normal(size=(n, 3))
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        r = np.ones(n) if surface else rng.random(n) ** (1 / 3)
        w *= r[:, None]
    elif norm == "inf":
        w = rng.uniform(-1, 1, (n, 3))
        if surface:
            k = rng.integers(0, 3, n)
            w[np.arange(n), k] = np.sign(w[np.arange(n), k])
    else:
        # Uniform in the cross-polytope: exponential magnitudes over a Dirichlet simplex.
        e = rng.exponential(size=(n, 4 if not surface else 3))
        w = e[:, :3] / e.sum(axis=1, keepdims=True)
        w *= rng.choice([-1.0, 1.0], size=(n, 3))
    if surface:
        w /= norm_values(w, norm)[:, None]
    w *= sigma
    w[:, 2] /= radius
    return w
