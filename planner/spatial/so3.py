"""Batched SO(3) helpers for the mesh reading model: rotation matrices of rotation
vectors (Rodrigues), SO(3)'s left Jacobian, and elementwise 3-vector algebra.

Every formula is elementwise or a sum over an axis of length 3 (no BLAS reductions),
so a pose's result does not depend on the batch it is in.

Examples
--------
>>> import numpy as np
>>> Q = rotation_matrices(np.array([[0, 0, np.pi / 2]]))
>>> np.round(Q[0] @ [1.0, 0, 0], 12).tolist()
[0.0, 1.0, 0.0]
"""

from __future__ import annotations

import numpy as np

__all__ = ["rotation_matrices", "left_jacobians"]

# Small-angle switch for the series of sin(th)/th and friends (error below th^6 / 5040).
_SMALL = 1e-4


def _hat(r: np.ndarray) -> np.ndarray:
    """Skew matrices ``[r]x`` of vectors (..., 3) as (..., 3, 3)."""
    z = np.zeros(r.shape[:-1])
    x, y, w = r[..., 0], r[..., 1], r[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def _mat_sq(K: np.ndarray) -> np.ndarray:
    """``K @ K`` for (..., 3, 3) by elementwise sums (no BLAS: batch-independent)."""
    return sum(K[..., :, q, None] * K[..., None, q, :] for q in range(3))


def _coefficients(r: np.ndarray):
    """theta, then ``sin th / th``, ``(1 - cos th) / th^2``, ``(th - sin th) / th^3``."""
    th2 = r[..., 0] * r[..., 0] + r[..., 1] * r[..., 1] + r[..., 2] * r[..., 2]
    th = np.ascontiguousarray(np.sqrt(th2)).reshape(np.shape(th2))
    small = th < _SMALL
    safe = np.where(small, 1.0, th)
    s, c = np.sin(safe), np.cos(safe)
    a = np.where(small, 1.0 - th2 / 6.0 + th2 * th2 / 120.0, s / safe)
    b = np.where(small, 0.5 - th2 / 24.0 + th2 * th2 / 720.0, (1.0 - c) / (safe * safe))
    e = np.where(small, 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0, (safe - s) / safe**3)
    return th, a, b, e


def rotation_matrices(r) -> np.ndarray:
    """Rotation matrices of rotation vectors (..., 3), shape (..., 3, 3) (Rodrigues).

    Examples
    --------
    >>> Q = rotation_matrices(np.array([[0, 0, np.pi / 2]]))
    >>> np.round(Q[0] @ [1.0, 0, 0], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    r = np.asarray(r, float)
    _, a, b, _ = _coefficients(r)
    K = _hat(r)
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * _mat_sq(K)


def left_jacobians(r) -> np.ndarray:
    """Left Jacobians of SO(3) at rotation vectors (..., 3): ``Q(r + dr) ~ exp([J dr]x) Q(r)``.

    Examples
    --------
    >>> left_jacobians(np.zeros(3)).tolist() == np.eye(3).tolist()
    True
    """
    r = np.asarray(r, float)
    _, _, b, e = _coefficients(r)
    K = _hat(r)
    return np.eye(3) + b[..., None, None] * K + e[..., None, None] * _mat_sq(K)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _apply_t(Q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Q^T v`` for Q (B, 3, 3) and v (B, k, 3), elementwise."""
    return sum(Q[:, None, j, :] * v[..., j, None] for j in range(3))


def _apply(Q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Q v`` for Q (B, 3, 3) and v (B, k, 3) or (k, 3), elementwise."""
    return sum(Q[:, None, :, j] * v[..., j, None] for j in range(3))
