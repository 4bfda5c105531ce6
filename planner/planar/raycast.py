"""Exact 2-D ray casting against a polygon: the reference the simulation is checked by.

Examples
--------
>>> import numpy as np
>>> square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
>>> t, edge = first_hit(square, np.array([[1.0, 5.0]]), np.array([[0.0, -1.0]]))
>>> float(t[0]), int(edge[0])
(3.0, 2)
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from planner.core.displacement import norm_values, parse_norm
from planner.errors import PartError, PlanError

__all__ = ["first_hit", "sample_ball"]


def _finite_rows(a: object, what: str) -> np.ndarray:
    """A finite float (k, 2) array: NaN or inf would only surface as numpy warnings later."""
    try:
        arr = np.atleast_2d(np.asarray(a, float))
    except (TypeError, ValueError):
        raise PlanError(f"{what} must be numbers in a k x 2 array") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise PlanError(f"{what} must be a k x 2 array, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise PlanError(f"{what} must be finite")
    return arr


def first_hit(
    vertices: np.ndarray, starts: np.ndarray, directions: np.ndarray, chunk: int = 4096
) -> tuple[np.ndarray, np.ndarray]:
    """Distance along each ray to the first polygon edge it meets, and that edge.

    Parameters
    ----------
    vertices : (N, 2) array
        Polygon vertices; edge i joins vertex i to i + 1.
    starts, directions : (k, 2) arrays
        Ray origins and unit directions.
    chunk : int
        Rays per vectorized block (memory is chunk x N).

    Returns
    -------
    t : (k,) array
        Distance to the first hit, ``inf`` where the ray misses.
    edge : (k,) int array
        Index of the edge hit, -1 where it misses.

    Raises
    ------
    PartError
        Vertices that are not a finite (N, 2) array with N >= 2.
    PlanError
        Rays that are not finite (k, 2) arrays of equal length, or chunk below 1.

    Examples
    --------
    >>> square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    >>> t, edge = first_hit(square, np.array([[1.0, 5.0]]), np.array([[0.0, -1.0]]))
    >>> float(t[0]), int(edge[0])
    (3.0, 2)
    """
    try:
        v = _finite_rows(vertices, "vertices")
    except PlanError as exc:
        raise PartError(str(exc)) from None
    if len(v) < 2:
        raise PartError(f"vertices must have at least 2 rows, got {len(v)}")
    a = v
    e = np.roll(v, -1, axis=0) - v
    starts = _finite_rows(starts, "ray starts")
    dirs = _finite_rows(directions, "ray directions")
    if len(starts) != len(dirs):
        raise PlanError(f"{len(starts)} ray starts but {len(dirs)} directions")
    if not isinstance(chunk, numbers.Integral) or chunk < 1:
        raise PlanError(f"chunk must be a positive integer, got {chunk!r}")
    t_out = np.full(len(starts), np.inf)
    e_out = np.full(len(starts), -1, int)
    for lo in range(0, len(starts), chunk):
        s = starts[lo : lo + chunk, None, :]
        d = dirs[lo : lo + chunk, None, :]
        # Solve s + t d = a + u e for (t, u) by Cramer's rule.
        denom = d[..., 0] * e[None, :, 1] - d[..., 1] * e[None, :, 0]
        w = a[None] - s
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / denom
            u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / denom
        ok = (denom != 0) & (t >= 0) & (u >= 0) & (u <= 1)
        t = np.where(ok, t, np.inf)
        j = np.argmin(t, axis=1)
        t_out[lo : lo + chunk] = t[np.arange(len(j)), j]
        e_out[lo : lo + chunk] = np.where(np.isfinite(t_out[lo : lo + chunk]), j, -1)
    return t_out, e_out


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
