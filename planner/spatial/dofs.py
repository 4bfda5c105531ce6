r"""Which of the six spatial pose coordinates a plan is for, and the motions no probe sees.

A spatial displacement is ``(x, y, z, rx, ry, rz)`` (a rotation vector about the volume
centroid, then a translation); the gradients' columns are ``(x, y, z, R rx, R ry, R
rz)``. Where the candidates leave a motion unobservable (an axisymmetric shaft modelled
with its exact surface: rotation about its axis), :func:`unobservable_error` names
that motion as a screw (axis, point, pitch) in the part's frame and the coordinates
a plan can still bound, and the plan then covers the gradients'
kept columns (the cover code is generic in their number).

Examples
--------
>>> parse_spatial_dofs("x,y,z,rx,ry"), parse_spatial_dofs("xyzrz"), parse_spatial_dofs(None)
((0, 1, 2, 3, 4), (0, 1, 2, 5), (0, 1, 2, 3, 4, 5))
>>> import numpy as np
>>> G = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0],
...               [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0]], float)
>>> print(*str(unobservable_error(G, np.zeros(3), 2.0)).split("; "), sep="\n")
rotation about the axis (0, 0, 1) through the centroid is not observable by any probe
plan the other coordinates with dofs='x,y,z,rx,ry'
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from planner.core.displacement import rank
from planner.core.pose import SPATIAL_POSE
from planner.errors import PlanError, UnobservableError

__all__ = [
    "SPATIAL_DOF_NAMES",
    "parse_spatial_dofs",
    "dof_spec",
    "unobservable_motions",
    "describe_motion",
    "unobservable_error",
]

#: Names of the spatial pose coordinates, as ``--dofs`` and the plan JSON spell them.
SPATIAL_DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")

_TOKEN = re.compile(r"r[xyz]|[xyz]")


def parse_spatial_dofs(spec: str | Sequence[int] | Sequence[str] | None) -> tuple[int, ...]:
    """Spatial pose coordinates to plan for: ``"x,y,z,rx,ry"``, ``"xyzrz"``, names or
    indices (0-5); all six for None.

    Returns
    -------
    tuple of int
        The coordinate indices, sorted (0-2 the translations, 3-5 the rotations).

    Raises
    ------
    PlanError
        An unknown name, a repeat, or none.

    Examples
    --------
    >>> parse_spatial_dofs("rz,x"), parse_spatial_dofs([5, "x"])
    ((0, 5), (0, 5))
    >>> parse_spatial_dofs("x,w")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: dofs: expected names among x, y, z, rx, ry, rz ... got 'x,w'
    >>> parse_spatial_dofs("xx")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: dofs: name each of x, y, z, rx, ry, rz at most once, got 'xx'
    """
    if spec is None:
        return tuple(range(6))
    if isinstance(spec, str):
        text = spec.strip().lower().replace(" ", "")
        items: list = text.split(",") if "," in text else _TOKEN.findall(text)
        if "," not in text and "".join(items) != text:
            items.append(text)  # leftover characters: reported below
    else:
        items = list(spec)
    out = []
    for item in items:
        if isinstance(item, int) and not isinstance(item, bool) and 0 <= item < 6:
            out.append(item)
        elif isinstance(item, str) and item in SPATIAL_DOF_NAMES:
            out.append(SPATIAL_DOF_NAMES.index(item))
        else:
            raise PlanError(
                f"dofs: expected names among x, y, z, rx, ry, rz (like x,y,z,rx,ry), got {spec!r}"
            )
    if not out:
        raise PlanError(f"dofs: name at least one of x, y, z, rx, ry, rz, got {spec!r}")
    if len(set(out)) != len(out):
        raise PlanError(f"dofs: name each of x, y, z, rx, ry, rz at most once, got {spec!r}")
    return tuple(sorted(out))


def dof_spec(dofs: Sequence[int]) -> str:
    """The ``--dofs`` text of coordinate indices: ``(0, 1, 2, 3, 4)`` -> ``"x,y,z,rx,ry"``.

    The inverse of :func:`parse_spatial_dofs` on sorted indices.

    Examples
    --------
    >>> dof_spec((0, 1, 2, 3, 4)), dof_spec(parse_spatial_dofs("rz,x"))
    ('x,y,z,rx,ry', 'x,rz')
    """
    return ",".join(SPATIAL_DOF_NAMES[d] for d in dofs)


def unobservable_motions(G: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    """The motions the gradients G (k, 6) do not see, one per coordinate to drop.

    Returns
    -------
    motions : numpy.ndarray, shape (m, 6)
        A basis of the null space of G (weighted coordinates), arranged so that motion
        j moves coordinate ``dropped[j]`` by 1 and the other dropped ones not at all.
    dropped : tuple of int
        Coordinates whose removal leaves the others observable (the null space's
        largest components, by pivoted QR), sorted.

    Examples
    --------
    Probes that read x, y, z and R rx only leave the two other rotations unseen:

    >>> G = np.eye(6)[:4]
    >>> motions, dropped = unobservable_motions(G)
    >>> dropped, (np.round(motions, 6) + 0.0).tolist()
    ((4, 5), [[0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]])
    >>> unobservable_motions(np.eye(6))[1]  # every motion seen
    ()
    """
    G = np.asarray(G, float).reshape(-1, 6)
    m = 6 - rank(G)
    if m == 0:
        return np.zeros((0, 6)), ()
    if len(G) == 0:
        return np.eye(6), tuple(range(6))
    N = np.linalg.svd(G)[2][6 - m :]  # rows: an orthonormal null-space basis
    piv = scipy.linalg.qr(N, pivoting=True)[2][:m]
    dropped = tuple(sorted(int(i) for i in piv))
    motions = np.linalg.solve(N[:, list(dropped)], N)  # unit in its own coordinate
    return motions, dropped


def _vec(v: np.ndarray, scale: float) -> str:
    v = np.where(np.abs(v) < 1e-9 * scale, 0.0, v) + 0.0  # no "-0"
    return "(" + ", ".join(f"{float(c):.4g}" for c in v) + ")"


def describe_motion(w: np.ndarray, centroid: np.ndarray, radius: float) -> str:
    """A weighted motion ``(x, y, z, R rx, R ry, R rz)`` in words, in the part's frame.

    Examples
    --------
    >>> c = np.array([1.0, 0.0, 0.0])
    >>> describe_motion(np.array([0, 0, 2.0, 0, 0, 0]), c, 5.0)
    'translation along (0, 0, 1)'
    >>> describe_motion(np.array([0, 1.0, 0, 0, 0, 5.0]), c, 5.0)
    'rotation about the axis (0, 0, 1) through (0, 0, 0)'
    """
    w = np.asarray(w, float)
    t, r = w[:3], w[3:] / radius
    scale = float(np.linalg.norm(w))
    if np.linalg.norm(r) * radius <= 1e-9 * scale:
        return f"translation along {_vec(t / np.linalg.norm(t), 1.0)}"
    rr = float(r @ r)
    axis = r / np.sqrt(rr)
    # Velocity t + r x (p - c) is a rotation about the line through q, q - c = r x t / |r|^2,
    # plus a slide of (r . t) / |r|^2 per radian along it.
    q = np.asarray(centroid, float) + np.cross(r, t) / rr
    pitch = float(r @ t) / rr
    where = "the centroid" if np.linalg.norm(q - centroid) <= 1e-6 * radius else _vec(q, radius)
    text = f"rotation about the axis {_vec(axis, 1.0)} through {where}"
    if abs(pitch) > 1e-6 * radius:
        text = f"screw motion ({text}, sliding {pitch:.4g} per radian along it)"
    return text


def unobservable_error(
    G: np.ndarray,
    centroid: np.ndarray,
    radius: float,
    dofs: Sequence[int] = (0, 1, 2, 3, 4, 5),
) -> UnobservableError | None:
    """What G (k, 6) cannot observe and the coordinates left to plan, as an
    :class:`planner.errors.UnobservableError`; None when every motion is observed.

    Only motions of the coordinates ``dofs`` count (the others are taken as known), and
    the coordinates left are a subset of them.

    Parameters
    ----------
    G : numpy.ndarray, shape (k, 6)
        Weighted gradients ``(x, y, z, R rx, R ry, R rz)`` of the candidates.
    centroid : numpy.ndarray, shape (3,)
        The rotation center, for describing rotation axes in the part's frame.
    radius : float
        The rotation weight R.
    dofs : sequence of int
        The coordinates being planned for.

    Examples
    --------
    Probes that read only the translations: every rotation is unseen, and a plan of
    the rotations alone has nothing left to suggest:

    >>> G = np.eye(6)[:3]
    >>> unobservable_error(G, np.zeros(3), 2.0).observable
    ('x', 'y', 'z')
    >>> str(unobservable_error(G, np.zeros(3), 2.0, dofs=(3, 4, 5))).endswith("by any probe")
    True
    >>> print(unobservable_error(np.eye(6)[:5], np.zeros(3), 2.0, dofs=(0, 1, 2, 3, 4)))
    None
    """
    G = np.asarray(G, float).reshape(-1, 6)
    known = [d for d in range(6) if d not in dofs]
    motions, dropped = unobservable_motions(np.vstack([G, np.eye(6)[known]]))
    if not dropped:
        return None
    names = tuple(describe_motion(w, np.asarray(centroid, float), radius) for w in motions)
    kept = tuple(SPATIAL_POSE.coordinates[d] for d in dofs if d not in dropped)
    return UnobservableError(names, kept)
