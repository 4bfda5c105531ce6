"""Large candidate sets: Gamma_all by cutting planes, and the strongest-candidate pool.

One hull of 10^5 candidates' +-gradients costs seconds, and the default plan must stay
near that cost (issue 12). Two things here avoid the full hull:

- :func:`cut_gamma` finds ``Gamma_all = max_{w in S} ||w||_m`` exactly by cutting
  planes. For any subset C of the rows, S is inside S_C, so ``Gamma(S) <= Gamma(S_C)``;
  when the vertex v of S_C attaining ``Gamma(S_C)`` satisfies every row, v is in S and
  ``Gamma(S) = ||v||_m``. Otherwise the rows v violates most are added and S_C
  shrinks. Each round is one (n, B) product and a hull of the few rows in C, so the
  cost is a few passes over the candidates instead of a hull of all of them. The
  rows it keeps (the *core*) already reach Gamma_all.
- :func:`top_per_direction`: the few strongest elements along each hard direction;
  with the core, the pool that ``auto`` solves large problems on. Any cover of the
  pool is a cover of the whole problem with the same Gamma (certification uses only
  the chosen gradients), and the pool reaches every target the whole set reaches,
  because it holds the core.

Everything is generic in the dimension d.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from planner.core.displacement import norm_values, vertices

__all__ = ["Cut", "cut_gamma", "top_per_direction", "LARGE_ABOVE", "LARGE_ABOVE_6D", "is_large"]

#: Probes above which Gamma_all and the seed directions come from :func:`cut_gamma`
#: rather than a hull of every candidate (measured: the full hull is 0.3-0.6 s at
#: 2 x 10^4 candidates and 5-10 s at 2 x 10^5; below a few thousand it is milliseconds,
#: and keeping it there leaves every small plan exactly as it was).
LARGE_ABOVE = 4000

#: The same threshold in five or more dimensions, where qhull's cost grows with the
#: number of facets (measured on pybullet_data's differential carrier, 1261 spatial
#: candidates: the full 6-D hull took about 187 s, the cutting planes 0.8 s).
LARGE_ABOVE_6D = 200


def is_large(n: int, dim: int) -> bool:
    """True when ``n`` candidates in ``dim`` dimensions take the cutting-plane path.

    Examples
    --------
    >>> is_large(1000, 3), is_large(1000, 6), is_large(5000, 3)
    (False, True, True)
    """
    return n > (LARGE_ABOVE_6D if dim >= 5 else LARGE_ABOVE)


# Vertices of S_C checked against every row per round, and rounds at most (measured:
# 5-40 rounds on random, gear and wavy outlines of 10^4-10^6 candidates).
_BATCH = 32
_MAX_ROUNDS = 500
# A vertex satisfying every row within this relative slack counts as inside S; the
# Gamma returned is then an upper bound within this factor of the exact one.
_TOL = 1e-10
# Dimensions from which cut_gamma grows one incremental hull instead of a fresh hull per
# round (in the plane a fresh hull of the core costs well under a millisecond).
_INCREMENTAL_MIN_DIM = 5
# Bytes of products per block (keeps memory O(n) whatever the directions), and the
# smaller blocks of the row-wise argmax, which stay in cache.
_BLOCK = 1 << 24
_CACHE_BLOCK = 1 << 20


@dataclass(frozen=True)
class Cut:
    """What :func:`cut_gamma` found.

    Attributes
    ----------
    gamma : float
        Gamma_all (inf when S is unbounded).
    core : numpy.ndarray of int
        Rows (probe indices) whose polytope has the same Gamma.
    vertices : numpy.ndarray, shape (V, d)
        Vertices of the core's polytope (a superset of S), hardest first.
    rounds : int
        Cutting-plane rounds taken.

    Examples
    --------
    Two probes along (0.6, +-0.8, 0) cut the cube's corners; every row is in the core:

    >>> import numpy as np
    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0.6, -0.8, 0]])
    >>> cut = cut_gamma(G, 0.5, "2")
    >>> round(cut.gamma, 6), cut.core.tolist(), cut.vertices.shape[1]
    (1.5, [0, 1, 2, 3, 4], 3)
    """

    gamma: float
    core: np.ndarray
    vertices: np.ndarray
    rounds: int


def _spread(d: int) -> np.ndarray:
    """Fixed start directions: the 2d axes and 8d seeded ones (deterministic)."""
    rng = np.random.default_rng(12345)
    extra = rng.normal(size=(8 * d, d))
    return np.vstack([np.eye(d), extra / np.linalg.norm(extra, axis=1, keepdims=True)])


def _argmax_abs(G: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each direction (row of W): the row of G with the largest ``|g . w|``, and it.

    Products are formed as ``W @ G_block.T`` so that each direction's values are
    contiguous and the argmax streams through them.
    """
    W = np.atleast_2d(W)
    best = np.zeros(len(W), np.intp)
    val = np.full(len(W), -1.0)
    # Blocks small enough to stay in cache: measured 5x faster than one (m, n) product.
    step = max(1, _CACHE_BLOCK // (8 * max(1, len(W))))
    idx = np.arange(len(W))
    for start in range(0, len(G), step):
        a = W @ G[start : start + step].T
        np.abs(a, out=a)
        i = np.argmax(a, axis=1)
        v = a[idx, i]
        better = v > val
        best[better], val[better] = i[better] + start, v[better]
    return best, val


def cut_gamma(G: np.ndarray, eps: float, norm: str) -> Cut:
    """Gamma_all of the rows of G by cutting planes (exact to a relative 1e-10).

    Parameters
    ----------
    G : array_like, shape (n, d)
    eps : float
    norm : {"1", "2", "inf"}

    Examples
    --------
    >>> import numpy as np
    >>> from planner.core.displacement import gamma
    >>> G = np.random.default_rng(0).normal(size=(5000, 3))
    >>> cut = cut_gamma(G, 0.01, "2")
    >>> bool(abs(cut.gamma / gamma(G, 0.01, "2") - 1) < 1e-9), len(cut.core) < 200
    (True, True)
    """
    G = np.asarray(G, float)
    n, d = G.shape
    limit = 2.0 * float(eps) * (1.0 + _TOL)
    core = np.unique(_argmax_abs(G, _spread(d))[0])
    rounds = 0
    inc = _Incremental(G, eps) if d >= _INCREMENTAL_MIN_DIM else None
    final = False  # True once the round's vertices come from a fresh whitened hull
    while True:
        rounds += 1
        v = None
        if inc is not None and not final:
            v = inc.vertices(core)
        if v is None:
            final = inc is not None
            v = vertices(G[core], eps) if len(core) >= d else None
        if v is None:
            # S_C unbounded: add the strongest rows along its free directions.
            _, s, Vt = np.linalg.svd(G[core], full_matrices=True)
            s = np.concatenate([s, np.zeros(d - len(s))])
            free = Vt[s <= 1e-10 * max(float(s[0]) if len(s) else 0.0, 1e-300)]
            rows, val = _argmax_abs(G, free)
            # A free direction of the core that every row meets at rounding level is a
            # null direction of G itself (found by review: a rank-deficient G looped
            # here forever, re-adding rows already in the core).
            scale = float(np.abs(G).max()) if G.size else 0.0
            seen = val > 1e-12 * max(scale, 1e-300)
            new = np.setdiff1d(rows[seen], core)
            if not len(new) or rounds >= _MAX_ROUNDS:
                return Cut(np.inf, core, np.zeros((0, d)), rounds)
            core = np.union1d(core, new)
            continue
        norms = norm_values(v, norm)
        order = np.argsort(-norms, kind="stable")
        v, norms = v[order], norms[order]
        top = v[:_BATCH]
        rows, val = _argmax_abs(G, top)
        bad = val > limit
        if not bad[0] and inc is not None and not final:
            # The incremental hull says done: confirm on a fresh whitened hull of the
            # same rows, so Gamma_all comes from the same computation as without it.
            final = True
            continue
        if not bad[0] or rounds >= _MAX_ROUNDS:
            # The hardest vertex of S_C lies in S: Gamma(S) = its norm. (At the round
            # limit, ||v|| is still a valid upper bound on Gamma(S).)
            return Cut(float(norms[0]), core, v, rounds)
        core = np.union1d(core, rows[bad])
        final = False


class _Incremental:
    """Vertices of S_C for a growing core C from one incremental qhull (5+ dimensions).

    The rows are whitened once, by the first full-rank core (its SVD), and each round
    only adds the new rows' +-points to the hull of conv(+-g) (qhull's ``add_points``):
    in 6-D a fresh hull of the ring gear's 99-row core has 34,000 vertices and costs
    0.35 s, the incremental rounds together about a third of the fresh ones. Any qhull
    failure, or a singular first core, switches the caller back to fresh hulls (None).
    """

    def __init__(self, G: np.ndarray, eps: float) -> None:
        self.G, self.eps = G, float(eps)
        self.hull: ConvexHull | None = None
        self.rows: np.ndarray = np.zeros(0, int)
        self.A: np.ndarray | None = None
        self.failed = False

    def vertices(self, core: np.ndarray) -> np.ndarray | None:
        if self.failed or len(core) < self.G.shape[1]:
            return None
        try:
            if self.hull is None:
                _, s, Vt = np.linalg.svd(self.G[core], full_matrices=False)
                if s[-1] <= 1e-10 * s[0]:
                    return None  # not yet full rank: fresh hulls decide unboundedness
                self.A = Vt.T / s
                U = self.G[core] @ self.A
                self.hull = ConvexHull(np.vstack([U, -U]), incremental=True)
            else:
                new = np.setdiff1d(core, self.rows)
                if len(new):
                    U = self.G[new] @ self.A
                    self.hull.add_points(np.vstack([U, -U]))
            self.rows = np.asarray(core, int)
            eq = self.hull.equations
            with np.errstate(divide="raise", invalid="raise", over="raise"):
                z = eq[:, :-1] / (-eq[:, -1:])
            return 2.0 * self.eps * (z @ self.A.T)
        except (QhullError, ValueError, FloatingPointError):
            self.failed = True
            return None


def top_per_direction(strength_rows, n: int, W: np.ndarray, per_row: int) -> np.ndarray:
    """The ``per_row`` largest elements of each direction, by a blockwise strength.

    ``strength_rows(W_block)`` returns the (m_block, n) strengths, one contiguous row
    per direction; selecting along rows is ~10x faster than ``argpartition`` down the
    columns of an (n, m) array (measured at n = 2 x 10^5).

    Parameters
    ----------
    strength_rows : callable
        ``strength_rows(W_block)`` -> array of shape (m_block, n), e.g.
        :meth:`planner.cover.problem.CoverProblem.strength_rows`.
    n : int
        Number of elements.
    W : array_like, shape (m, d)
        Directions.
    per_row : int
        Elements kept per direction (all of them when ``per_row >= n``).

    Returns
    -------
    numpy.ndarray of int
        The union of the kept elements, sorted. Ties are broken arbitrarily.

    Examples
    --------
    >>> import numpy as np
    >>> from planner.cover.problem import CoverProblem
    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0.6, -0.8, 0]])
    >>> p = CoverProblem(G, eps=0.5)
    >>> W = np.array([[0.8, 0.6, 0.0], [0.0, 0.0, 1.0]])
    >>> top_per_direction(p.strength_rows, len(G), W, 1).tolist()   # 0.96 and 1.0
    [2, 3]
    >>> top_per_direction(p.strength_rows, len(G), W[:1], 2).tolist()   # 0.96, 0.8
    [0, 3]
    """
    W = np.atleast_2d(W)
    keep = []
    step = max(1, _BLOCK // (4 * max(1, n)))
    t = min(per_row, n)
    for start in range(0, len(W), step):
        s = strength_rows(W[start : start + step])
        keep.append(np.argpartition(-s, t - 1, axis=1)[:, :t].ravel())
    return np.unique(np.concatenate(keep)) if keep else np.zeros(0, int)
