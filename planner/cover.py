"""Selecting near-minimal probe subsets: convex set cover solved as a hitting set.

A subset C of candidates meets a target Gamma* when ``Gamma(S_C) <= Gamma*``. By
homogeneity that holds iff every unit direction w (in the m-norm) is *hit*:

    max_{k in C} |g_k . w| >= rho,   rho = 2 eps / Gamma*,

so C is a hitting set of the ranges ``R_w = {k : |g_k . w| >= rho}`` (thesis section
7; a probe's +-g pair is one element). The range space is infinite, but a violated
range is found exactly: a vertex v of S_C with ``||v||_m > Gamma*`` gives the
direction ``w = v / ||v||_m``, which no member of C hits. Every cover returned here is
certified that way, by a hull of its own gradients, never by a direction grid.

Methods
-------
``bg``
    Bronnimann-Goodrich iterative reweighting: draw a weighted net of the guessed size
    c; while some range misses it, double the weights of that range's elements; grow c
    when the rounds allowed for it run out. After a success, search downward (nets one
    smaller, from the concentrated weights), then take the smallest certified subset
    of the final net. Each round is linear in n (vectorized); the net-local steps do not
    depend on n.
``greedy``
    Classic greedy set cover over the ranges discovered so far, refined lazily.
``exact``
    Minimum count (or cost) by MILP (HiGHS), with one covering row per direction,
    rows generated lazily from the hull of each solution. Stops at a time limit
    with its best certified cover and the proven lower bound.

Elements may be groups of probes chosen all-or-none (a scanning beam array), and may
carry costs; greedy and exact minimize total cost, bg uses costs as tie-breakers.

Examples
--------
>>> import numpy as np
>>> from planner.cover import CoverProblem, solve
>>> G = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.7, 0.7, 0]], float)
>>> problem = CoverProblem(G, eps=0.5)
>>> result = solve(problem, problem.gamma_all * 1.01, method="exact")
>>> result.elements.tolist(), result.optimal
([0, 1, 2, 3], True)
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import csr_matrix

from planner.displacement import gamma as _gamma
from planner.displacement import norm_values, parse_norm, vertices
from planner.errors import PlanError

__all__ = [
    "CoverProblem",
    "CoverResult",
    "METHODS",
    "EXACT_LIMIT",
    "solve",
    "bronnimann_goodrich",
    "greedy",
    "exact",
    "best_with_k",
    "smallest_subcover",
]

METHODS = ("bg", "greedy", "exact", "auto")
#: Elements up to which ``auto`` also runs the exact MILP.
EXACT_LIMIT = 1000
# Relative slack when comparing Gamma against its target (floating-point hulls).
_SLACK = 1e-9


class CoverProblem:
    """Candidate gradients, grouped into elements, with the quality to certify.

    Parameters
    ----------
    G : array_like, shape (n, 3)
        Weighted reading gradients of all candidate probes.
    eps : float
        Reading error bound.
    norm : {"1", "2", "inf"}
    groups : sequence of sequences of int, optional
        Probe indices chosen together (all or none). Default: each probe alone. Every
        probe must belong to exactly one group.
    costs : array_like, optional
        Cost per element (default 1).
    """

    def __init__(
        self,
        G: np.ndarray,
        eps: float,
        norm: str = "2",
        groups: Sequence[Sequence[int]] | None = None,
        costs: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        self.G = np.asarray(G, float).reshape(-1, 3)
        self.eps = float(eps)
        self.norm = parse_norm(norm)
        n = len(self.G)
        if groups is None:
            self.groups = [np.array([k]) for k in range(n)]
            self._order = None
        else:
            self.groups = [np.asarray(g, int).ravel() for g in groups]
            flat = np.concatenate(self.groups) if self.groups else np.zeros(0, int)
            if len(flat) != n or (np.sort(flat) != np.arange(n)).any():
                raise PlanError("groups must partition the candidate probes (each exactly once)")
            self._order = flat
            self._starts = np.cumsum([0] + [len(g) for g in self.groups[:-1]])
        self.n_elements = len(self.groups)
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
        self._gamma_all: float | None = None
        self._G32: np.ndarray | None = None

    @property
    def gamma_all(self) -> float:
        """Gamma of the full candidate set: the best any subset can reach."""
        if self._gamma_all is None:
            self._gamma_all = _gamma(self.G, self.eps, self.norm)
        return self._gamma_all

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
        return _gamma(self.G[self.probes_of(elements)], self.eps, self.norm)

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

    def violations(self, elements: np.ndarray, target: float, most: int | None = None):
        """Directions that ``elements`` leave unhit at ``target``, most violated first.

        Returns
        -------
        directions : numpy.ndarray, shape (m, 3)
            Unit directions in the m-norm; empty when the cover is certified.
        gamma : float
            Gamma of the elements (inf when S is unbounded).
        """
        Gs = self.G[self.probes_of(elements)]
        v = vertices(Gs, self.eps) if len(Gs) >= 3 else None
        if v is None:
            # S is unbounded: null directions of Gs hit nothing.
            if len(Gs) == 0:
                null = np.eye(3)
            else:
                _, s, Vt = np.linalg.svd(Gs, full_matrices=True)
                s = np.concatenate([s, np.zeros(3 - len(s))])
                null = Vt[s <= 1e-10 * max(s[0], 1e-300)]
            return null / norm_values(null, self.norm)[:, None], math.inf
        norms = norm_values(v, self.norm)
        g = float(norms.max())
        bad = np.flatnonzero(norms > target * (1.0 + _SLACK))
        if not bad.size:
            return np.zeros((0, 3)), g
        bad = bad[np.argsort(-norms[bad], kind="stable")]
        # v and -v are both vertices of the symmetric S and define the same range.
        bad = bad[: 2 * most] if most else bad
        dirs = v[bad] / norms[bad, None]
        return _drop_antipodes(dirs)[: most or None], g


def _drop_antipodes(dirs: np.ndarray) -> np.ndarray:
    if len(dirs) < 2:
        return dirs
    keep = [0]
    for i in range(1, len(dirs)):
        if all(np.abs(dirs[i] + dirs[j]).max() > 1e-9 for j in keep):
            keep.append(i)
    return dirs[keep]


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

    @property
    def count(self) -> int:
        """Number of probes chosen."""
        return len(self.probes)


def _unreachable(problem: CoverProblem, target: float) -> PlanError:
    return PlanError(
        f"target Gamma {target:.6g} is unreachable: the best reachable Gamma with all "
        f"{len(problem.G)} candidates is {problem.gamma_all:.6g}"
    )


def _result(problem, elements, method, t0, target, **kw) -> CoverResult:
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


def prune(problem: CoverProblem, elements: np.ndarray, target: float, order=None) -> np.ndarray:
    """Drop elements one at a time while the cover stays certified.

    ``order`` gives the removal attempts (default: most expensive, then last first).
    """
    current = list(np.unique(elements))
    if order is None:
        order = sorted(current, key=lambda e: (-problem.costs[e], -e))
    for e in order:
        if e not in current or len(current) <= 1:
            continue
        trial = [x for x in current if x != e]
        if not len(problem.violations(np.array(trial), target, most=1)[0]):
            current = trial
    return np.array(current, int)


def _check_target(problem: CoverProblem, target: float) -> float:
    if not (target > 0):
        raise PlanError(f"target Gamma must be positive, got {target}")
    if not math.isfinite(problem.gamma_all):
        raise PlanError("the candidates leave a direction unconstrained: Gamma is infinite")
    if target < problem.gamma_all * (1.0 - _SLACK):
        raise _unreachable(problem, target)
    return 2.0 * problem.eps / target


def bronnimann_goodrich(
    problem: CoverProblem,
    target: float,
    seed: int | None = 0,
    time_limit: float | None = None,
) -> CoverResult:
    """Bronnimann-Goodrich reweighting with weighted random nets (thesis section 7).

    Parameters
    ----------
    problem : CoverProblem
    target : float
        Gamma to certify.
    seed : int, optional
        Seed of the net sampler; same seed, same cover.
    time_limit : float, optional
        Seconds; on expiry the whole candidate set (pruned) is returned.
    """
    t0 = time.perf_counter()
    rho = _check_target(problem, target)
    rng = np.random.default_rng(seed)
    n = problem.n_elements
    min_size = 1 if problem._order is not None else 3
    c = float(min_size)
    rounds = 0
    while True:
        weights = 1.0 / problem.costs
        size = min(n, int(math.ceil(c)))
        allowed = int(8 * c * math.log2(max(2.0, n / c))) + 10
        for _ in range(allowed):
            rounds += 1
            if time_limit is not None and time.perf_counter() - t0 > time_limit:
                full = prune(problem, np.arange(n), target)
                return _result(
                    problem,
                    full,
                    "bg",
                    t0,
                    target,
                    rounds=rounds,
                    notes=["time limit: pruned the full set"],
                )
            net = _weighted_sample(rng, weights, size)
            dirs, _ = problem.violations(net, target, most=1)
            if not len(dirs):
                order = sorted(net, key=lambda e: (weights[e] / problem.costs[e], -e))
                cover = prune(problem, net, target, order=order)
                cover, extra = _shrink(problem, cover, target, weights, rng, rho, allowed, min_size)
                cover = smallest_subcover(problem, cover, target)
                return _result(problem, cover, "bg", t0, target, rounds=rounds + extra)
            hit = problem.hits(dirs[0], rho)
            if not hit.any():
                raise _unreachable(problem, target)
            # Double every missed range (the multiplicative-weights form). The original
            # doubles only light ranges, which protects its analysis with true eps-nets;
            # our nets have the guessed size c, far below eps-net size, and waiting for
            # a light miss wastes most rounds (measured: worst count ratio 1.67 vs 1.25).
            np.multiply(weights, 2.0, out=weights, where=hit)
            _rescale(weights, rounds)
        if size >= n:
            # Every element in the net and still a range unhit: impossible (checked above).
            raise _unreachable(problem, target)  # pragma: no cover
        c *= 1.25


def _rescale(weights: np.ndarray, rounds: int) -> None:
    """Keep doubled weights finite: they at most double per round, so look every 256."""
    if rounds % 256 == 0:
        weights /= weights.max()


def _shrink(problem, cover, target, weights, rng, rho, allowed, min_size):
    """Search downward: with the weights concentrated, look for nets one smaller.

    Bronnimann-Goodrich find the size guess by doubling; this is the other half of
    that search, started from the weights that produced ``cover``. Each attempt runs
    the same reweighting rounds (linear in n each) and stops at the first failure.
    """
    best = np.asarray(cover)
    rounds = 0
    while len(best) > min_size:
        size = len(best) - 1
        w = weights.copy()
        for _ in range(allowed):
            rounds += 1
            net = _weighted_sample(rng, w, size)
            dirs, _ = problem.violations(net, target, most=1)
            if not len(dirs):
                best = prune(problem, net, target)
                break
            np.multiply(w, 2.0, out=w, where=problem.hits(dirs[0], rho))
            _rescale(w, rounds)
        else:
            return best, rounds
        weights = w
    return best, rounds


def smallest_subcover(
    problem: CoverProblem, elements: np.ndarray, target: float, budget: int = 4000
) -> np.ndarray:
    """The smallest (then cheapest) certified sub-cover of a small cover, by enumeration.

    Tries subsets in order of size, each certified by hull, within ``budget`` hull
    checks; returns ``elements`` unchanged when none smaller is found in budget. Used on
    bg's net, whose size does not depend on n, so the work stays constant per call.
    """
    from itertools import combinations

    elements = np.unique(np.asarray(elements, int))
    m = len(elements)
    low = 1 if problem._order is not None else 3
    checks = 0
    for k in range(low, m):
        combos = math.comb(m, k)
        if checks + combos > budget:
            break
        found = [
            np.array(sub)
            for sub in combinations(elements.tolist(), k)
            if not len(problem.violations(np.array(sub), target, most=1)[0])
        ]
        checks += combos
        if found:
            return min(found, key=lambda e: (problem.costs[e].sum(), problem.gamma(e)))
    return elements


def _weighted_sample(rng: np.random.Generator, weights: np.ndarray, size: int) -> np.ndarray:
    """``size`` distinct elements drawn with probability proportional to weight.

    I.i.d. inverse-CDF draws with repeats rejected: exactly successive sampling without
    replacement, at one cumulative sum (O(n)) plus O(size log n) per net.
    """
    n = len(weights)
    if size >= n:
        return np.arange(n)
    cdf = np.cumsum(weights)
    chosen: dict[int, None] = {}
    for _ in range(64):
        draws = np.searchsorted(cdf, rng.random(2 * size) * cdf[-1], side="right")
        for i in np.minimum(draws, n - 1).tolist():
            chosen.setdefault(i)
            if len(chosen) == size:
                return np.sort(np.fromiter(chosen, int, size))
    # Weight concentrated on fewer than `size` elements: fill by Efraimidis-Spirakis keys.
    keys = np.log(rng.random(n)) / weights
    return np.sort(np.argpartition(-keys, size - 1)[:size])


def _seed_directions(problem: CoverProblem, limit: int = 256) -> np.ndarray:
    """Hard directions to start from: the vertices of S for all candidates, plus axes."""
    axes = np.eye(3) / norm_values(np.eye(3), problem.norm)[:, None]
    v = vertices(problem.G, problem.eps)
    if v is None:
        return axes
    norms = norm_values(v, problem.norm)
    top = np.argsort(-norms, kind="stable")[: 2 * limit]
    dirs = np.vstack([v[top] / norms[top, None], axes])
    return _drop_antipodes(dirs)[:limit]


def greedy(
    problem: CoverProblem, target: float, directions: np.ndarray | None = None
) -> CoverResult:
    """Greedy set cover over lazily discovered ranges, then redundancy pruning.

    Starts from the ranges of the full set's vertex directions; after covering them,
    certifies by hull and adds every range the cover still misses, until none does.
    Picks the element hitting the most uncovered ranges per unit cost.
    """
    t0 = time.perf_counter()
    rho = _check_target(problem, target)
    W = _seed_directions(problem) if directions is None else np.asarray(directions, float)
    hits = problem.strength(W) >= rho
    chosen: list[int] = []
    covered = np.zeros(len(W), bool)
    rounds = 0
    while True:
        rounds += 1
        while not covered.all():
            gain = hits[:, ~covered].sum(axis=1) / problem.costs
            best = int(np.argmax(gain))
            if gain[best] == 0:
                raise _unreachable(problem, target)
            chosen.append(best)
            covered |= hits[best]
        dirs, _ = problem.violations(np.array(chosen), target, most=16)
        if not len(dirs):
            break
        new_hits = problem.strength(dirs) >= rho
        if not new_hits.any(axis=0).all():
            raise _unreachable(problem, target)
        W = np.vstack([W, dirs])
        hits = np.hstack([hits, new_hits])
        covered = np.concatenate([covered, np.zeros(len(dirs), bool)])
    cover = prune(problem, np.array(chosen), target, order=chosen[::-1])
    return _result(problem, cover, "greedy", t0, target, rounds=rounds, directions=W)


def exact(
    problem: CoverProblem,
    target: float,
    time_limit: float = 30.0,
    incumbent: CoverResult | None = None,
) -> CoverResult:
    """Minimum-count (or minimum-cost) cover by MILP with lazily generated rows.

    Parameters
    ----------
    problem : CoverProblem
    target : float
    time_limit : float
        Seconds for the whole loop. On expiry the best certified cover is returned
        (the incumbent, by default a greedy cover) with the proven lower bound.
    incumbent : CoverResult, optional
        A certified cover to fall back on; its discovered directions seed the rows.
    """
    t0 = time.perf_counter()
    rho = _check_target(problem, target)
    if incumbent is None:
        incumbent = greedy(problem, target)
    W = incumbent.directions
    if W is None:
        W = _seed_directions(problem)
    hits = problem.strength(W) >= rho
    lower = 0.0
    rounds = 0
    while lower < incumbent.cost - 1e-9:
        rounds += 1
        remaining = time_limit - (time.perf_counter() - t0)
        if remaining <= 0:
            break
        status, value, chosen = _solve_rows(problem, hits, incumbent.cost, remaining)
        if status == "infeasible":
            # No cover beats the incumbent even on these rows: the incumbent is optimal.
            lower = incumbent.cost
            break
        if status != "optimal":
            if value is not None:
                lower = max(lower, _ceil_bound(value, problem))
            break
        lower = max(lower, _ceil_bound(value, problem))
        dirs, _ = problem.violations(chosen, target, most=16)
        if not len(dirs):
            return _result(
                problem,
                chosen,
                "exact",
                t0,
                target,
                rounds=rounds,
                lower_bound=lower,
                optimal=True,
                directions=W,
            )
        W = np.vstack([W, dirs])
        hits = np.hstack([hits, problem.strength(dirs) >= rho])
    optimal = bool(lower >= incumbent.cost - 1e-9)
    note = (
        f"exact proved optimal the cover {incumbent.method} found"
        if optimal
        else f"exact stopped at its {time_limit:g} s limit; returned the {incumbent.method} cover"
    )
    return CoverResult(
        incumbent.elements,
        incumbent.probes,
        incumbent.gamma,
        incumbent.cost,
        "exact" if optimal else incumbent.method,
        lower_bound=lower,
        optimal=optimal,
        elapsed_s=time.perf_counter() - t0,
        rounds=rounds,
        notes=[note],
        directions=W,
    )


def _reduce(hits: np.ndarray, costs: np.ndarray, passes: int = 2):
    """Set-cover presolve: drop dominated rows and columns of ``hits`` (elements x rows).

    A row whose hit set contains another row's is implied by it; a column whose hit
    set lies inside a no-more-expensive column's can be swapped for it. Both leave the
    optimum of the covering MILP unchanged. Returns (columns kept, rows kept).
    """
    cols = np.arange(hits.shape[0])
    rows = np.arange(hits.shape[1])
    for _ in range(passes):
        H = hits[np.ix_(cols, rows)].astype(np.float32)
        # Rows: q inside r when q hits nothing r misses; ties broken by index.
        R = H.T @ (1.0 - H)  # [q, r] = elements q hits and r misses
        inside = R == 0
        size = H.sum(axis=0)
        idx = np.arange(len(rows))
        smaller = (size[:, None] < size[None, :]) | (
            (size[:, None] == size[None, :]) & (idx[:, None] < idx[None, :])
        )
        drop_r = (inside & smaller).any(axis=0)
        rows = rows[~drop_r]
        H = H[:, ~drop_r]
        # Columns: j inside k with cost_k <= cost_j (ties by index) is never needed.
        C = H @ (1.0 - H).T  # [j, k] = rows j hits and k misses
        inside = C == 0
        cj = costs[cols]
        jdx = np.arange(len(cols))
        better = (
            (cj[None, :] < cj[:, None])
            | ((cj[None, :] == cj[:, None]) & (H.sum(1)[None, :] > H.sum(1)[:, None]))
            | (
                (cj[None, :] == cj[:, None])
                & (H.sum(1)[None, :] == H.sum(1)[:, None])
                & (jdx[None, :] < jdx[:, None])
            )
        )
        drop_c = (inside & better).any(axis=1)
        if not drop_c.any() and not drop_r.any():
            break
        cols = cols[~drop_c]
    return cols, rows


def _solve_rows(problem: CoverProblem, hits: np.ndarray, incumbent_cost: float, time_limit: float):
    """Min-cost cover of the rows ``hits`` (elements x directions) strictly cheaper than
    the incumbent. Returns (status, value or bound, chosen elements)."""
    cols, keep_rows = _reduce(hits, problem.costs)
    A = csr_matrix(hits[np.ix_(cols, keep_rows)].T.astype(float))
    costs = problem.costs[cols]
    rows = [LinearConstraint(A, lb=np.ones(A.shape[0]), ub=np.inf)]
    if problem.unit_costs:
        rows.append(LinearConstraint(np.ones((1, len(cols))), lb=0, ub=incumbent_cost - 1))
    res = milp(
        c=costs,
        constraints=rows,
        integrality=np.ones(len(cols)),
        bounds=Bounds(0, 1),
        options={"time_limit": time_limit, "disp": False},
    )
    if res.status == 0 and res.x is not None:
        return "optimal", float(res.fun), cols[res.x > 0.5]
    if res.status == 2:
        return "infeasible", None, None
    bound = getattr(res, "mip_dual_bound", None)
    return "stopped", (float(bound) if bound is not None and np.isfinite(bound) else None), None


def _ceil_bound(value: float, problem: CoverProblem) -> float:
    # With unit costs the optimum is an integer: round the relaxation's bound up.
    return float(math.ceil(value - 1e-6)) if problem.unit_costs else float(value)


def solve(
    problem: CoverProblem,
    target: float,
    method: str = "auto",
    seed: int | None = 0,
    time_limit: float = 30.0,
) -> CoverResult:
    """Certified cover for ``target`` by ``method`` ("bg", "greedy", "exact" or "auto").

    ``auto`` runs bg; with at most :data:`EXACT_LIMIT` elements it also runs exact
    within ``time_limit``, otherwise greedy; it returns the cheapest cover (then the
    lowest Gamma) and names the method that produced it.
    """
    if method not in METHODS:
        raise PlanError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "bg":
        return bronnimann_goodrich(problem, target, seed, time_limit)
    if method == "greedy":
        return greedy(problem, target)
    if method == "exact":
        return exact(problem, target, time_limit)
    t0 = time.perf_counter()
    results = [bronnimann_goodrich(problem, target, seed, time_limit), greedy(problem, target)]
    if problem.n_elements <= EXACT_LIMIT:
        incumbent = min(results, key=lambda r: (r.cost, r.gamma))
        incumbent.directions = results[1].directions
        results.append(exact(problem, target, time_limit, incumbent=incumbent))
    best = min(results, key=lambda r: (r.cost, r.gamma, METHODS.index(r.method)))
    bounds = [r.lower_bound for r in results if r.lower_bound is not None]
    lower = max(bounds) if bounds else None
    return CoverResult(
        best.elements,
        best.probes,
        best.gamma,
        best.cost,
        best.method,
        lower_bound=lower,
        optimal=lower is not None and lower >= best.cost - 1e-9,
        elapsed_s=time.perf_counter() - t0,
        rounds=best.rounds,
        notes=[f"auto: {r.method} gave cost {r.cost:g} in {r.elapsed_s:.3g} s" for r in results],
    )


def best_with_k(
    problem: CoverProblem,
    k: int,
    method: str = "auto",
    seed: int | None = 0,
    time_limit: float = 30.0,
    rtol: float = 1e-4,
) -> CoverResult:
    """The lowest Gamma reachable with at most ``k`` probes.

    ``bg`` and ``greedy`` bisect on the target with their covers. ``exact`` bisects with
    the MILP, keeping the lazily found directions from step to step; it is optimal to
    ``rtol`` when it finishes, and the lower end of its bracket is a proven lower bound
    on the optimal Gamma (``bracket``). ``auto`` runs bg and greedy, then exact seeded
    with their best when there are at most :data:`EXACT_LIMIT` elements, and returns
    the lowest Gamma.
    """
    if method not in METHODS:
        raise PlanError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if k < (1 if problem._order is not None else 3):
        raise PlanError(
            f"max_probes={k} cannot constrain (x, y, theta): at least 3 probes are needed"
        )
    if not math.isfinite(problem.gamma_all):
        raise PlanError("the candidates leave a direction unconstrained: Gamma is infinite")
    t0 = time.perf_counter()
    # The direct exact search counts elements with unit costs; otherwise bisect covers.
    direct = problem._order is None and problem.unit_costs
    if method in ("bg", "greedy") or (method == "exact" and not direct):
        return _bisect_k(problem, k, method, seed, time_limit, rtol)
    if method == "exact":
        start = _bisect_k(problem, k, "greedy", seed, time_limit, rtol)
        return _exact_k(problem, k, time_limit - (time.perf_counter() - t0), rtol, start)
    results = [_bisect_k(problem, k, m, seed, time_limit, rtol) for m in ("bg", "greedy")]
    if direct and problem.n_elements <= EXACT_LIMIT:
        start = min(results, key=lambda r: r.gamma)
        left = max(1.0, time_limit - (time.perf_counter() - t0))
        results.append(_exact_k(problem, k, left, rtol, start))
    best = min(results, key=lambda r: (r.gamma, METHODS.index(r.method)))
    best.elapsed_s = time.perf_counter() - t0
    best.notes = [*best.notes, *(f"auto: {r.method} reached {r.gamma:.6g}" for r in results)]
    return best


def _bisect_k(problem, k, method, seed, time_limit, rtol) -> CoverResult:
    """Bisection on the target, with ``method``'s covers, for at most k probes."""
    t0 = time.perf_counter()
    g_all = problem.gamma_all

    def run(target: float) -> CoverResult:
        left = max(1.0, time_limit - (time.perf_counter() - t0))
        return solve(problem, target, method, seed, left)

    best: CoverResult | None = None
    hi = g_all * (1.0 + 1e-6)
    lo = g_all * (1.0 - 1e-12)
    res = run(hi)
    if res.count <= k:
        best = res
    else:
        lo = hi
        hi = g_all * 2.0
        while True:
            res = run(hi)
            if res.count <= k:
                best = res
                break
            lo = hi
            hi *= 2.0
            if hi > g_all * 1e12:
                raise PlanError(f"no cover with {k} probes reaches a finite Gamma")
        hi = min(hi, best.gamma)
        while hi > lo * (1.0 + rtol) and time.perf_counter() - t0 < time_limit:
            mid = math.sqrt(lo * hi)
            res = run(mid)
            if res.count <= k:
                if res.gamma < best.gamma:
                    best = res
                hi = min(mid, res.gamma)
            else:
                lo = mid
    best.elapsed_s = time.perf_counter() - t0
    best.notes = [*best.notes, f"fixed k={k}: Gamma bracket [{lo:.6g}, {best.gamma:.6g}]"]
    best.bracket = (lo, best.gamma)
    return best


