"""The thesis's adversary: readings and a consistent estimate as far from the truth as allowed.

Given the true pose ``o_t`` and its actual readings ``r0``, the adversary moves the
estimate along the witness of S (the displacement ``w*`` that attains Gamma, see
:func:`planner.core.displacement.witness`): ``o(t) = o_t + t w*`` (theta = w*_3 / R), with
the sign of ``w*`` that reaches further inside the sigma-ball. It takes the largest
``t`` in [0, 1] (bisection on the exact model) for which every probe's interval
``[r0 - eps, r0 + eps]`` meets ``[h(o(t)) - eps, h(o(t)) + eps]``, and reports the
midpoints of the intersections as the readings: ``r = (r0 + h(o_e)) / 2``. Then
``|r - r0| <= eps``, ``|h(o_e) - r| <= eps`` and ``o_e`` lies in the ball, each checked
in floating point at every accepted ``t``, so they hold exactly. In the linear model
``t = 1`` is accepted and the estimate is Gamma from the truth: the bound is tight.

Examples
--------
>>> import numpy as np
>>> from planner import Part, plan
>>> from planner.estimation.estimate import pose_error
>>> from planner.planar.reading_model import ReadingModel
>>> s = plan(Part.builtin("rectangle"))
>>> model = ReadingModel.of(s)
>>> r0 = model.readings(np.zeros((1, 3)))
>>> r, o_e = adversary(model, np.zeros((1, 3)), r0, s.eps, s.sigma, s.norm, s.witness().weighted)
>>> bool(np.abs(r - r0).max() <= s.eps and np.abs(model.readings(o_e) - r).max() <= s.eps)
True
>>> round(pose_error(o_e[0], np.zeros(3), s.part.radius, s.norm) / s.gamma, 2)
1.0
"""

from __future__ import annotations

import numpy as np

from planner.core.pose import unweighted, weighted
from planner.errors import PlanError
from planner.estimation.chebyshev import ball_norms, model_dim
from planner.planar.reading_model import ReadingModel

__all__ = ["adversary"]

# Bisection halvings of t: 2^-60 of the witness is far below any reading's rounding.
_HALVINGS = 60


def _admissible(model, o_t, w, t, r0, eps, sigma, norm, radius):
    """The adversary's constraints at o_t + t w, exactly as floating point sees them."""
    p = weighted(o_t, radius) + t[:, None] * w
    o = unweighted(p, radius)
    h = model.readings(o)
    r = 0.5 * (r0 + h)
    ok = ball_norms(p, norm) <= sigma
    ok &= np.abs(r - r0).max(axis=1) <= eps
    ok &= np.abs(h - r).max(axis=1) <= eps
    return ok, o, r


def adversary(
    model: ReadingModel,
    o_true,
    r0,
    eps: float,
    sigma: float,
    norm: str,
    witness,
    radius: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Adversarial readings and estimate for a batch of true poses.

    Parameters
    ----------
    model : ReadingModel
        Or any model of the same interface (a spatial
        :class:`planner.spatial.reading_model.MeshReadingModel`: poses of ``model.dim`` = 6).
    o_true : array_like, shape (B, 3) or (3,)
        True poses (x, y, theta), inside the sigma-ball ((B, 6) for spatial models).
    r0 : array_like, shape (B, k) or (k,)
        Their actual readings (noise-free model readings, or pybullet's), within eps
        of ``h(o_true)``.
    eps, sigma : float
    norm : {"1", "2", "inf"}
    witness : array_like, shape (3,) or (B, 3)
        The weighted witness ``w*`` of S, ``(x, y, R theta)`` (``Witness.weighted``;
        six coordinates for spatial models).
    radius : float, optional
        Pose radius R (the part's, by default).

    Returns
    -------
    readings : numpy.ndarray, shape (B, k)
        Readings within eps of ``r0`` that ``o_e`` explains within eps.
    estimate : numpy.ndarray, shape (B, 3)
        Poses in the sigma-ball, as far from ``o_true`` along ``+-w*`` as those allow.

    Raises
    ------
    PlanError
        Shapes that do not match, or a true pose whose readings are not within eps.

    Examples
    --------
    On a 4-probe square at its nominal pose, the witness of S (Gamma 0.06 at eps
    0.01) is shortened by the exact model's curvature to about 0.93 of its length;
    the readings stay within eps of both the truth's and the estimate's:

    >>> from planner.core.displacement import witness
    >>> from planner.estimation.estimate import pose_error
    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])
    >>> w = witness(m.weighted_jacobian(np.zeros(3)), 0.01, square.radius)
    >>> round(w.gamma, 12), np.round(w.weighted, 6).tolist()
    (0.06, [0.02, 0.0, 0.056569])
    >>> r0 = m.readings(np.zeros((1, 3)))
    >>> r, o_e = adversary(m, np.zeros((1, 3)), r0, 0.01, 0.5, "2", w.weighted)
    >>> bool(np.abs(r - r0).max() <= 0.01 and np.abs(m.readings(o_e) - r).max() <= 0.01)
    True
    >>> round(pose_error(o_e[0], np.zeros(3), square.radius) / w.gamma, 2)
    0.93
    >>> adversary(m, [[0.0, 0.0, 0.0]], r0 + 0.02, 0.01, 0.5, "2", w.weighted)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: a true pose lies outside the sigma-ball or its readings exceed eps
    """
    rad = model.part.radius if radius is None else float(radius)
    o_t = np.atleast_2d(np.asarray(o_true, float))
    r0 = np.atleast_2d(np.asarray(r0, float))
    w = np.broadcast_to(np.asarray(witness, float), o_t.shape)
    if o_t.shape[1] != model_dim(model) or r0.shape != (len(o_t), len(model)):
        raise PlanError(f"poses {o_t.shape} and readings {r0.shape} do not match the model")
    B = len(o_t)
    # Both signs of the witness in one batch: rows [0, B) go along +w*, [B, 2B) along -w*.
    o2 = np.concatenate([o_t, o_t])
    W = np.concatenate([w, -w])
    Rr = np.concatenate([r0, r0])
    lo = np.zeros(2 * B)
    ok0, *_ = _admissible(model, o2, W, lo, Rr, eps, sigma, norm, rad)
    if not ok0.all():
        raise PlanError("a true pose lies outside the sigma-ball or its readings exceed eps")
    hi = np.ones(2 * B)
    full, *_ = _admissible(model, o2, W, hi, Rr, eps, sigma, norm, rad)
    lo[full] = 1.0
    for _ in range(_HALVINGS):
        mid = np.where(full, 1.0, 0.5 * (lo + hi))
        good, *_ = _admissible(model, o2, W, mid, Rr, eps, sigma, norm, rad)
        lo = np.where(good & ~full, mid, lo)
        hi = np.where(~good & ~full, mid, hi)
    # lo is admissible by construction (t = 0, t = 1, or an accepted midpoint).
    _, o_e, r = _admissible(model, o2, W, lo, Rr, eps, sigma, norm, rad)
    reach = ball_norms(weighted(o_e - o2, rad), norm)
    plus = reach[:B] >= reach[B:]
    return np.where(plus[:, None], r[:B], r[B:]), np.where(plus[:, None], o_e[:B], o_e[B:])
