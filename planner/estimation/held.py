"""A reading model that holds some pose coordinates at their nominal value: the
estimator of a plan of fewer degrees of freedom (``--dofs``) fits the planned ones only.

Every estimator of :mod:`planner.estimation.estimate` is generic in the model: wrapped in
a :class:`HeldModel`, the held coordinates of a pose change no reading and their
Jacobian columns are zero, so Gauss-Newton never moves them (its step there is zero)
and a Chebyshev fit has no reason to; :func:`held_poses` sets them back to nominal
wherever a fit left them, which changes no reading and only shrinks the pose's norm (it
stays in the ball). The model wraps any reading model, planar or spatial, whatever
its dimension: which coordinates are held comes from the plan
(:attr:`planner.plans.base.PlanBase.held`).

Examples
--------
A square's x, y estimated with its rotation held: readings of a turned part are fitted
by a pose that does not turn.

>>> import numpy as np
>>> from planner.planar.part import Part
>>> from planner.planar.reading_model import ReadingModel
>>> from planner.estimation.estimate import estimate_batch
>>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))
>>> m = ReadingModel(square, [[-1.0, 1], [0.5, -1]], [[1.0, 0], [0, 1]], [3, 0])
>>> held = HeldModel(m, (2,))
>>> R = m.readings(np.array([[0.1, -0.05, 0.0]]))
>>> b = estimate_batch(held, R, 0.01, sigma=0.5, gamma=False)
>>> np.round(held_poses(b.poses, held.held), 9).tolist(), b.consistent.tolist()
([[0.1, -0.05, 0.0]], [True])
>>> bool((held.readings(np.array([[0.1, -0.05, 0.3]])) == R).all())
True

Two readings fix x and y: each row is an estimate of them.

>>> e = b.rows()[0]
>>> e.consistent, np.round(e.pose, 9).tolist()
(True, [0.1, -0.05, 0.0])
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["HeldModel", "held_model", "held_poses"]


def held_poses(poses: np.ndarray, held: Sequence[int]) -> np.ndarray:
    """``poses`` with the ``held`` coordinates at their nominal value (0), as a copy.

    Examples
    --------
    >>> held_poses(np.array([[1.0, 2.0, 3.0]]), (2,)).tolist()
    [[1.0, 2.0, 0.0]]
    """
    out = np.array(poses, float, copy=True)
    out[..., list(held)] = 0.0
    return out


class HeldModel:
    """``model`` with the pose coordinates ``held`` fixed at nominal.

    Parameters
    ----------
    model : ReadingModel or MeshReadingModel
        Any reading model (``readings``, ``weighted_jacobian``, ``part``, ``dim``...);
        everything else is read through to it.
    held : sequence of int
        The coordinates to hold (none: the model's own readings).

    Examples
    --------
    >>> from planner import Part, plan
    >>> from planner.kinds import reading_model_of
    >>> s = plan(Part.builtin("l-bracket"), dofs="xy")
    >>> m = HeldModel(reading_model_of(s), s.held)
    >>> len(m), m.held, m.weighted_jacobian(np.zeros((1, 3)))[0, :, 2].tolist()
    (2, (2,), [0.0, 0.0])
    """

    def __init__(self, model, held: Sequence[int]):
        self.model = model
        self.held = tuple(int(j) for j in held)

    def __len__(self) -> int:
        return len(self.model)

    def __getattr__(self, name: str):
        # Only reached for attributes this class lacks: the wrapped model's.
        if name == "model":
            raise AttributeError(name)
        return getattr(self.model, name)

    def readings(self, poses) -> np.ndarray:
        """The model's readings with the held coordinates at nominal."""
        return self.model.readings(held_poses(poses, self.held))

    def weighted_jacobian(self, poses) -> np.ndarray:
        """The model's weighted Jacobian there, its held columns zero."""
        J = np.array(self.model.weighted_jacobian(held_poses(poses, self.held)), float)
        J[..., list(self.held)] = 0.0
        return J

    def readings_and_weighted_jacobian(self, poses):
        """Both at once, where the model computes them in one pass (meshes)."""
        both = getattr(self.model, "readings_and_weighted_jacobian", None)
        o = held_poses(poses, self.held)
        if both is None:
            h, J = self.model.readings(o), self.model.weighted_jacobian(o)
        else:
            h, J = both(o)
        J = np.array(J, float)
        J[..., list(self.held)] = 0.0
        return h, J


def held_model(model, held: Sequence[int]):
    """``model`` itself when nothing is held, else a :class:`HeldModel` of it.

    Examples
    --------
    >>> held_model("m", ()) == "m", type(held_model(None, (2,))).__name__
    (True, 'HeldModel')
    """
    return HeldModel(model, held) if len(held) else model
