"""The usual alternatives to the planner: k probes chosen by habit or by design criteria.

Every peer chooses k probes from the same valid candidates (their weighted gradients
G, plus the part's geometry for the fixture designer's 3-2-1 habit):

``3-2-1``
    Planar: two probes at the ends of the longest edge, one on the edge most nearly
    perpendicular to it; extended to k by the next longest edges. Meshes: three
    probes normal to the primary datum (the largest facet), two to the secondary, one
    to the tertiary (the largest facets with independent normals), each spread as far
    apart as possible; extended to k by the next largest facets.
``d-optimal``, ``e-optimal``, ``a-optimal``
    Optimal experimental design: maximize log det(G_S^T G_S), maximize its smallest
    eigenvalue, minimize the trace of its inverse; each greedy (sequential selection,
    as Xiong, Wang and Li 2004 do for D-optimal CMM points), then refined by swaps.
``joshi-boyd``
    The convex relaxation of D-optimal selection (Joshi and Boyd 2009) solved by their
    log-barrier Newton method, rounded to the k largest weights, then local swaps.
``max-min``
    Greedy on the quality itself: add the probe that most shrinks Gamma (equivalently
    grows the inradius of conv(+-g)), as SATURATE does for grasps.
``random``
    Seeded random k-subsets (the comparison reports their median Gamma).

The design criteria work in any dimension d of the gradients.

Examples
--------
>>> from planner import Part
>>> from planner.planar.probes import candidates
>>> c = candidates(Part.builtin("l-bracket"), 0.5)
>>> len(set(d_optimal(c.gradients, 4).tolist()))
4
>>> peer_select("e-optimal", c, 3, eps=0.025).tolist() == e_optimal(c.gradients, 3).tolist()
True
"""

from __future__ import annotations

import math
import time

import numpy as np

from planner.core.displacement import gamma, norm_values, rank, vertices
from planner.defaults import DEFAULT_NORM
from planner.errors import PlanError
from planner.peers.design import (  # re-exported: the peers' names stay here
    _TIE,
    _crit_logdet,
    _first_best,
    _info,
    _with_each,
    a_optimal,
    d_optimal,
    e_optimal,
    joshi_boyd,
)
from planner.peers.spatial import three_two_one_spatial
from planner.planar.probes import Candidates

__all__ = [
    "PEERS",
    "three_two_one",
    "three_two_one_spatial",
    "max_min_order",
    "best_addition",
    "swap_polish",
    "d_optimal",
    "e_optimal",
    "a_optimal",
    "joshi_boyd",
    "max_min",
    "random_subsets",
    "peer_select",
]

#: The peers, by the names the comparison reports.
PEERS = ("3-2-1", "d-optimal", "e-optimal", "a-optimal", "joshi-boyd", "max-min", "random")


def max_min(G: np.ndarray, k: int, eps: float = 1.0, norm: str = DEFAULT_NORM) -> np.ndarray:
    """Greedy on Gamma itself: each step adds the probe that lowers Gamma most.

    Until the chosen probes span d - 1 dimensions, one more probe cannot bound S, so
    Gamma is infinite for every choice; those first steps maximize log det instead.
    Ties go to the larger log det, then the lower index. The greedy order does not
    depend on k: ``max_min(G, k)`` is the first k of :func:`max_min_order`.

    Parameters
    ----------
    G : (n, d) array
        The candidates' weighted gradients.
    k : int
        How many to choose.
    eps : float
        Reading error bound (Gamma scales with it; the picks do not).
    norm : {"1", "2", "inf"}
        The pose metric Gamma is measured in.

    Returns
    -------
    (k,) int array
        The chosen rows of G, sorted.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> max_min(G, 3, eps=0.025).tolist()
    [1, 3, 5]
    """
    return np.sort(np.array(max_min_order(G, k, eps, norm), int))


