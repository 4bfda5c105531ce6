"""The results of :mod:`planner.estimation.estimate`: one estimate, and a batch of them as columns.

Examples
--------
>>> import numpy as np
>>> e = Estimate(np.zeros(3), np.zeros(4), 0.0, 0.1, True, np.ones(4, bool), "consistent")
>>> e.consistent, math.isnan(e.chebyshev)
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Estimate", "EstimateBatch"]


@dataclass
class Estimate:
    """A pose estimate.

    Attributes
    ----------
    pose : numpy.ndarray, shape (dim,)
        Estimated displacement from nominal: (x, y, theta) for planar models,
        (x, y, z, rx, ry, rz) for spatial ones
        (:class:`planner.spatial.reading_model.MeshReadingModel`).
    residuals : numpy.ndarray
        ``h(pose) - readings`` for every probe (NaN where the reading was missing).
    max_residual : float
        Largest absolute residual over the probes read.
    gamma : float
        Gamma(S) of the probes read, at the estimate: the bound on the pose error.
    consistent : bool
        True when some pose explains every reading within eps.
    used : numpy.ndarray of bool
        Which probes had readings.
    method : str
    chebyshev : float
        The minimax optimum over poses, where it was computed (NaN when the method's
        own estimate already explained every reading within eps, which settles it).

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.estimation.estimate import ReadingModel, estimate
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [3, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [-1, 0], [0, 1], [0, 1]], [3, 1, 0, 0])
    >>> r = m.readings(np.zeros(3)) + [0.04, 0.0, 0.0, 0.0]  # a bumped left reading
    >>> e = estimate(m, r, 0.01, sigma=0.5)
    >>> e.consistent, e.method, round(e.chebyshev, 9), np.round(e.residuals, 9).tolist()
    (False, 'consistent', 0.02, [-0.02, -0.02, 0.0, 0.0])
    """

    pose: np.ndarray
    residuals: np.ndarray
    max_residual: float
    gamma: float
    consistent: bool
    used: np.ndarray
    method: str
    chebyshev: float = math.nan


@dataclass
class EstimateBatch:
    """Estimates of many reading vectors, as columns (what :func:`estimate_batch` returns).

    Attributes
    ----------
    poses : numpy.ndarray, shape (B, dim)
    residuals : numpy.ndarray, shape (B, k)
        NaN where the reading was missing (every entry NaN below ``dim`` readings).
    max_residual : numpy.ndarray, shape (B,)
        NaN below ``dim`` readings.
    gamma : numpy.ndarray, shape (B,)
        Gamma of the probes read, at the estimate; NaN where it was not asked for
        (``gamma=False``), ``inf`` below ``dim`` readings.
    consistent : numpy.ndarray of bool, shape (B,)
    used : numpy.ndarray of bool, shape (B, k)
    method : str
    chebyshev : numpy.ndarray, shape (B,)
    dim : int
        Pose coordinates: 3 (planar) or 6 (spatial).
    fitted : int, optional
        How many of them were fitted (fewer where the model holds some at nominal:
        :class:`planner.estimation.held.HeldModel`); ``dim`` by default.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from planner.estimation.estimate import ReadingModel, estimate_batch
    >>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
    >>> model = ReadingModel.of(s)
    >>> b = estimate_batch(model, model.readings(np.zeros((2, 3))), s.eps, sigma=s.sigma)
    >>> len(b), b.consistent.tolist(), bool(np.abs(b.poses).max() < 1e-9)
    (2, [True, True], True)
    >>> b.rows()[1].consistent
    True
    """

    poses: np.ndarray
    residuals: np.ndarray
    max_residual: np.ndarray
    gamma: np.ndarray
    consistent: np.ndarray
    used: np.ndarray
    method: str
    chebyshev: np.ndarray
    dim: int = 3
    fitted: int | None = None

    def __len__(self) -> int:
        return len(self.poses)

    def rows(self) -> list[Estimate]:
        """One :class:`Estimate` per row (rows of fewer than ``dim`` readings at the zero
        pose)."""
        k = self.used.shape[1]
        enough = self.used.sum(axis=1) >= (self.dim if self.fitted is None else self.fitted)
        out = []
        for b_ in range(len(self)):
            u = self.used[b_]
            if not enough[b_]:
                nan = np.full(k, np.nan)
                pose = np.zeros(self.dim)
                out.append(Estimate(pose, nan, math.nan, math.inf, False, u, self.method))
                continue
            out.append(
                Estimate(
                    self.poses[b_],
                    self.residuals[b_],
                    float(self.max_residual[b_]),
                    float(self.gamma[b_]),
                    bool(self.consistent[b_]),
                    u,
                    self.method,
                    float(self.chebyshev[b_]),
                )
            )
        return out
