"""Displacement space: the polytope S of poses a strategy cannot tell apart, and Gamma(S).

Coordinates are weighted displacements w = (x, y, R theta), so every quantity here is
a length in the part's units. A probe with weighted reading gradient g bounds
``|g . w| <= 2 eps`` (thesis eq. 4); the probes' halfspaces form

    S = {w : |G w| <= 2 eps},

and ``Gamma(S) = max_{w in S} ||w||_m`` is the worst-case pose error the strategy
allows (thesis section 5). For m = 2 it is also ``2 eps / r`` with r the inradius of
conv(+-g) (thesis section 6): the push-pull grasp quality of the same points.

Vertices come from a qhull halfspace intersection computed in whitened coordinates
(``G = U Sigma V^T``; qhull sees the well-conditioned ``U``), which keeps thin
polytopes (nearly circular parts, nearly coplanar dual points) away from qhull's
precision failures; any remaining QhullError falls back to a joggled hull, never
escaping to the caller.

Examples
--------
>>> import numpy as np
>>> G = np.eye(3)                       # three orthogonal unit gradients
>>> float(gamma(G, eps=0.5, norm="inf"))  # S is the cube |w_i| <= 1
1.0
>>> round(float(gamma(G, eps=0.5, norm="2")), 12)
1.732050807569
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

__all__ = [
    "NORMS",
    "parse_norm",
    "norm_values",
    "motion_bound",
    "rank",
    "vertices",
    "gamma",
    "gamma_dual",
    "Witness",
    "witness",
    "per_probe_rows",
]

NORMS = ("1", "2", "inf")

# Singular values below this fraction of the largest count as zero: S is then unbounded.
_RANK_RTOL = 1e-10


def parse_norm(norm: object) -> str:
    """Normalize a norm name: 1, 2, inf (as numbers or strings) to "1", "2" or "inf".

    Parameters
    ----------
    norm : object
        ``1``, ``2``, ``1.0``, ``"inf"``, ``"Infinity"``, ``math.inf``...; case and
        surrounding blanks are ignored.

    Returns
    -------
    str
        One of :data:`NORMS`.

    Raises
    ------
    ValueError
        Any other value.

    Examples
    --------
    >>> import math
    >>> parse_norm(2), parse_norm(1.0), parse_norm(" Infinity "), parse_norm(math.inf)
    ('2', '1', 'inf', 'inf')
    >>> parse_norm(3)
    Traceback (most recent call last):
    ...
    ValueError: norm must be 1, 2 or inf, got 3
    """
    text = str(norm).strip().lower()
    aliases = {"1": "1", "1.0": "1", "2": "2", "2.0": "2", "inf": "inf", "infinity": "inf"}
    if text not in aliases:
        raise ValueError(f"norm must be 1, 2 or inf, got {norm!r}")
    return aliases[text]


def norm_values(w: np.ndarray, norm: str) -> np.ndarray:
    """Row-wise m-norm of an (..., d) array of weighted displacements.

    Parameters
    ----------
    w : array_like, shape (..., d)
        Weighted displacements, e.g. (x, y, R theta) for planar poses.
    norm : {"1", "2", "inf"}
        Anything :func:`parse_norm` accepts.

    Returns
    -------
    numpy.ndarray, shape (...)
        The norm of each row (the last axis).

    Examples
    --------
    >>> import numpy as np
    >>> w = np.array([[3.0, 4.0, 0.0], [1.0, -1.0, 2.0]])
    >>> norm_values(w, "2").round(4).tolist()
    [5.0, 2.4495]
    >>> norm_values(w, "1").tolist(), norm_values(w, "inf").tolist()
    ([7.0, 4.0], [4.0, 2.0])
    """
    ord_ = {"1": 1, "2": 2, "inf": np.inf}[parse_norm(norm)]
    return np.linalg.norm(np.asarray(w, float), ord=ord_, axis=-1)


def per_probe_rows(G: np.ndarray, eps: float, probe_eps=None) -> np.ndarray:
    """Gradients scaled so that one eps bounds every reading.

    A probe read within its own bound ``eps_i`` bounds ``|g_i . w| <= 2 eps_i``, which is
    ``|(eps / eps_i) g_i . w| <= 2 eps``: Gamma, the cover, the certificate and the
    estimators take the scaled rows with the common ``eps`` and need no per-probe case
    (a probe with an unbounded ``eps_i`` becomes a zero row: it bounds nothing).

    Parameters
    ----------
    G : array_like, shape (k, d)
    eps : float
        The common bound.
    probe_eps : array_like, shape (k,), optional
        Each probe's bound (at least ``eps``); None or all equal to ``eps``: ``G`` itself.

    Examples
    --------
    >>> G = np.eye(2)
    >>> per_probe_rows(G, 0.025, [0.025, 0.05]).tolist()
    [[1.0, 0.0], [0.0, 0.5]]
    >>> per_probe_rows(G, 0.025, [0.025, 0.025]) is G
    True
    """
    if probe_eps is None:
        return G
    e = np.asarray(probe_eps, float).ravel()
    if len(e) != len(G) or bool((e == eps).all()):
        return G if len(e) == len(G) else _raise_rows(len(G), len(e))
    return np.asarray(G, float) * (float(eps) / e)[:, None]


def _raise_rows(k: int, m: int):
    raise ValueError(f"{k} gradient rows but {m} probe eps values")


def motion_bound(sigma: float, norm: str) -> float:
    """Largest motion of any part point over the sigma-ball of the weighted m-norm.

    A point at distance rho <= R from the centroid moves by at most
    ``|t| + rho |theta| <= |t| + R |theta|`` (exactly, since the chord
    ``2 rho sin(|theta|/2) <= rho |theta|``). Maximizing ``|t| + R |theta|`` over
    ``||(t_x, t_y, R theta)||_m <= sigma``:

    - m = 1: ``|t| <= |t_x| + |t_y|``, so the bound is ``sigma``;
    - m = 2: Cauchy-Schwarz on ``(|t|, R|theta|)`` gives ``sqrt(2) sigma``;
    - m = inf: ``|t| <= sqrt(2) sigma`` and ``R |theta| <= sigma``: ``(1 + sqrt(2)) sigma``.

    Each bound is attained, so it is the exact strip half-width for probe validity.

    Parameters
    ----------
    sigma : float
        Radius of the pose uncertainty ball (a length: rotation weighted by R).
    norm : {"1", "2", "inf"}
        Norm of the weighted pose metric.

    Returns
    -------
    float
        The largest distance any part point can move, in the units of sigma.

    Examples
    --------
    >>> round(motion_bound(0.5, "2"), 6)       # sqrt(2) sigma
    0.707107
    >>> motion_bound(0.5, "1"), round(motion_bound(0.5, "inf"), 6)   # (1 + sqrt(2)) sigma
    (0.5, 1.207107)
    """
    factor = {"1": 1.0, "2": math.sqrt(2.0), "inf": 1.0 + math.sqrt(2.0)}[parse_norm(norm)]
    return factor * float(sigma)


def _as_gradients(G: np.ndarray) -> np.ndarray:
    """G as a 2-D (k, d) array; a flat array is read as planar (d = 3) gradients."""
    G = np.asarray(G, float)
    return G if G.ndim == 2 else G.reshape(-1, 3)


def rank(G: np.ndarray) -> int:
    """Numerical rank of the (k, d) gradient matrix (d is needed for a bounded S).

    Singular values below ``1e-10`` of the largest count as zero.

    Parameters
    ----------
    G : array_like, shape (k, d)
        Weighted reading gradients; a flat array is read as planar (d = 3) rows.

    Returns
    -------
    int
        0 for no probes (or all-zero gradients).

    Examples
    --------
    >>> import numpy as np
    >>> rank(np.eye(3))
    3
    >>> rank([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # two parallel probes
    2
    >>> rank(np.zeros((0, 3)))
    0
    """
    G = _as_gradients(G)
    if len(G) == 0:
        return 0
    s = np.linalg.svd(G, compute_uv=False)
    return int((s > _RANK_RTOL * s[0]).sum()) if s[0] > 0 else 0


def _whiten(G: np.ndarray):
    """Return (U, A) with G A = U orthonormal, or None when G is rank deficient."""
    U, s, Vt = np.linalg.svd(G, full_matrices=False)
    if len(s) < G.shape[1] or s[-1] <= _RANK_RTOL * s[0]:
        return None
    return U, Vt.T / s


def _unit_vertices(U: np.ndarray) -> np.ndarray:
    """Vertices of {z : |U z| <= 1} for U with orthonormal columns (any dimension)."""
    if U.shape[1] == 1:
        # qhull needs two dimensions; in one, S is the interval of the strongest row.
        top = float(np.abs(U[:, 0]).max())
        return np.array([[1.0 / top], [-1.0 / top]])
    halfspaces = np.vstack(
        [np.hstack([U, -np.ones((len(U), 1))]), np.hstack([-U, -np.ones((len(U), 1))])]
    )
    try:
        return HalfspaceIntersection(halfspaces, np.zeros(U.shape[1])).intersections
    except (QhullError, ValueError):
        # Polar duality: a facet {a.x = b} of conv(+-u) is the vertex a / b of the set.
        hull = ConvexHull(np.vstack([U, -U]), qhull_options="QJ")
        eq = hull.equations
        return eq[:, :-1] / (-eq[:, -1:])


def vertices(G: np.ndarray, eps: float) -> np.ndarray | None:
    """Vertices of S = {w : |G w| <= 2 eps} in weighted coordinates.

    Parameters
    ----------
    G : array_like, shape (k, d)
        Weighted reading gradients (a flat array is read as planar d = 3 rows).
    eps : float
        Reading error bound.

    Returns
    -------
    numpy.ndarray of shape (V, d), or None when S is unbounded (rank(G) < d).

    Examples
    --------
    Three orthogonal unit gradients make S the cube ``|w_i| <= 2 eps``:

    >>> import numpy as np
    >>> v = vertices(np.eye(3), eps=0.5)
    >>> v.shape, sorted(np.abs(v).round(6).ravel().tolist()) == [1.0] * 24
    ((8, 3), True)
    >>> vertices(np.eye(3)[:2], eps=0.5) is None    # theta is unconstrained
    True
    """
    G = _as_gradients(G)
    if len(G) < G.shape[1]:
        return None
    white = _whiten(G)
    if white is None:
        return None
    U, A = white
    return 2.0 * float(eps) * (_unit_vertices(U) @ A.T)


def gamma(G: np.ndarray, eps: float, norm: str = "2") -> float:
    """Gamma(S): the largest m-norm of a displacement consistent with all readings.

    Parameters
    ----------
    G : array_like, shape (k, d)
        Weighted reading gradients of the probes (d = 3 for planar poses).
    eps : float
        Reading error bound.
    norm : {"1", "2", "inf"}
        Norm of the weighted pose metric.

    Returns
    -------
    float
        ``inf`` when the probes leave a direction unconstrained (rank < d).

    Examples
    --------
    Two probes along (0.6, +-0.8, 0) cut the corners of the cube ``|w_i| <= 1`` in the
    x-y plane, so Gamma drops from sqrt(3):

    >>> import numpy as np
    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0.6, -0.8, 0]])
    >>> round(gamma(G[:3], eps=0.5), 6), round(gamma(G, eps=0.5), 6)
    (1.732051, 1.5)
    >>> gamma(G, eps=0.5, norm="inf"), round(gamma(G, eps=0.5, norm="1"), 6)
    (1.0, 2.5)
    >>> gamma(G[:2], eps=0.5)
    inf
    """
    v = vertices(G, eps)
    if v is None:
        return math.inf
    return float(norm_values(v, norm).max())


def gamma_dual(G: np.ndarray, eps: float) -> float:
    """Gamma for the 2-norm from the dual: ``2 eps / r``, r the inradius of conv(+-g).

    This is the push-pull grasp quality of the probes' wrenches (thesis section 6);
    it must agree with :func:`gamma` for ``norm="2"``.

    Parameters
    ----------
    G : array_like, shape (k, d)
        Weighted reading gradients (a flat array is read as planar d = 3 rows).
    eps : float
        Reading error bound.

    Returns
    -------
    float
        ``inf`` when rank(G) < d (the origin is not interior to conv(+-g)).

    Examples
    --------
    >>> import numpy as np
    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0.6, -0.8, 0]])
    >>> round(gamma_dual(G, eps=0.5), 6), round(gamma(G, eps=0.5, norm="2"), 6)
    (1.5, 1.5)
    >>> round(gamma_dual(np.eye(3), eps=0.5), 6)    # inradius 1/sqrt(3) of the octahedron
    1.732051
    >>> gamma_dual(G[:2], eps=0.5)
    inf
    """
    G = _as_gradients(G)
    if rank(G) < G.shape[1]:
        return math.inf
    pts = np.vstack([G, -G])
    try:
        eq = ConvexHull(pts).equations
    except QhullError:
        eq = ConvexHull(pts, qhull_options="QJ").equations
    r = float((-eq[:, -1]).min())
    return 2.0 * float(eps) / r if r > 0 else math.inf


@dataclass(frozen=True)
class Witness:
    """An adversarial pose that the strategy cannot tell from the nominal one.

    Attributes
    ----------
    weighted : numpy.ndarray, shape (d,)
        The vertex of S attaining Gamma, as (x, y, R theta) for planar poses.
    displacement : numpy.ndarray, shape (d,)
        The same with rotations unweighted: (x, y, theta) in radians for planar poses.
    gamma : float
        Its m-norm, equal to Gamma(S).
    reading_offsets : numpy.ndarray, shape (k,)
        Readings minus the nominal readings that both the nominal pose and the
        witness pose explain within eps (in the linear model): ``G w / 2``.

    Examples
    --------
    :func:`witness` builds one; the readings offset by ``G w / 2`` are within eps of
    both the nominal readings (0) and the witness's (``G w``):

    >>> import numpy as np
    >>> wit = witness(np.eye(3), eps=0.5, radius=2.0, norm="inf")
    >>> float(wit.gamma), np.abs(wit.reading_offsets).tolist()
    (1.0, [0.5, 0.5, 0.5])
    >>> bool(np.allclose(np.abs(wit.weighted), 1.0))
    True
    """

    weighted: np.ndarray
    displacement: np.ndarray
    gamma: float
    reading_offsets: np.ndarray


#: Rotation coordinates (weighted by R) of the displacement spaces whose layout is fixed:
#: planar (x, y, R theta) and spatial (x, y, z, R theta_x, R theta_y, R theta_z).
_ROTATIONS = {3: (2,), 6: (3, 4, 5)}


def witness(
    G: np.ndarray,
    eps: float,
    radius: float,
    norm: str = "2",
    rotations: Sequence[int] | None = None,
) -> Witness:
    """The vertex of S that attains Gamma, and readings consistent with it and nominal.

    Parameters
    ----------
    G : array_like, shape (k, d)
    eps, radius : float
    norm : {"1", "2", "inf"}
    rotations : sequence of int, optional
        Coordinates weighted by the radius (divided by it in ``displacement``). Default:
        ``(2,)`` for d = 3, ``(3, 4, 5)`` for d = 6; required for any other d.

    Raises
    ------
    ValueError
        When S is unbounded (no finite witness exists), or ``rotations`` is needed.

    Examples
    --------
    >>> import numpy as np
    >>> wit = witness(np.eye(3), eps=0.5, radius=2.0, norm="inf")
    >>> float(wit.gamma), [abs(float(x)) for x in wit.displacement]
    (1.0, [1.0, 1.0, 0.5])
    """
    G = _as_gradients(G)
    d = G.shape[1]
    if rotations is None:
        if d not in _ROTATIONS:
            raise ValueError(f"say which of the {d} coordinates are rotations (rotations=...)")
        rotations = _ROTATIONS[d]
    v = vertices(G, eps)
    if v is None:
        raise ValueError("the probes leave a direction unconstrained: Gamma is infinite")
    norms = norm_values(v, norm)
    w = v[int(np.argmax(norms))]
    disp = w.copy()
    disp[list(rotations)] /= radius
    return Witness(w, disp, float(norms.max()), G @ w / 2.0)
