"""What a reading can say before any fit: missing, blind, out of reach, or one to fit.

A reading is the distance a beam travelled until it met the part. Before the estimator
fits a pose, each entry of a reading vector is sorted into one of four kinds:

``NaN``: missing
    No reading (a dropout): the estimate is made without it, and it is not evidence.
``+inf``: blind
    The beam travelled its whole length and saw nothing. That is evidence: it is
    consistent only with poses where the beam misses the part. Every pose of the
    sigma-ball of a valid plan has every beam meet the part (planar models meet their
    edge's line, or an arc's tangent continuation, at every pose), so a blind beam makes
    the readings inconsistent with every pose of the ball. On a mesh with a ball wider
    than the plan's, a pose where the model's ray misses does explain it.
out of reach (finite, or ``-inf``)
    A reading farther than any point of the part can be from the beam's start at any
    pose of the ball (``|r| > reach``, see :func:`reading_reach`), ``-inf``, or a finite
    number so large (``1e300``) that the fit's squares would overflow. No pose explains
    it within eps: the row is inconsistent, decided here, and the pose is fitted to the
    row's other readings.
anything else: fitted
    The estimator fits the pose to these.

Examples
--------
>>> import numpy as np
>>> from planner import Part, plan
>>> from planner.planar.reading_model import ReadingModel
>>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
>>> m = ReadingModel.of(s)
>>> r = m.readings(np.zeros(3))[None].repeat(2, axis=0)
>>> r[1, :3] = [np.nan, np.inf, 1e300]
>>> kinds = screen_readings(m, r, s.eps, s.sigma, "2")
>>> kinds.fit[1].tolist()[:3], kinds.blind[1].tolist()[:3], kinds.out_of_reach.tolist()
([False, False, False], [False, True, False], [False, True])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.core.displacement import parse_norm

__all__ = ["ReadingKinds", "reading_reach", "screen_readings"]

# Twice the farthest any part point can be from a start (see reading_reach): arcs fitted
# to chord chains and float32 mesh vertices stay well inside this margin.
_MARGIN = 2.0


def reading_reach(model, ball: float, norm: str) -> np.ndarray:
    """Per probe, a bound on the absolute reading at any pose of the ball.

    A reading is the ray parameter of a part point p: ``|r| = |p - s|`` for the start
    s. At a pose translated by t, ``|p - s| <= |p - c - t| + |c - s| + |t| <= R + |c - s|
    + T`` with c the centroid, R the part's radius and T the largest translation of the
    ball (``sigma`` in the 1- and 2-norms, ``sqrt(n_t) sigma`` in the inf-norm with n_t
    translation coordinates). The bound returned is twice that.

    Parameters
    ----------
    model : ReadingModel, PlanModel or MeshReadingModel
        Any model with ``starts`` (k, n_t), ``part.centroid``, ``part.radius`` and ``dim``.
    ball : float
        The ball's radius in weighted coordinates.
    norm : {"1", "2", "inf"}

    Returns
    -------
    numpy.ndarray, shape (k,)

    Examples
    --------
    >>> import numpy as np
    >>> from planner.planar.part import Part
    >>> from planner.planar.reading_model import ReadingModel
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # R = sqrt(2)
    >>> m = ReadingModel(square, [[-1.0, 1.0]], [[1.0, 0.0]], [3])
    >>> (reading_reach(m, 0.5, "2") / 2).round(6).tolist()  # 2 + sqrt(2) + 0.5
    [3.914214]
    """
    starts = np.asarray(model.starts, float)
    n_t = starts.shape[1]
    T = ball * (np.sqrt(n_t) if parse_norm(norm) == "inf" else 1.0)
    far = np.sqrt(((starts - np.asarray(model.part.centroid, float)) ** 2).sum(axis=1))
    return _MARGIN * (far + float(model.part.radius) + T)


@dataclass
class ReadingKinds:
    """The kinds of a batch of reading vectors (:func:`screen_readings`).

    Attributes
    ----------
    fit : numpy.ndarray of bool, shape (B, k)
        Finite readings within reach: what the pose is fitted to.
    blind : numpy.ndarray of bool, shape (B, k)
        ``+inf`` readings: the beam saw nothing.
    out_of_reach : numpy.ndarray of bool, shape (B,)
        Rows with a reading no pose of the ball explains (beyond reach, or ``-inf``).

    Examples
    --------
    One probe, four rows: a reading, a dropout, a blind beam and one out of reach.

    >>> from planner.planar.part import Part
    >>> from planner.planar.reading_model import ReadingModel
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))
    >>> m = ReadingModel(square, [[-1.0, 1.0]], [[1.0, 0.0]], [3])
    >>> k = screen_readings(m, np.array([[1.0], [np.nan], [np.inf], [50.0]]), 0.1, 0.5, "2")
    >>> k.fit[:, 0].tolist(), k.blind[:, 0].tolist(), k.out_of_reach.tolist()
    ([True, False, False, False], [False, False, True, False], [False, False, False, True])
    """

    fit: np.ndarray
    blind: np.ndarray
    out_of_reach: np.ndarray


def screen_readings(model, R: np.ndarray, eps: float, ball: float, norm: str) -> ReadingKinds:
    """Sort readings (B, k) into missing, blind, out of reach and fitted (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> from planner.planar.part import Part
    >>> from planner.planar.reading_model import ReadingModel
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))
    >>> m = ReadingModel(square, [[-1.0, 1.0]], [[1.0, 0.0]], [3])
    >>> screen_readings(m, np.array([[1.0], [-np.inf], [-1e308]]), 0.1, 0.5, "2").out_of_reach
    array([False,  True,  True])
    """
    R = np.asarray(R, float)
    finite = np.isfinite(R)
    blind = R == np.inf
    reach = reading_reach(model, ball, norm) + eps
    # Compare magnitudes only where finite: no arithmetic on the huge values themselves.
    far = finite & (np.abs(np.where(finite, R, 0.0)) > reach)
    out = (far | (R == -np.inf)).any(axis=1)
    return ReadingKinds(finite & ~far, blind, out)
