"""Proven lower bounds and the deterministic plan budget (issue 25).

Oracles: the minimum cover of a small problem by enumerating subsets, smallest first
(a subset covers iff its hull's Gamma meets the target), in 6-D as in the plane.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.cover import CoverProblem, exact, solve
from planner.cover.bound import lp_bound
from planner.cover.problem import _SLACK
from planner.peers.compare import compare, markdown
from planner.planar.part import Part
from planner.planar.probes import candidates
from planner.planar.strategy import plan
from planner.plans.run import fixed_k


def _brute_minimum(problem: CoverProblem, target: float, most: int) -> int | None:
    """Fewest elements whose Gamma meets ``target`` (None if none of at most ``most``)."""
    n = problem.n_elements
    for size in range(problem.min_elements, min(most, n) + 1):
        for subset in itertools.combinations(range(n), size):
            if problem.gamma(np.array(subset)) <= target * (1.0 + _SLACK):
                return size
    return None


def _random_problem(seed: int, n: int, d: int, spread: float = 0.6) -> CoverProblem:
    """Gradients near the axes and their mixtures: covers need more than d probes."""
    rng = np.random.default_rng(seed)
    base = np.vstack([np.eye(d), rng.normal(size=(n - d, d))])
    G = base + spread * rng.normal(size=base.shape)
    return CoverProblem(G, eps=0.025)


@pytest.mark.parametrize("seed", range(4))
def test_6d_bounds_never_exceed_the_brute_force_minimum(seed):
    pr = _random_problem(seed, 10, 6)
    target = 1.05 * pr.gamma_all
    optimum = _brute_minimum(pr, target, 10)
    assert optimum is not None
    for method in ("greedy", "bg", "auto"):
        r = solve(pr, target, method)
        assert pr.dim <= r.lower_bound <= optimum <= r.count, method
        assert r.optimal == (r.lower_bound >= r.count), method
    ex = exact(pr, target, time_limit=60)
    assert ex.optimal and ex.count == optimum == ex.lower_bound


def test_6d_exact_proves_a_bound_above_the_dimension():
    """The trivial bound is d = 6; the lazy MILP proves the true minimum above it."""
    found = []
    for seed in range(12):
        pr = _random_problem(seed, 11, 6, spread=0.9)
        target = 1.02 * pr.gamma_all
        optimum = _brute_minimum(pr, target, 11)
        ex = exact(pr, target, time_limit=60)
        assert ex.lower_bound <= optimum
        if optimum > 6:
            assert ex.optimal and ex.lower_bound == optimum > 6
            found.append(seed)
            break
    assert found  # the family holds instances whose minimum is above d


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10**6),
    dim=st.sampled_from([3, 6]),
    extra=st.integers(1, 4),
    factor=st.floats(1.0, 1.5),
    n_dirs=st.integers(1, 40),
)
def test_lp_bound_never_exceeds_the_optimum(seed, dim, extra, factor, n_dirs):
    """Any unit directions are valid rows: the LP over them bounds the brute-force minimum."""
    pr = _random_problem(seed, dim + extra, dim)
    target = factor * pr.gamma_all
    rng = np.random.default_rng(seed + 1)
    W = rng.normal(size=(n_dirs, dim))
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    optimum = _brute_minimum(pr, target, pr.n_elements)
    assert optimum is not None
    assert lp_bound(pr, 2 * pr.eps / target, W) <= optimum


def test_exact_says_when_its_budget_or_the_time_limit_cut_it_short():
    pr = _random_problem(3, 11, 6, spread=0.9)
    target = 1.02 * pr.gamma_all
    by_nodes = exact(pr, target, time_limit=60, nodes=1)
    by_time = exact(pr, target, time_limit=1e-9)
    optimum = exact(pr, target, time_limit=60)
    for r in (by_nodes, by_time):
        assert r.lower_bound <= optimum.count <= r.count
    if not by_nodes.optimal:
        assert any("budget of 1 MILP nodes" in n for n in by_nodes.notes)
    if not by_time.optimal:
        assert any("time limit" in n for n in by_time.notes)


def test_the_default_plan_is_the_same_on_a_slow_clock(monkeypatch):
    """auto's exact budget counts MILP nodes, not seconds: a clock that jumps a second at
    every reading (a loaded machine) gives the same plan. With the old 1 s budget the
    t-slot in the 1-norm took 7 probes under load and 6 quiet."""
    part = Part.builtin("t-slot")
    quiet = plan(part, sigma=0.5, eps=0.025, norm="1", time_limit=1e7)
    real = time.perf_counter
    ticks = [0.0]

    def slow() -> float:
        ticks[0] += 1.0
        return real() + ticks[0]

    monkeypatch.setattr(time, "perf_counter", slow)
    loaded = plan(part, sigma=0.5, eps=0.025, norm="1", time_limit=1e7)
    monkeypatch.undo()
    assert ticks[0] > 10  # the clock was read, and jumped
    assert [p.to_dict() for p in loaded.probes] == [p.to_dict() for p in quiet.probes]
    assert loaded.count == quiet.count == 6 and loaded.lower_bound == quiet.lower_bound


def _slow_clock(monkeypatch, step: float) -> list[float]:
    """time.perf_counter jumping ``step`` seconds at every reading; returns the jumps."""
    real = time.perf_counter
    ticks = [0.0]

    def slow() -> float:
        ticks[0] += step
        return real() + ticks[0]

    monkeypatch.setattr(time, "perf_counter", slow)
    return ticks


@pytest.mark.parametrize("method", ["bg", "auto"])
def test_fixed_k_stops_at_its_time_limit_and_says_so(monkeypatch, method):
    """compare's fixed-k rows overran their limit (planner-bg: 40 s at 10 s): bisection
    steps had a 1 s minimum each and the swaps on Gamma no deadline."""
    G = candidates(Part.builtin("t-slot"), 0.5).gradients
    pr = CoverProblem(G, 0.025)
    quiet = fixed_k(pr, 4, method, 0, 1e7)
    assert not quiet.timed_out
    ticks = _slow_clock(monkeypatch, 0.5)
    r = fixed_k(CoverProblem(G, 0.025), 4, method, 0, 3.0)
    monkeypatch.undo()
    assert r.timed_out and any("time limit" in n for n in r.notes)
    assert len(r.probes) <= 4 and np.isfinite(r.gamma) and r.gamma >= quiet.gamma * (1 - 1e-9)
    assert ticks[0] > 3.0


def test_compare_marks_the_rows_the_time_limit_cut(monkeypatch):
    cands = candidates(Part.builtin("t-slot"), 0.5)
    _slow_clock(monkeypatch, 0.5)
    c = compare(cands, 0.025, ks=(4,), exact_limit=2.0, random_draws=3)
    monkeypatch.undo()
    assert 4 in c.timed_out.get("planner-bg", set())
    assert "(time limit)" in markdown(c)
    assert c.to_dict()["timed_out"]["planner-bg"] == [4]
