"""Greedy set cover over lazily discovered ranges, then redundancy pruning.

Incremental: each element's gain (uncovered ranges it hits) is kept as a count and
updated when a range becomes covered or is discovered, so a pick costs one argmax, and
each range's hit column is computed twice at most (O(n) memory, no hit matrix).
"""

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
    hit_columns,
)
from planner.cover.separate import find_missed
from planner.cover.subsets import prune

__all__ = ["greedy"]


class _Gains:
    """Uncovered ranges and every element's count of them."""

    def __init__(self, problem: CoverProblem, rho: float) -> None:
        self.problem, self.rho = problem, rho
        self.W = np.zeros((0, problem.dim))
        self.covered = np.zeros(0, bool)
        self.gain = np.zeros(problem.n_elements, np.int64)
        self.chosen: list[int] = []

    def add(self, dirs: np.ndarray) -> bool:
        """Add ranges; those the chosen elements hit start covered. False if one is empty."""
        dirs = np.atleast_2d(dirs)
        chosen = np.array(self.chosen, int)
        new_cov = np.zeros(len(dirs), bool)
        for block, hits in hit_columns(self.problem, dirs, self.rho):
            if not hits.any(axis=0).all():
                return False
            done = hits[chosen].any(axis=0) if len(chosen) else np.zeros(hits.shape[1], bool)
            new_cov[block] = done
            self.gain += hits[:, ~done].sum(axis=1)
        self.W = np.vstack([self.W, dirs])
        self.covered = np.concatenate([self.covered, new_cov])
        return True

    def take(self, element: int) -> None:
        """Choose ``element``: its uncovered ranges become covered, gains drop by them."""
        self.chosen.append(element)
        open_ = np.flatnonzero(~self.covered)
        reach = self.problem.strength_of([element], self.W[open_])[0]
        mine = open_[reach >= self.rho]
        self.covered[mine] = True
        for _, hits in hit_columns(self.problem, self.W[mine], self.rho):
            self.gain -= hits.sum(axis=1)


def greedy(
    problem: CoverProblem, target: float, directions: np.ndarray | None = None
) -> CoverResult:
    """Greedy set cover over lazily discovered ranges, then redundancy pruning.

    Starts from the ranges of the full set's vertex directions; after covering them,
    certifies by hull and adds every range the cover still misses, until none does.
    Picks the element hitting the most uncovered ranges per unit cost.

    Parameters
    ----------
    problem : CoverProblem
    target : float
        Gamma to certify.
    directions : array_like, shape (m, d), optional
        Ranges to start from (default: the hardest vertex directions of the full set).

    Returns
    -------
    CoverResult
        Certified by hull; ``directions`` holds every range discovered (the seeds of
        exact's MILP and of the LP bound).

    Raises
    ------
    PlanError
        When ``target`` is below Gamma_all (unreachable) or not a positive number.

    Examples
    --------
    On the t-slot's candidates greedy needs 4 probes where 3 suffice
    (:func:`planner.cover.exact.exact`):

    >>> from planner.cover import CoverProblem
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> target = 1.1 * p.gamma_all
    >>> r = greedy(p, target)
    >>> r.method, r.elements.tolist(), round(r.gamma, 4), r.directions.shape[1]
    ('greedy', [0, 2, 21, 23], 0.0799, 3)
    >>> greedy(p, 0.5 * p.gamma_all)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: target Gamma 0.0380456 is unreachable: ...
    """
    t0 = time.perf_counter()
    target, rho = _check_target(problem, target)
    W = _seed_directions(problem) if directions is None else np.asarray(directions, float)
    state = _Gains(problem, rho)
    if not state.add(W):
        raise _unreachable(problem, target)
    rounds = 0
    while True:
        rounds += 1
        while not state.covered.all():
            score = state.gain / problem.costs
            best = int(np.argmax(score))
            if score[best] <= 0:  # pragma: no cover - every added range has a hitter
                raise _unreachable(problem, target)
            state.take(best)
        # In 5+ dimensions walks from the least reached known ranges find new ones
        # without a hull; the loop ends only on a hull's certificate.
        dirs, _ = find_missed(problem, np.array(state.chosen), target, state.W, most=16)
        if not len(dirs):
            break
        if not state.add(dirs):
            raise _unreachable(problem, target)
    chosen = state.chosen
    cover = prune(problem, np.array(chosen), target, order=chosen[::-1], directions=state.W)
    return _result(problem, cover, "greedy", t0, target, rounds=rounds, directions=state.W)