def max_min_order(
    G: np.ndarray, k: int, eps: float = 1.0, norm: str = DEFAULT_NORM, start=()
) -> list:
    """The max-min greedy's picks in order (its first j are its choice for j probes),
    continuing from the picks ``start`` (an earlier call's order) up to k.

    A step evaluates Gamma only where it can win: a vertex v of the current S that a
    candidate does not cut (``|g . v| <= 2 eps``) stays in S with it, so ``||v||`` is a
    lower bound on its Gamma; candidates are tried by that bound, stopping once it
    exceeds the best Gamma found (the same pick as trying every one).

    Parameters
    ----------
    G, k, eps, norm
        As :func:`max_min`.
    start : sequence of int
        Picks already made, in order (their order is kept).

    Returns
    -------
    list of int
        The picks in the order made, ``start`` first.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> max_min_order(G, 4, eps=0.025)
    [1, 3, 5, 4]
    >>> max_min_order(G, 4, eps=0.025, start=[1, 3, 5])  # continues an earlier order
    [1, 3, 5, 4]
    """
    G = np.asarray(G, float)
    n, d = G.shape
    chosen: list[int] = [int(j) for j in start]
    free = np.ones(n, bool)
    free[chosen] = False
    while len(chosen) < min(k, n):
        rest = np.flatnonzero(free)
        base = _info(G, chosen)
        logdets = _crit_logdet(_with_each(base, G[rest]))
        if not chosen or rank(G[chosen]) < d - 1:
            pick = int(rest[_first_best(logdets)])
        else:
            pick = _max_min_step(G, chosen, rest, logdets, eps, norm)
        chosen.append(pick)
        free[pick] = False
    return chosen


def _max_min_step(G, chosen, rest, logdets, eps, norm) -> int:
    return best_addition(G, chosen, rest, eps, norm, tiebreak=-logdets)[0]


def best_addition(
    G: np.ndarray,
    chosen,
    rest,
    eps: float,
    norm: str = DEFAULT_NORM,
    tiebreak: np.ndarray | None = None,
) -> tuple[int, float]:
    """The candidate of ``rest`` whose addition to ``chosen`` gives the smallest Gamma.

    Gamma is computed only where it can win. A point of the current S that a candidate
    does not cut (``|g . v| <= 2 eps``) stays in S with it: the largest norm among the
    vertices it leaves is a lower bound on its Gamma; where S is unbounded along one
    null direction u, ``2 eps ||u|| / |g . u|`` is. Candidates are tried by that bound,
    stopping once it exceeds the best Gamma found: the same pick as trying every one.
    Ties go to the smaller ``tiebreak`` (default none), then the lower index.

    Parameters
    ----------
    G : (n, d) array
        The candidates' weighted gradients.
    chosen : sequence of int
        The probes already taken.
    rest : sequence of int
        The candidates to try (not in ``chosen``).
    eps : float
        Reading error bound.
    norm : {"1", "2", "inf"}
    tiebreak : (len(rest),) array, optional
        Smaller wins among equal Gammas.

    Returns
    -------
    (int, float)
        The candidate and the Gamma with it.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> from planner.core.displacement import gamma
    >>> j, value = best_addition(G, [0, 1], [2, 3, 4, 5], 0.025)
    >>> j, round(value, 4), value == gamma(G[[0, 1, j]], 0.025)
    (4, 0.1118, True)
    """
    G = np.asarray(G, float)
    chosen, rest = [int(j) for j in chosen], np.asarray(rest, int)
    d = G.shape[1]
    V = vertices(G[chosen], eps) if chosen else None
    bound = np.zeros(len(rest))
    if V is not None:
        norms = norm_values(V, norm)
        uncut = np.abs(G[rest] @ V.T) <= 2.0 * eps * (1 + 1e-12)
        bound = np.where(uncut, norms[None], 0.0).max(axis=1)
    elif chosen and rank(G[chosen]) == d - 1:
        u = np.linalg.svd(G[chosen])[2][-1]
        along = np.abs(G[rest] @ u)
        with np.errstate(divide="ignore"):
            bound = np.where(along > 0, 2.0 * eps * norm_values(u[None], norm)[0] / along, np.inf)
        bound *= 1 - 1e-9  # a float-safe lower bound
    second = np.zeros(len(rest)) if tiebreak is None else np.asarray(tiebreak, float)
    best_key, pick = (math.inf, math.inf, 0), int(rest[0])
    for i in np.argsort(bound, kind="stable"):
        if bound[i] > best_key[0] * (1 + 1e-9) or (math.isinf(bound[i]) and pick != rest[0]):
            break
        j = int(rest[i])
        key = (gamma(G[[*chosen, j]], eps, norm), float(second[i]), j)
        if _before(key, best_key):
            best_key, pick = key, j
    return pick, best_key[0]