def _exact_k(problem, k, time_limit, rtol, start: CoverResult) -> CoverResult:
    """Exact fixed-k search: bisection on the target with the MILP, rows kept between steps.

    Only a direction's hit set changes with the target, so directions found at one step
    seed the next, which then needs few rounds. A step whose MILP is infeasible proves
    that no k probes reach that target: the bracket's lower end is a proven bound.
    """
    t0 = time.perf_counter()
    best = np.asarray(start.elements, int)
    hi = problem.gamma(best)
    lo = problem.gamma_all
    W = _seed_directions(problem) if start.directions is None else start.directions
    finished = True
    while hi > lo * (1 + rtol) and finished:
        mid = math.sqrt(lo * hi)
        rho = 2 * problem.eps / mid
        while True:
            left = time_limit - (time.perf_counter() - t0)
            if left <= 0:
                finished = False
                break
            status, _, chosen = _solve_rows(problem, problem.strength(W) >= rho, k + 1, left)
            if status == "infeasible":
                lo = mid
                break
            if status != "optimal":
                finished = False
                break
            dirs, g = problem.violations(chosen, mid, most=16)
            if not len(dirs):
                best, hi = chosen, min(mid, g)
                break
            W = np.vstack([W, dirs])
    out = _result(problem, best, "exact", t0, hi * (1 + _SLACK), optimal=finished, directions=W)
    out.bracket = (lo, out.gamma)
    note = "optimal to the bisection tolerance" if finished else "stopped at the time limit"
    out.notes = [f"exact fixed k={k}: Gamma bracket [{lo:.6g}, {out.gamma:.6g}], {note}"]
    return out
