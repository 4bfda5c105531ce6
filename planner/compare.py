"""The planner beside what users would pick instead, on the same candidates.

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
    The median Gamma of a fixed number of seeded random k-subsets.
``planner``
    The planner at fixed k (:func:`planner.cover.best_with_k`, method bg, and the
    auto default), and ``exact``: the fixed-k optimum by bisection on the radius with
    the exact cover (:func:`planner.cover.best_with_k`), wherever it finishes within
    its time limit.

Examples
--------
>>> from planner import Part
>>> from planner.probes import candidates
>>> c = candidates(Part.builtin("l-bracket"), 0.5)
>>> len(set(d_optimal(c.gradients, 4).tolist()))
4
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.cover import CoverProblem, best_with_k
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
    "Comparison",
    "compare",
    "markdown",
    "plot_comparison",
    "register",
]

_RIDGE = 1e-9  # keeps early greedy steps (rank < 3) well defined


# -- design criteria -------------------------------------------------------------------
def _info(G: np.ndarray, idx) -> np.ndarray:
    Gs = G[np.asarray(idx, int)]
    return Gs.T @ Gs + _RIDGE * np.eye(3)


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
            W = (G * z[:, None]).T @ G + _RIDGE * np.eye(3)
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


def max_min(G: np.ndarray, k: int, eps: float = 1.0, norm: str = "2") -> np.ndarray:
    """Greedy on Gamma itself: each step adds the probe that lowers Gamma most.

    While fewer than three probes span the space, Gamma is infinite for every choice;
    those first steps maximize log det instead.
    """
    G = np.asarray(G, float)
    chosen: list[int] = []
    for _ in range(k):
        rest = [j for j in range(len(G)) if j not in chosen]
        if rank(G[chosen]) < 2 if chosen else True:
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


# -- the comparison ---------------------------------------------------------------------
PEERS = ("3-2-1", "d-optimal", "e-optimal", "a-optimal", "joshi-boyd", "max-min", "random")


@dataclass
class Comparison:
    """Gamma by method and k, counts to reach a target, and times.

    Attributes
    ----------
    part : str
    ks : list of int
    gamma : dict
        ``gamma[method][k]``: Gamma of that method's k probes (None: not run or failed).
    seconds : dict
        ``seconds[method][k]``.
    counts : dict
        ``counts[method]``: probes needed to reach the target (None: not within the cap).
    target : float
        ``(1 + tolerance) Gamma_all``.
    exact_finished : dict
        ``exact_finished[k]``.
    selections : dict
        ``selections[method][k]``: the chosen candidate indices.
    """

    part: str
    n_candidates: int
    ks: list[int]
    gamma_all: float
    target: float
    gamma: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    exact_finished: dict = field(default_factory=dict)
    exact_lower: dict = field(default_factory=dict)
    selections: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """A JSON-ready dict (schema ``probe-compare/1``)."""
        return {
            "schema": "probe-compare/1",
            "part": self.part,
            "candidates": self.n_candidates,
            "ks": self.ks,
            "gamma_all": self.gamma_all,
            "target": self.target,
            "gamma": {m: {str(k): v for k, v in d.items()} for m, d in self.gamma.items()},
            "seconds": {m: {str(k): v for k, v in d.items()} for m, d in self.seconds.items()},
            "counts": self.counts,
            "exact_finished": {str(k): v for k, v in self.exact_finished.items()},
            "exact_lower": {str(k): v for k, v in self.exact_lower.items()},
            "selections": {
                m: {str(k): [int(i) for i in v] for k, v in d.items()}
                for m, d in self.selections.items()
            },
        }


def _peer_select(name: str, cands: Candidates, k: int, eps: float, norm: str):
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
    raise ValueError(name)


def compare(
    cands: Candidates,
    eps: float,
    ks: Sequence[int] = (3, 4, 6, 8),
    norm: str = "2",
    tolerance: float = 0.1,
    seed: int = 0,
    exact_limit: float = 60.0,
    random_draws: int = 51,
    count_cap: int = 40,
) -> Comparison:
    """Run every peer, the planner and the exact optimum on the same candidates."""
    ks = sorted({int(k) for k in ks})
    if not ks or ks[0] < 3:
        raise PlanError("every k must be at least 3 to constrain (x, y, theta)")
    G = cands.gradients
    n = len(G)
    ks = [k for k in ks if k <= n]
    if not ks:
        raise PlanError(f"only {n} candidates: no k in the list fits")
    problem = CoverProblem(G, eps, norm)
    out = Comparison(cands.part.name, n, ks, problem.gamma_all, (1 + tolerance) * problem.gamma_all)
    methods = [*PEERS, "planner-bg", "planner", "exact"]
    for m in methods:
        out.gamma[m], out.seconds[m], out.selections[m] = {}, {}, {}

    def record(m, k, idx, t):
        idx = np.asarray(idx, int)
        if len(set(idx.tolist())) != len(idx) or len(idx) > k:
            raise AssertionError(f"{m} returned a bad selection for k={k}")  # pragma: no cover
        out.gamma[m][k] = float(gamma(G[idx], eps, norm))
        out.seconds[m][k] = t
        out.selections[m][k] = idx

    for k in ks:
        for m in PEERS:
            t0 = time.perf_counter()
            if m == "random":
                subsets = random_subsets(n, k, random_draws, seed)
                values = [gamma(G[s], eps, norm) for s in subsets]
                med = int(np.argsort(values)[len(values) // 2])
                record(m, k, subsets[med], time.perf_counter() - t0)
                continue
            record(m, k, _peer_select(m, cands, k, eps, norm), time.perf_counter() - t0)
        for m, method in (("planner-bg", "bg"), ("planner", "auto")):
            t0 = time.perf_counter()
            r = best_with_k(problem, k, method, seed, time_limit=exact_limit)
            record(m, k, r.probes, time.perf_counter() - t0)
        t0 = time.perf_counter()
        r = best_with_k(problem, k, "exact", seed, time_limit=exact_limit)
        record("exact", k, r.probes, time.perf_counter() - t0)
        out.exact_finished[k] = r.optimal
        out.exact_lower[k] = r.bracket[0]
    # Counts at the target: the smallest k at which each method's selection reaches it.
    for m in PEERS:
        out.counts[m] = None
        for k in range(3, min(count_cap, n) + 1):
            if m == "random":
                subsets = random_subsets(n, k, random_draws, seed)
                value = float(np.median([gamma(G[s], eps, norm) for s in subsets]))
            else:
                value = gamma(G[_peer_select(m, cands, k, eps, norm)], eps, norm)
            if value <= out.target * (1 + 1e-9):
                out.counts[m] = k
                break
    from planner.cover import solve

    for m in ("bg", "greedy", "exact"):
        r = solve(problem, out.target, m, seed, exact_limit)
        out.counts[m] = r.count
    return out


def markdown(c: Comparison) -> str:
    """A markdown report: Gamma by method and k, counts at the target, times."""
    methods = list(c.gamma)
    lines = [
        f"### {c.part}: {c.n_candidates} candidates, Gamma_all = {c.gamma_all:.4g}",
        "",
        "| method | " + " | ".join(f"Gamma, k={k}" for k in c.ks) + " | time (s) |",
        "|---|" + "---|" * (len(c.ks) + 1),
    ]
    for m in methods:
        cells = []
        for k in c.ks:
            v = c.gamma[m].get(k)
            star = "" if m != "exact" or c.exact_finished.get(k) else " (unfinished)"
            cells.append("-" if v is None else f"{v:.4g}{star}")
        t = sum(c.seconds[m].values())
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {t:.3g} |")
    lines += ["", f"Probes needed to reach Gamma <= {c.target:.4g} (tolerance 0.1):", ""]
    lines.append("| " + " | ".join(c.counts) + " |")
    lines.append("|" + "---|" * len(c.counts))
    lines.append("| " + " | ".join("-" if v is None else str(v) for v in c.counts.values()) + " |")
    return "\n".join(lines)


def plot_comparison(c: Comparison, path=None):
    """Gamma against k per method."""
    from planner.plotting import new_axes

    fig, ax = new_axes((6.5, 4.5))
    for m, values in c.gamma.items():
        ks = sorted(values)
        style = {"lw": 2.5, "color": "#d1495b"} if m in ("planner", "exact") else {"lw": 1.2}
        ax.plot(ks, [values[k] for k in ks], marker="o", label=m, **style)
    ax.axhline(c.gamma_all, color="#33404f", ls=":", lw=1, label="all candidates")
    ax.set_yscale("log")
    ax.set_xlabel("probes k")
    ax.set_ylabel("Gamma (worst-case pose error)")
    ax.set_title(f"{c.part}: {c.n_candidates} candidates", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig


# -- command line -------------------------------------------------------------------------
def register(sub) -> None:
    """Add ``probe compare`` to the command line."""
    from planner.cli import add_plan_options

    p = sub.add_parser("compare", help="compare the planner with the usual alternatives")
    add_plan_options(p)
    p.add_argument("--k", default="3,4,6,8", help="probe counts to compare, e.g. 3,4,6,8")
    p.add_argument("--json", metavar="PATH|-", help="write the probe-compare/1 JSON")
    p.add_argument("--plot", metavar="PNG", help="plot Gamma against k per method")
    p.set_defaults(func=_cmd_compare)


def _cmd_compare(args) -> int:
    import json
    import sys

    from planner.cli import CliError, _write_json
    from planner.part import Part
    from planner.probes import candidates

    try:
        ks = [int(t) for t in args.k.split(",") if t.strip()]
    except ValueError:
        raise CliError(f"--k must be integers like 3,4,6,8, got {args.k!r}") from None
    if args.eps <= 0:
        raise CliError(f"eps must be positive, got {args.eps:g}")
    part = Part.resolve(args.part)
    cands = candidates(
        part, args.sigma, args.norm, directions=args.directions, interior=args.interior
    )
    tol = 0.1 if args.tolerance is None else args.tolerance
    c = compare(cands, args.eps, ks, args.norm, tol, args.seed, args.time_limit)
    out = sys.stderr if args.json == "-" else sys.stdout
    print(markdown(c), file=out)
    _write_json(json.dumps(c.to_dict(), indent=1), args.json)
    if args.plot:
        plot_comparison(c, args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0