def _before(key: tuple, best: tuple) -> bool:
    """Whether ``key`` (Gamma, tiebreak, index) beats ``best``: values within ``_TIE`` of
    each other are tied, so rounding never decides between equal candidates."""
    for a, b in zip(key, best, strict=True):
        if math.isinf(a) or math.isinf(b) or abs(a - b) > _TIE * max(1.0, abs(b)):
            if a != b:
                return a < b
    return False


def swap_polish(
    G: np.ndarray,
    chosen,
    eps: float,
    norm: str = DEFAULT_NORM,
    rounds: int = 20,
    deadline: float | None = None,
) -> np.ndarray:
    """Single swaps on Gamma itself (each chosen probe for its best replacement, by
    :func:`best_addition`) until none lowers it: a fixed-k local search.

    Parameters
    ----------
    G : (n, d) array
        The candidates' weighted gradients.
    chosen : sequence of int
        The starting k probes.
    eps : float
        Reading error bound.
    norm : {"1", "2", "inf"}
    rounds : int
        Most passes over the k positions.
    deadline : float, optional
        A ``time.perf_counter()`` reading after which no further swap is tried (the
        probes polished so far are returned: every swap lowered Gamma).

    Returns
    -------
    (k,) int array
        The polished probes, sorted (Gamma never above the start's).

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> G = candidates(Part.builtin("triangle"), 0.5).gradients
    >>> from planner.core.displacement import gamma
    >>> polished = swap_polish(G, [0, 1, 2], 0.025)
    >>> polished.tolist(), bool(gamma(G[polished], 0.025) < gamma(G[[0, 1, 2]], 0.025))
    ([0, 2, 4], True)
    """
    G = np.asarray(G, float)
    chosen = [int(j) for j in chosen]
    best = gamma(G[chosen], eps, norm)
    for _ in range(rounds):
        improved = False
        for pos in range(len(chosen)):
            if deadline is not None and time.perf_counter() > deadline:
                return np.sort(np.array(chosen))
            free = np.ones(len(G), bool)
            free[chosen] = False
            if not free.any():
                return np.sort(np.array(chosen))
            others = chosen[:pos] + chosen[pos + 1 :]
            j, value = best_addition(G, others, np.flatnonzero(free), eps, norm)
            if value < best * (1 - 1e-9):
                chosen[pos], best, improved = j, value, True
        if not improved:
            break
    return np.sort(np.array(chosen))


