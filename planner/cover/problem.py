"""The cover problem shared by every method: candidates, ranges, certificates, results.

A cover is certified exactly by a hull of its own gradients (:meth:`CoverProblem.violations`);
everything here is generic in the dimension d of the gradients (3 for planar poses).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.core.displacement import norm_values, parse_norm, vertices
from planner.cover.large import Cut, cut_gamma, is_large
from planner.cover.separate import _SLACK
from planner.errors import PlanError

__all__ = [
    "CoverProblem",
    "CoverResult",
    "hit_columns",
    "hit_rows",
]


class CoverProblem:
    """Candidate gradients, grouped into elements, with the quality to certify.

    Parameters
    ----------
    G : array_like, shape (n, d)
        Weighted reading gradients of all candidate probes (d = 3 for planar poses).
    eps : float
        Reading error bound.
    norm : {"1", "2", "inf"}
    groups : sequence of sequences of int, optional
        Probe indices chosen together (all or none). Default: each probe alone. Every
        probe must belong to exactly one group.
    costs : array_like, optional
        Cost per element (default 1).

    Examples
    --------
    >>> import numpy as np
    >>> p = CoverProblem(np.eye(4), eps=0.5)
    >>> p.dim, p.n_elements, float(p.gamma_all)
    (4, 4, 2.0)
    """

    def __init__(
        self,
        G: np.ndarray,
        eps: float,
        norm: str = "2",
        groups: Sequence[Sequence[int]] | None = None,
        costs: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        G = np.asarray(G, float)
        if G.ndim == 1 and G.size:
            G = G[None, :]  # one gradient
        if G.ndim != 2 or G.shape[1] == 0:
            raise PlanError(f"gradients must be an (n, d) array, got shape {G.shape}")
        if not np.isfinite(G).all():
            raise PlanError("gradients must be finite numbers")
        self.G = G
        self.dim = int(G.shape[1])
        self.eps = float(eps)
        if not (self.eps > 0 and math.isfinite(self.eps)):
            raise PlanError(f"eps must be a positive number, got {eps}")
        self.norm = parse_norm(norm)
        n = len(self.G)
        if groups is None:
            # One row per probe: groups[e] is array([e]) as for explicit groups, without
            # building n small arrays (0.1-0.3 s at 2 x 10^4 candidates).
            self.groups = np.arange(n)[:, None]
            self._order = None
        else:
            self.groups = [np.asarray(g, int).ravel() for g in groups]
            flat = np.concatenate(self.groups) if self.groups else np.zeros(0, int)
            if len(flat) != n or (np.sort(flat) != np.arange(n)).any():
                raise PlanError("groups must partition the candidate probes (each exactly once)")
            self._order = flat
            self._starts = np.cumsum([0] + [len(g) for g in self.groups[:-1]])
        self.n_elements = len(self.groups)
        if self._order is None:
            self.sizes = np.ones(n, int)
        else:
            self.sizes = np.array([len(g) for g in self.groups])
        if costs is None:
            self.costs = np.ones(self.n_elements)
        else:
            self.costs = np.asarray(costs, float).ravel()
            if self.costs.shape != (self.n_elements,) or not (self.costs > 0).all():
                raise PlanError(
                    f"costs must be {self.n_elements} positive numbers, one per element"
                )
        self.unit_costs = bool((self.costs == 1).all())
        self._vertices_all: np.ndarray | None = None
        self._vertices_done = False
        self._G32: np.ndarray | None = None
        self._cut: Cut | None = None
        # Gamma_all where it is known without a hull (a pool holding the core, restrict).
        self._known_gamma: float | None = None

    @property
    def min_elements(self) -> int:
        """Fewest elements that can bound S: d single probes, or one group."""
        return 1 if self._order is not None else self.dim

    @property
    def vertices_all(self) -> np.ndarray | None:
        """Vertices of S for every candidate (None when unbounded), computed once."""
        if not self._vertices_done:
            self._vertices_all = vertices(self.G, self.eps)
            self._vertices_done = True
        return self._vertices_all

    @property
    def large(self) -> bool:
        """True above :data:`planner.cover.large.LARGE_ABOVE` probes (fewer in 5 or more
        dimensions, :func:`planner.cover.large.is_large`): Gamma_all and the seed
        directions then come from cutting planes, not a hull of every candidate."""
        return is_large(len(self.G), self.dim)

    @property
    def cut(self) -> Cut:
        """Gamma_all by cutting planes, with its core rows (computed once)."""
        if self._cut is None:
            self._cut = cut_gamma(self.G, self.eps, self.norm)
        return self._cut

    @property
    def gamma_all(self) -> float:
        """Gamma of the full candidate set: the best any subset can reach."""
        if self._known_gamma is not None:
            return self._known_gamma
        if self.large:
            return self.cut.gamma
        v = self.vertices_all
        return math.inf if v is None else float(norm_values(v, self.norm).max())

    @property
    def core_elements(self) -> np.ndarray:
        """Elements holding the cutting-plane core: together they reach Gamma_all."""
        core = self.cut.core
        if self._order is None:
            return core
        owner = np.empty(len(self.G), int)
        owner[self._order] = np.repeat(np.arange(self.n_elements), self.sizes)
        return np.unique(owner[core])

    def probes_of(self, elements: np.ndarray) -> np.ndarray:
        """Sorted probe indices of a set of elements."""
        elements = np.asarray(elements, int)
        if self._order is None:
            return np.sort(elements)
        if not elements.size:
            return np.zeros(0, int)
        return np.sort(np.concatenate([self.groups[e] for e in elements]))

    def gamma(self, elements: np.ndarray) -> float:
        """Gamma of the probes in ``elements``."""
        v = vertices(self.G[self.probes_of(elements)], self.eps)
        return math.inf if v is None else float(norm_values(v, self.norm).max())

    def hits(self, w: np.ndarray, rho: float) -> np.ndarray:
        """Elements hitting direction ``w``: ``max_k |g_k . w| >= rho``, as a mask.

        In float32: bg uses these ranges only to steer its weights (every cover is
        certified in float64 by hull), and half the memory traffic is most of its cost.
        """
        if self._order is not None:
            return self.strength(w)[:, 0] >= rho
        if self._G32 is None:
            self._G32 = self.G.astype(np.float32)
        return np.abs(self._G32 @ np.asarray(w, np.float32)) >= np.float32(rho)

    def strength(self, W: np.ndarray) -> np.ndarray:
        """``max_{k in element} |g_k . w|`` for each element and direction, shape (n_el, m)."""
        W = np.atleast_2d(np.asarray(W, float))
        a = np.abs(self.G @ W.T)
        if self._order is None:
            return a
        return np.maximum.reduceat(a[self._order], self._starts, axis=0)

    def strength_rows(self, W: np.ndarray, dtype: type = np.float64) -> np.ndarray:
        """:meth:`strength` transposed, shape (m, n_el): one contiguous row per direction.

        ``W @ G.T`` keeps each direction's products contiguous, so per-direction
        reductions (argmax, top-k, thresholds) stream through memory; at 2 x 10^5
        candidates this is several times faster than reducing down the columns of
        ``G @ W.T``. ``dtype=np.float32`` halves the traffic where the strengths only
        steer (pools); bounds and certificates use float64.
        """
        W = np.atleast_2d(np.asarray(W, float))
        if self._order is not None:
            return np.ascontiguousarray(self.strength(W).T, dtype=dtype)
        if dtype == np.float32:
            if self._G32 is None:
                self._G32 = self.G.astype(np.float32)
            return np.abs(W.astype(np.float32) @ self._G32.T)
        return np.abs(W @ self.G.T)

    def strength_of(self, elements: np.ndarray, W: np.ndarray) -> np.ndarray:
        """:meth:`strength` restricted to ``elements`` (rows in their order), O(|elements|)."""
        elements = np.asarray(elements, int)
        W = np.atleast_2d(np.asarray(W, float))
        if self._order is None:
            return np.abs(self.G[elements] @ W.T)
        return np.array(
            [np.abs(self.G[self.groups[e]] @ W.T).max(axis=0) for e in elements]
        ).reshape(len(elements), len(W))

    def violations(
        self, elements: np.ndarray, target: float, most: int | None = None
    ) -> tuple[np.ndarray, float]:
        """Directions that ``elements`` leave unhit at ``target``, most violated first.

        Returns
        -------
        directions : numpy.ndarray, shape (m, d)
            Unit directions in the m-norm; empty when the cover is certified.
        gamma : float
            Gamma of the elements (inf when S is unbounded).
        """
        Gs = self.G[self.probes_of(elements)]
        v = vertices(Gs, self.eps) if len(Gs) >= self.dim else None
        if v is None:
            return self._null_directions(Gs), math.inf
        norms = norm_values(v, self.norm)
        g = float(norms.max())
        bad = np.flatnonzero(norms > target * (1.0 + _SLACK))
        if not bad.size:
            return np.zeros((0, self.dim)), g
        bad = bad[np.argsort(-norms[bad], kind="stable")]
        # v and -v are both vertices of the symmetric S and define the same range.
        bad = bad[: 2 * most] if most else bad
        dirs = v[bad] / norms[bad, None]
        return _drop_antipodes(dirs)[: most or None], g

    def _null_directions(self, Gs: np.ndarray) -> np.ndarray:
        """Unit directions that ``Gs`` leaves unconstrained (S unbounded along them)."""
        d = self.dim
        if len(Gs) == 0:
            null = np.eye(d)
        else:
            _, s, Vt = np.linalg.svd(Gs, full_matrices=True)
            s = np.concatenate([s, np.zeros(d - len(s))])
            null = Vt[s <= 1e-10 * max(s[0], 1e-300)]
        return null / norm_values(null, self.norm)[:, None]


def _drop_antipodes(dirs: np.ndarray) -> np.ndarray:
    """Keep one of each +-pair of directions (they define the same range), first kept."""
    if len(dirs) < 2:
        return dirs
    # Pairwise test vectorized (callers pass at most a few hundred directions); the
    # scan over rows stays sequential because a kept direction masks later ones.
    anti = (np.abs(dirs[:, None, :] + dirs[None, :, :]).max(axis=2) <= 1e-9).tolist()
    keep: list[int] = []
    for i in range(len(dirs)):
        row = anti[i]
        if not any(row[j] for j in keep):
            keep.append(i)
    return dirs[keep]


def hit_columns(
    problem: CoverProblem, W: np.ndarray, rho: float
) -> Iterator[tuple[slice, np.ndarray]]:
    """Hit masks of the directions ``W`` in column blocks: (block, mask n_elements x block).

    Blocks keep the float64 products near 2**23 entries whatever n, so memory stays
    O(n) (no whole hit matrix). The masks are views of row-major (block, n) masks
    (:meth:`CoverProblem.strength_rows`), which stream through memory.

    Parameters
    ----------
    problem : CoverProblem
    W : array_like, shape (m, d)
        Directions (ranges).
    rho : float
        Hitting threshold, ``2 eps / target``.

    Yields
    ------
    block : slice
        The directions (rows of W) of this block.
    mask : numpy.ndarray of bool, shape (n_elements, block size)
        ``mask[e, j]``: element e hits direction ``W[block][j]``.

    Examples
    --------
    >>> import numpy as np
    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0.6, -0.8, 0]])
    >>> p = CoverProblem(G, eps=0.5)
    >>> [(b, m.shape) for b, m in hit_columns(p, [[1.0, 0, 0], [0, 0, 1.0]], 0.5)]
    [(slice(0, 2, None), (5, 2))]
    >>> next(hit_columns(p, [[1.0, 0, 0], [0, 0, 1.0]], 0.5))[1].tolist()
    [[True, False], [False, False], [False, True], [True, False], [True, False]]
    """
    for block, rows in hit_rows(problem, W, rho):
        yield block, rows.T


def hit_rows(
    problem: CoverProblem, W: np.ndarray, rho: float
) -> Iterator[tuple[slice, np.ndarray]]:
    """Hit masks of the directions ``W`` in row blocks: (block, mask block x n_elements).

    Element e hits direction w when ``max_{k in e} |g_k . w| >= rho``. Blocks keep the
    products near 2**23 entries, as in :func:`hit_columns`.

    Parameters
    ----------
    problem : CoverProblem
    W : array_like, shape (m, d)
        Directions (ranges).
    rho : float
        Hitting threshold, ``2 eps / target``.

    Yields
    ------
    block : slice
        The directions (rows of W) of this block.
    mask : numpy.ndarray of bool, shape (block size, n_elements)

    Examples
    --------
    Along x, the probes with gradients (1, 0, 0) and (0.6, +-0.8, 0) reach 0.5:

    >>> import numpy as np
    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0.6, -0.8, 0]])
    >>> p = CoverProblem(G, eps=0.5)
    >>> [(b, m.tolist()) for b, m in hit_rows(p, [[1.0, 0, 0]], 0.5)]
    [(slice(0, 1, None), [[True, False, False, True, True]])]
    >>> next(hit_rows(p, [[1.0, 0, 0]], 0.7))[1].tolist()
    [[True, False, False, False, False]]
    """
    W = np.atleast_2d(np.asarray(W, float))
    step = max(1, (1 << 23) // max(1, len(problem.G)))
    for start in range(0, len(W), step):
        block = slice(start, min(start + step, len(W)))
        yield block, problem.strength_rows(W[block]) >= rho


@dataclass
class CoverResult:
    """A certified cover.

    Attributes
    ----------
    elements : numpy.ndarray of int
        Chosen elements (sorted).
    probes : numpy.ndarray of int
        Their probe indices (sorted).
    gamma : float
        Gamma(S) of the chosen probes, certified by hull.
    cost : float
        Total cost of the elements.
    method : str
        Which algorithm produced it.
    lower_bound : float or None
        Proven lower bound on the optimal count (or cost), where known.
    optimal : bool
        True when proven optimal.
    elapsed_s : float
    rounds : int
        Reweighting rounds (bg), lazy row rounds (exact) or refinement rounds (greedy).
    notes : list of str
        What the method wants said (a pool, a time limit, auto's runs).
    directions : numpy.ndarray, shape (m, d), or None
        Ranges (unit directions) discovered on the way: seeds for an LP bound or a MILP.
    bracket : (float, float) or None
        For fixed-k searches: a proven lower bound on the best Gamma, and the Gamma found.
    pool : numpy.ndarray of int or None
        Elements a large problem was solved on (auto's pool), where one was used.
    timed_out : bool
        True when the wall-clock time limit (the user's safety net) cut the work short;
        the notes say where.

    Examples
    --------
    Every method returns one (:func:`planner.cover.solve`); on the t-slot's candidates:

    >>> from planner.cover import solve
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> r = solve(p, 1.1 * p.gamma_all, method="exact")
    >>> r.method, r.count, r.cost, float(r.lower_bound), r.optimal
    ('exact', 3, 3.0, 3.0, True)
    >>> bool(p.gamma_all <= r.gamma <= 1.1 * p.gamma_all), r.probes.tolist() == r.elements.tolist()
    (True, True)
    """

    elements: np.ndarray
    probes: np.ndarray
    gamma: float
    cost: float
    method: str
    lower_bound: float | None = None
    optimal: bool = False
    elapsed_s: float = 0.0
    rounds: int = 0
    notes: list[str] = field(default_factory=list)
    directions: np.ndarray | None = field(default=None, repr=False)
    bracket: tuple[float, float] | None = None
    #: Elements a large problem was solved on (auto's pool), where one was used.
    pool: np.ndarray | None = field(default=None, repr=False)
    timed_out: bool = False

    @property
    def count(self) -> int:
        """Number of probes chosen."""
        return len(self.probes)


def _unreachable(problem: CoverProblem, target: float) -> PlanError:
    return PlanError(
        f"target Gamma {target:.6g} is unreachable: the best reachable Gamma with all "
        f"{len(problem.G)} candidates is {problem.gamma_all:.6g}"
    )


def _result(
    problem: CoverProblem, elements: np.ndarray, method: str, t0: float, target: float, **kw
) -> CoverResult:
    """A CoverResult for ``elements``, certified here (a failure is a bug, not bad input)."""
    elements = np.unique(np.asarray(elements, int))
    dirs, g = problem.violations(elements, target, most=1)
    if len(dirs):  # pragma: no cover - every caller certifies first
        raise AssertionError(f"{method} produced an uncertified cover")
    return CoverResult(
        elements,
        problem.probes_of(elements),
        g,
        float(problem.costs[elements].sum()),
        method,
        elapsed_s=time.perf_counter() - t0,
        **kw,
    )


#: Targets above this multiple of Gamma_all are met by the same covers as this one: the
#: hitting threshold 2 eps / target would otherwise sink into floating-point noise, where
#: an unconstrained direction looks hit and the search never ends.
MAX_TARGET_FACTOR = 1e6


def _check_target(problem: CoverProblem, target: float) -> tuple[float, float]:
    """Validate ``target``; return it (capped, see :data:`MAX_TARGET_FACTOR`) and rho.

    A cover certified for the capped target also meets the requested one.
    """
    if not (target > 0) or not math.isfinite(target):
        raise PlanError(f"target Gamma must be a positive number, got {target}")
    if not math.isfinite(problem.gamma_all):
        raise PlanError("the candidates leave a direction unconstrained: Gamma is infinite")
    if target < problem.gamma_all * (1.0 - _SLACK):
        raise _unreachable(problem, target)
    target = min(float(target), MAX_TARGET_FACTOR * problem.gamma_all)
    return target, 2.0 * problem.eps / target


def _seed_directions(problem: CoverProblem, limit: int = 256) -> np.ndarray:
    """Hard directions to start from: the vertices of S for all candidates, plus axes."""
    eye = np.eye(problem.dim)
    axes = eye / norm_values(eye, problem.norm)[:, None]
    # Large sets: the hardest vertices of the cutting-plane core's polytope (they
    # bound S from outside; any unit direction is a valid range).
    v = problem.cut.vertices if problem.large else problem.vertices_all
    if v is None:
        return axes
    norms = norm_values(v, problem.norm)
    top = np.argsort(-norms, kind="stable")[: 2 * limit]
    dirs = np.vstack([v[top] / norms[top, None], axes])
    return _drop_antipodes(dirs)[:limit]
