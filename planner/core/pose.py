"""Pose coordinates and the pose metric: rotations weighted by the part radius R."""

from __future__ import annotations

import numpy as np

__all__ = ["rotation_axes", "pose_scale", "weighted", "unweighted"]


def rotation_axes(dim: int) -> slice:
    """The rotation coordinates of a pose of ``dim`` coordinates: theta of (x, y, theta),
    (rx, ry, rz) of (x, y, z, rx, ry, rz).

    Examples
    --------
    >>> rotation_axes(3), rotation_axes(6)
    (slice(2, 3, None), slice(3, 6, None))
    """
    if dim == 3:
        return slice(2, 3)
    if dim == 6:
        return slice(3, 6)
    raise ValueError(f"poses have 3 (planar) or 6 (spatial) coordinates, got {dim}")


def pose_scale(dim: int, radius: float) -> np.ndarray:
    """Per-coordinate weights of the pose metric: 1 for translations, R for rotations.

    Examples
    --------
    >>> pose_scale(6, 2.0).tolist()
    [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    """
    out = np.ones(dim)
    out[rotation_axes(dim)] = radius
    return out


def weighted(o: np.ndarray, radius: float) -> np.ndarray:
    """Weighted displacements ``(x, y, R theta)`` of poses ``(..., 3)``, or
    ``(x, y, z, R rx, R ry, R rz)`` of spatial poses ``(..., 6)``.

    Examples
    --------
    >>> weighted(np.array([1.0, 2.0, 0.5]), 4.0).tolist()
    [1.0, 2.0, 2.0]
    >>> weighted(np.array([1.0, 2.0, 3.0, 0.5, 0.25, 0.0]), 4.0).tolist()
    [1.0, 2.0, 3.0, 2.0, 1.0, 0.0]
    """
    w = np.array(o, float, copy=True)
    w[..., rotation_axes(w.shape[-1])] *= radius
    return w


def unweighted(w: np.ndarray, radius: float) -> np.ndarray:
    """Poses of weighted displacements: the inverse of :func:`weighted`.

    Examples
    --------
    >>> unweighted(np.array([1.0, 2.0, 2.0]), 4.0).tolist()
    [1.0, 2.0, 0.5]
    >>> w = np.array([[1.0, 2.0, 3.0, 0.5, 0.25, -1.0]])
    >>> bool((weighted(unweighted(w, 3.0), 3.0) == w).all())
    True
    """
    o = np.array(w, float, copy=True)
    o[..., rotation_axes(o.shape[-1])] /= radius
    return o