def three_two_one(cands: Candidates, k: int) -> np.ndarray:
    """The fixture designer's 3-2-1 scheme, extended to k by the next longest edges.

    Two probes at the ends of the longest edge holding two candidates, one on the edge
    most nearly perpendicular to it, then the next longest edges' candidates.

    Parameters
    ----------
    cands : Candidates
        Planar candidates (their part's edges are used).
    k : int
        How many to choose.

    Returns
    -------
    (k,) int array
        Candidate indices, sorted.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> c = candidates(Part.builtin("triangle"), 0.5)
    >>> three_two_one(c, 3).tolist()
    [0, 1, 4]
    >>> c.edges[three_two_one(c, 3)].tolist()  # two on one edge, one on another
    [0, 0, 2]
    """
    part = cands.part
    edges = np.unique(cands.edges)
    lengths = part.edge_lengths[edges]
    order = edges[np.argsort(-lengths, kind="stable")]
    by_edge = {int(e): np.flatnonzero(cands.edges == e) for e in edges}
    # Primary: the longest edge with two candidates; its two farthest-apart probes.
    primary = next((int(e) for e in order if len(by_edge[int(e)]) >= 2), int(order[0]))
    members = by_edge[primary]
    pts = cands.contacts[members]
    far = np.unravel_index(
        np.argmax(np.linalg.norm(pts[:, None] - pts[None], axis=2)), (len(members), len(members))
    )
    chosen = [int(members[far[0]])] + ([int(members[far[1]])] if far[0] != far[1] else [])
    # Secondary: the edge most nearly perpendicular to the primary one.
    t0 = part.tangents[primary]
    others = [int(e) for e in order if int(e) != primary]
    if others:
        perp = min(others, key=lambda e: (abs(float(part.tangents[e] @ t0)), -part.edge_lengths[e]))
        chosen.append(int(by_edge[perp][0]))
    # Extension: the next longest edges, their ends first.
    for e in order:
        for j in by_edge[int(e)]:
            if len(chosen) >= k:
                break
            if int(j) not in chosen:
                chosen.append(int(j))
    return np.sort(np.array(chosen[:k]))


def random_subsets(n: int, k: int, draws: int = 51, seed: int = 0) -> list[np.ndarray]:
    """Seeded random k-subsets of range(n).

    Parameters
    ----------
    n : int
        How many candidates.
    k : int
        Subset size (at most n).
    draws : int
        How many subsets.
    seed : int
        Seed of :func:`numpy.random.default_rng`: the same seed, the same subsets.

    Returns
    -------
    list of (k,) int arrays
        Each sorted, without repeats.

    Examples
    --------
    >>> subsets = random_subsets(6, 3, draws=4, seed=1)
    >>> len(subsets), all(len(set(s.tolist())) == 3 for s in subsets)
    (4, True)
    >>> [s.tolist() for s in subsets] == [s.tolist() for s in random_subsets(6, 3, 4, 1)]
    True
    """
    rng = np.random.default_rng(seed)
    return [np.sort(rng.choice(n, size=k, replace=False)) for _ in range(draws)]


def peer_select(
    name: str, cands, k: int, eps: float, norm: str = DEFAULT_NORM, G: np.ndarray | None = None
) -> np.ndarray:
    """The k candidate indices the deterministic peer ``name`` picks (not "random").

    ``cands`` is planar :class:`~planner.planar.probes.Candidates` or spatial
    :class:`~planner.spatial.probes.SpatialCandidates` (3-2-1 uses their geometry); the
    design criteria use ``G`` (default: the candidates' gradients; pass their planned
    columns for a plan over some of the coordinates).

    Raises
    ------
    PlanError
        For an unknown name (``random`` has no single pick: use :func:`random_subsets`).

    Examples
    --------
    >>> from planner import Part
    >>> from planner.planar.probes import candidates
    >>> c = candidates(Part.builtin("triangle"), 0.5)
    >>> peer_select("d-optimal", c, 3, eps=0.025).tolist()
    [1, 3, 5]
    >>> peer_select("3-2-1", c, 3, eps=0.025).tolist() == three_two_one(c, 3).tolist()
    True
    >>> peer_select("random", c, 3, eps=0.025)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: peer must be one of 3-2-1, d-optimal, ..., max-min, got 'random'
    """
    G = cands.gradients if G is None else np.asarray(G, float)
    if name == "3-2-1":
        return (
            three_two_one_spatial(cands, k) if hasattr(cands, "mesh") else three_two_one(cands, k)
        )
    if name == "d-optimal":
        return d_optimal(G, k)
    if name == "e-optimal":
        return e_optimal(G, k)
    if name == "a-optimal":
        return a_optimal(G, k)
    if name == "joshi-boyd":
        return joshi_boyd(G, k)
    if name == "max-min":
        return max_min(G, k, eps, norm)
    deterministic = ", ".join(p for p in PEERS if p != "random")
    raise PlanError(f"peer must be one of {deterministic}, got {name!r}")
