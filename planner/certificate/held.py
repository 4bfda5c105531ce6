r"""The coordinates a plan of fewer degrees of freedom (``--dofs``) does not plan, and how
its certificate treats them.

A plan over the coordinates ``P`` (the planned ones) holds the others, ``H``, one of two
ways, and says which (``held_as``):

``"unobservable"``
    No probe's reading moves with them (their gradient columns vanish: a disc's
    rotation, an axisymmetric pin's spin). They may move anywhere in the sigma-ball:
    the certificate covers that, by adding to each probe's eps the most the held
    coordinates can move its reading beyond the planned ones (:func:`held_slack`:
    ``sigma ||(|g_kH| + E_kH)||_*``, zero for a disc up to rounding), so the bound over
    ``P`` holds whatever they are. The estimator holds them at their nominal value.
``"known"``
    The probes do see them (an l-bracket's rotation), but the plan does not estimate
    them: the bound assumes their value known (the truth's held coordinates are the
    nominal ones), and validation draws poses so.

Derivation: docs/theory/certificate.md#theory-held-coordinates

Examples
--------
A disc's plan over x, y: the rotation column is zero, so it is unobservable and the
slack is nothing:

>>> import numpy as np
>>> from planner.certificate.bound import Drift, with_slack
>>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [-0.6, -0.8, 0]])
>>> none = Drift(np.zeros((3, 3)), np.zeros(3))
>>> held_as(G, (0, 1)), held_slack(G, none, (0, 1), 0.5, "2").tolist()
('unobservable', [0.0, 0.0, 0.0])
>>> G[0, 2] = 0.3  # a probe that sees the rotation
>>> held_as(G, (0, 1)), held_slack(G, none, (0, 1), 0.5, "2").tolist()
('known', [0.15, 0.0, 0.0])
>>> held_as(G, (0, 1, 2)) is None  # every coordinate planned: nothing held
True
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.certificate.bound import Drift, with_slack
from planner.core.displacement import parse_norm

__all__ = ["HELD_AS", "UNOBSERVABLE_RTOL", "held_as", "held_of", "held_slack", "with_slack"]

#: How a plan holds the coordinates it does not plan.
HELD_AS = ("unobservable", "known")
#: A held coordinate is unobservable when every probe's gradient in it is at most this
#: fraction of the largest gradient component (rounding of an exact zero).
UNOBSERVABLE_RTOL = 1e-9

# The dual of each ball norm: sum_j a_j |d_j| <= ||a||_* ||d||.
_DUAL = {"1": np.inf, "2": 2, "inf": 1}


def held_of(dofs: Sequence[int], dim: int) -> tuple[int, ...]:
    """The coordinates of a ``dim``-coordinate pose that ``dofs`` does not plan.

    Examples
    --------
    >>> held_of((0, 1), 3), held_of((0, 1, 2, 3, 4), 6), held_of(range(3), 3)
    ((2,), (5,), ())
    """
    planned = set(dofs)
    return tuple(j for j in range(dim) if j not in planned)


def held_as(G: np.ndarray, dofs: Sequence[int]) -> str | None:
    """How a plan with weighted gradients G (k, d) over ``dofs`` holds the others:
    ``"unobservable"`` (no gradient moves with them), ``"known"``, or None (none held).

    Examples
    --------
    >>> G = np.array([[1.0, 0, 1e-17], [0, 1.0, 0], [-0.6, -0.8, 0]])
    >>> held_as(G, (0, 1)), held_as(G + [[0, 0, 0.1]] * 3, (0, 1)), held_as(G, (0, 1, 2))
    ('unobservable', 'known', None)
    """
    G = np.asarray(G, float)
    held = held_of(dofs, G.shape[1])
    if not held:
        return None
    scale = float(np.abs(G).max()) if G.size else 0.0
    seen = np.abs(G[:, list(held)]) > UNOBSERVABLE_RTOL * scale
    return "known" if seen.any() else "unobservable"


def held_slack(
    G: np.ndarray, drift: Drift, dofs: Sequence[int], sigma: float, norm: str
) -> np.ndarray:
    """How far the held coordinates, free in the sigma-ball, can move each reading
    beyond what the planned ones explain: a half-width added to each probe's eps.

    Two poses of the ball differ by ``d`` with ``||d_H|| <= 2 sigma``; along the
    segment between them the gradient's held part is within ``E_kH`` of ``g_kH``
    (the drift's held columns), so the held motion moves reading k by at most
    ``2 sigma ||(|g_kH| + E_kH)||_*`` (the dual norm): readings within 2 eps of each
    other then agree within ``2 (eps + slack_k)`` on the planned motion alone.

    Parameters
    ----------
    G : numpy.ndarray, shape (k, d)
        The probes' weighted gradients over every coordinate.
    drift : Drift
        Their drift over every coordinate (``components`` (k, d)).
    dofs : sequence of int
        The planned coordinates.
    sigma : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    numpy.ndarray, shape (k,)
        Zeros when nothing is held.

    Examples
    --------
    One probe sees the held rotation (0.2) and drifts in it by 0.1 over the ball:

    >>> G = np.array([[1.0, 0, 0.2], [0, 1.0, 0]])
    >>> E = Drift(np.array([[0.0, 0, 0.1], [0, 0, 0]]), np.array([0.1, 0.0]))
    >>> np.round(held_slack(G, E, (0, 1), 0.5, "2"), 12).tolist()
    [0.15, 0.0]
    """
    G = np.asarray(G, float)
    held = list(held_of(dofs, G.shape[1]))
    if not held:
        return np.zeros(len(G))
    a = np.abs(G[:, held]) + np.asarray(drift.components, float)[:, held]
    return float(sigma) * np.linalg.norm(a, ord=_DUAL[parse_norm(norm)], axis=1)
