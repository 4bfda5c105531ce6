"""Greedy set cover over lazily discovered ranges, then redundancy pruning."""

from __future__ import annotations

import time

import numpy as np

from planner.cover.problem import (
    CoverProblem,
    CoverResult,
    _check_target,
    _result,
    _seed_directions,
    _unreachable,
    prune,
)

__all__ = ["greedy"]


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
