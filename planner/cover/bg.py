"""Bronnimann-Goodrich iterative reweighting with weighted random nets (thesis section 7).

Draw a weighted net of the guessed size c; while some range misses it, double the
weights of that range's elements; grow c when the rounds allowed for it run out. After
a success, search downward (nets one smaller, from the concentrated weights), then take
the smallest certified subset of the final net. Each round is linear in n (vectorized);
the net-local steps do not depend on n.
"""

from __future__ import annotations

import math
import time

import numpy as np

from planner.cover.greedy import greedy
from planner.cover.problem import (
    CoverProblem,
    CoverResult,
    _check_target,
    _result,
    _unreachable,
)
from planner.cover.separate import WALK_MIN_DIM, find_missed
from planner.cover.subsets import prune, smallest_subcover

__all__ = ["bronnimann_goodrich"]


def bronnimann_goodrich(
    problem: CoverProblem,
    target: float,
    seed: int | None = 0,
    time_limit: float | None = None,
    directions: np.ndarray | None = None,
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
        Seconds; on expiry greedy's cover (:func:`planner.cover.greedy.greedy`,
        certified, and fast: 0.4 s for 376 6-D candidates, 1.8 s for 200,000 planar
        ones) is returned, with ``method="greedy"`` and a note saying why. (Pruning the
        whole candidate set, as bg once did, took 200 s on those 376.)
    directions : array_like, shape (m, d), optional
        Known ranges (unit directions, e.g. greedy's). When given, a net that misses
        one of the ranges found so far is reweighted by that range, without a hull;
        only nets that hit every known range are certified by hull (and a range they
        miss joins the known ones). Any missed range is a valid step of the method;
        this one costs a (net x m) product instead of a vertex enumeration.

    Returns
    -------
    CoverResult
        Certified by hull; ``method="bg"``, ``rounds`` the reweighting rounds. Its
        ``lower_bound`` is left to :func:`planner.cover.solve` (the LP bound).

    Raises
    ------
    PlanError
        When ``target`` is below Gamma_all (unreachable) or not a positive number.

    Examples
    --------
    On the t-slot's 56 candidates bg finds 3 probes (greedy takes 4), the same for the
    same seed:

    >>> from planner.cover import CoverProblem
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> p = CoverProblem(candidates(Part.builtin("t-slot"), 0.5).gradients, eps=0.025)
    >>> target = 1.1 * p.gamma_all
    >>> r = bronnimann_goodrich(p, target, seed=0)
    >>> r.method, r.count, bool(r.gamma <= target)
    ('bg', 3, True)
    >>> bronnimann_goodrich(p, target, seed=0).elements.tolist() == r.elements.tolist()
    True
    """
    t0 = time.perf_counter()
    target, rho = _check_target(problem, target)
    oracle = _Oracle(problem, target, rho, directions)
    rng = np.random.default_rng(seed)
    n = problem.n_elements
    min_size = problem.min_elements
    c = float(min_size)
    rounds = 0
    while True:
        weights = 1.0 / problem.costs
        size = min(n, int(math.ceil(c)))
        allowed = int(8 * c * math.log2(max(2.0, n / c))) + 10
        for _ in range(allowed):
            rounds += 1
            if time_limit is not None and time.perf_counter() - t0 > time_limit:
                fallback = greedy(problem, target, directions)
                fallback.notes = [
                    *fallback.notes,
                    f"bg stopped at its {time_limit:g} s limit after {rounds} rounds: "
                    "greedy's cover instead",
                ]
                fallback.elapsed_s = time.perf_counter() - t0
                fallback.timed_out = True
                return fallback
            net = _weighted_sample(rng, weights, size)
            dirs = oracle.missed(net)
            if not len(dirs):
                order = sorted(net, key=lambda e: (weights[e] / problem.costs[e], -e))
                cover = prune(problem, net, target, order=order, directions=oracle.known)
                cover, extra = _shrink(
                    problem, cover, target, weights, rng, rho, allowed, min_size, oracle
                )
                cover = smallest_subcover(problem, cover, target, directions=oracle.known)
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


class _Oracle:
    """A range the net misses: from the known ranges if any, else from the net's hull.

    From :data:`planner.cover.separate.WALK_MIN_DIM` dimensions on, the ranges found are
    always kept as known ones, and a vertex walk on the net's polytope is tried before
    the hull (:func:`planner.cover.separate.find_missed`): a 6-D hull of a net costs
    2-20 ms, a walk well under one, and a net is certified only by its hull.
    """

    def __init__(
        self, problem: CoverProblem, target: float, rho: float, directions: np.ndarray | None
    ) -> None:
        self.problem, self.target, self.rho = problem, target, rho
        self.walks = problem.dim >= WALK_MIN_DIM
        if directions is not None:
            self.known = np.atleast_2d(np.asarray(directions, float))
        else:
            self.known = np.zeros((0, problem.dim)) if self.walks else None

    def missed(self, net: np.ndarray) -> np.ndarray:
        """One direction no element of ``net`` hits (shape (1, d)), or none (certified)."""
        if self.known is not None and len(self.known):
            reach = self.problem.strength_of(net, self.known).max(axis=0)
            worst = int(np.argmin(reach))
            if reach[worst] < self.rho:
                return self.known[worst : worst + 1]
        if self.walks:
            dirs, _ = find_missed(self.problem, net, self.target, self.known, most=1)
        else:
            dirs, _ = self.problem.violations(net, self.target, most=1)
        if self.known is not None and len(dirs):
            self.known = np.vstack([self.known, dirs])
        return dirs


def _rescale(weights: np.ndarray, rounds: int) -> None:
    """Keep doubled weights finite: they at most double per round, so look every 256."""
    if rounds % 256 == 0:
        weights /= weights.max()


def _shrink(
    problem: CoverProblem,
    cover: np.ndarray,
    target: float,
    weights: np.ndarray,
    rng: np.random.Generator,
    rho: float,
    allowed: int,
    min_size: int,
    oracle: _Oracle,
) -> tuple[np.ndarray, int]:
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
            dirs = oracle.missed(net)
            if not len(dirs):
                best = prune(problem, net, target, directions=oracle.known)
                break
            np.multiply(w, 2.0, out=w, where=problem.hits(dirs[0], rho))
            _rescale(w, rounds)
        else:
            return best, rounds
        weights = w
    return best, rounds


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
