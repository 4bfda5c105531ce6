"""The usual alternatives to the planner: k probes chosen by habit or by design criteria.

Every peer chooses k probes from the same valid candidates (their weighted gradients
G, plus the part's geometry for the fixture designer's 3-2-1 habit):

``3-2-1``
    Two probes at the ends of the longest edge, one on the edge most nearly
    perpendicular to it; extended to k by the next longest edges.
``d-optimal``, ``e-optimal``, ``a-optimal``
    Optimal experimental design: maximize log det(G_S^T G_S), maximize its smallest
    eigenvalue, minimize the trace of its inverse; each greedy, then refined by swaps.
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
>>> from planner.probes import candidates
>>> c = candidates(Part.builtin("l-bracket"), 0.5)
>>> len(set(d_optimal(c.gradients, 4).tolist()))
4
>>> peer_select("e-optimal", c, 3, eps=0.025).tolist() == e_optimal(c.gradients, 3).tolist()
True
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planner.defaults import DEFAULT_NORM
from planner.displacement import gamma, rank
from planner.errors import PlanError
from planner.probes import Candidates

__all__ = [
    "PEERS",
    "three_two_one",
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

_RIDGE = 1e-9  # keeps early greedy steps (rank < d) well defined


# -- design criteria -------------------------------------------------------------------
def _info(G: np.ndarray, idx) -> np.ndarray:
    Gs = G[np.asarray(idx, int)]
    return Gs.T @ Gs + _RIDGE * np.eye(G.shape[1])


def _logdet(G, idx) -> float:
    return float(np.linalg.slogdet(_info(G, idx))[1])


def _min_eig(G, idx) -> float:
    return float(np.linalg.eigvalsh(_info(G, idx))[0])


def _neg_trace_inv(G, idx) -> float:
    return -float(np.trace(np.linalg.inv(_info(G, idx))))


def _greedy_then_swaps(G: np.ndarray, k: int, score: Callable, swaps: int = 50) -> np.ndarray:
    """Greedy maximization of ``score`` to k elements, then best-improvement swaps."""
    n = len(G)
    chosen: list[int] = []
    for _ in range(k):
        rest = [j for j in range(n) if j not in chosen]
        chosen.append(max(rest, key=lambda j: (score(G, [*chosen, j]), -j)))
    return _swap_refine(G, chosen, score, swaps)


def _swap_refine(G: np.ndarray, chosen: list[int], score: Callable, swaps: int) -> np.ndarray:
    """Best-improvement single swaps (one chosen index for one other) until none helps."""
    chosen = list(chosen)
    best = score(G, chosen)
    for _ in range(swaps):
        improved = False
        for pos in range(len(chosen)):
            for j in range(len(G)):
                if j in chosen:
                    continue
                trial = chosen.copy()
                trial[pos] = j
                value = score(G, trial)
                if value > best + 1e-12 * max(1.0, abs(best)):
                    chosen, best, improved = trial, value, True
        if not improved:
            break
    return np.sort(np.array(chosen))


def d_optimal(G: np.ndarray, k: int) -> np.ndarray:
    """k indices maximizing log det(G_S^T G_S): greedy, then swaps."""
    return _greedy_then_swaps(np.asarray(G, float), k, _logdet)


def e_optimal(G: np.ndarray, k: int) -> np.ndarray:
    """k indices maximizing the smallest eigenvalue of G_S^T G_S: greedy, then swaps."""
    return _greedy_then_swaps(np.asarray(G, float), k, _min_eig)


def a_optimal(G: np.ndarray, k: int) -> np.ndarray:
    """k indices minimizing trace((G_S^T G_S)^-1): greedy, then swaps."""
    return _greedy_then_swaps(np.asarray(G, float), k, _neg_trace_inv)


def joshi_boyd(G: np.ndarray, k: int, swaps: int = 50) -> np.ndarray:
    """Joshi and Boyd's relaxation of D-optimal selection, rounded, then swapped.

    Maximizes ``log det(sum z_i g_i g_i^T) + t sum (log z_i + log(1 - z_i))`` over
    ``sum z = k`` by Newton's method with the equality constraint, lowering the barrier
    weight t; takes the k largest z; then improves log det by single swaps (their
    local optimization).
    """
    G = np.asarray(G, float)
    n = len(G)
    if k >= n:
        return np.arange(n)
    z = np.full(n, k / n)
    for t in (1.0, 1e-1, 1e-2, 1e-3, 1e-4):
        for _ in range(50):
            W = (G * z[:, None]).T @ G + _RIDGE * np.eye(G.shape[1])
            Winv = np.linalg.inv(W)
            P = G @ Winv @ G.T  # P_ij = g_i^T W^-1 g_j
            grad = np.diag(P) + t * (1 / z - 1 / (1 - z))
            H = -(P**2) - t * np.diag(1 / z**2 + 1 / (1 - z) ** 2)
            # Newton step on the plane sum(dz) = 0: solve the KKT system.
            K = np.block([[H, np.ones((n, 1))], [np.ones((1, n)), np.zeros((1, 1))]])
            rhs = np.concatenate([-grad, [0.0]])
            dz = np.linalg.solve(K, rhs)[:n]
            # Stay strictly inside (0, 1).
            step = 1.0
            with np.errstate(divide="ignore", invalid="ignore"):
                lim = np.where(dz < 0, -z / dz, np.where(dz > 0, (1 - z) / dz, np.inf))
            step = min(1.0, 0.99 * float(lim.min()))
            z = z + step * dz
            if float(-grad @ dz) < 1e-10:
                break
    return _swap_refine(G, list(np.argsort(-z, kind="stable")[:k]), _logdet, swaps)


def max_min(G: np.ndarray, k: int, eps: float = 1.0, norm: str = DEFAULT_NORM) -> np.ndarray:
    """Greedy on Gamma itself: each step adds the probe that lowers Gamma most.

    Until the chosen probes span d - 1 dimensions, one more probe cannot bound S, so
    Gamma is infinite for every choice; those first steps maximize log det instead.
    """
    G = np.asarray(G, float)
    chosen: list[int] = []
    for _ in range(k):
        rest = [j for j in range(len(G)) if j not in chosen]
        if not chosen or rank(G[chosen]) < G.shape[1] - 1:
            pick = max(rest, key=lambda j: (_logdet(G, [*chosen, j]), -j))
        else:
            pick = min(
                rest,
                key=lambda j: (gamma(G[[*chosen, j]], eps, norm), -_logdet(G, [*chosen, j]), j),
            )
        chosen.append(pick)
    return np.sort(np.array(chosen))


def three_two_one(cands: Candidates, k: int) -> np.ndarray:
    """The fixture designer's 3-2-1 scheme, extended to k by the next longest edges."""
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
    """Seeded random k-subsets of range(n)."""
    rng = np.random.default_rng(seed)
    return [np.sort(rng.choice(n, size=k, replace=False)) for _ in range(draws)]


def peer_select(
    name: str, cands: Candidates, k: int, eps: float, norm: str = DEFAULT_NORM
) -> np.ndarray:
    """The k candidate indices the deterministic peer ``name`` picks (not "random").

    Raises
    ------
    PlanError
        For an unknown name (``random`` has no single pick: use :func:`random_subsets`).
    """
    G = cands.gradients
    if name == "3-2-1":
        return three_two_one(cands, k)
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
