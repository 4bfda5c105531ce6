"""Covers: every method meets its target (certified by hull) and never beats exact."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.core.displacement import gamma
from planner.cover import CoverProblem, best_with_k, bronnimann_goodrich, exact, greedy, solve
from planner.errors import PlanError
from planner.planar.part import Part
from planner.planar.probes import candidates

PARTS = [
    "triangle",
    "rectangle",
    "l-bracket",
    "star",
    "gear:12",
    "random:40:1",
    "random:60:2:twist",
]


def _problem(name, norm="2", sigma=0.5):
    c = candidates(Part.builtin(name), sigma, norm)
    return CoverProblem(c.gradients, 0.025, norm)


@pytest.mark.parametrize("name", PARTS)
@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_every_method_meets_its_target_and_exact_is_never_beaten(name, norm):
    pr = _problem(name, norm)
    target = pr.gamma_all * 1.1
    results = {
        "bg": bronnimann_goodrich(pr, target, seed=1),
        "greedy": greedy(pr, target),
        "exact": exact(pr, target, time_limit=60),
    }
    for method, r in results.items():
        # Independent check: Gamma recomputed from the chosen gradients.
        assert gamma(pr.G[r.probes], pr.eps, norm) <= target * (1 + 1e-9), method
        assert r.count == len(set(r.probes.tolist()))
    assert results["exact"].optimal
    assert results["exact"].lower_bound == results["exact"].count
    for method in ("bg", "greedy"):
        assert results[method].count >= results["exact"].count, method


def test_same_seed_same_cover():
    pr = _problem("gear:12")
    t = pr.gamma_all * 1.1
    a = bronnimann_goodrich(pr, t, seed=7)
    b = bronnimann_goodrich(pr, t, seed=7)
    assert a.elements.tolist() == b.elements.tolist()


def test_unreachable_target_says_best_reachable():
    pr = _problem("triangle")
    with pytest.raises(PlanError, match="unreachable.*best reachable Gamma"):
        solve(pr, pr.gamma_all * 0.5, "bg")


def test_zero_tolerance_is_reachable():
    pr = _problem("rectangle")
    r = solve(pr, pr.gamma_all, "exact")
    assert r.gamma <= pr.gamma_all * (1 + 1e-9)


def test_groups_are_all_or_none():
    c = candidates(Part.builtin("rectangle"), 0.5)
    # Group the two probes of each edge (a two-beam array per edge).
    groups = [np.flatnonzero(c.edges == e) for e in range(4)]
    pr = CoverProblem(c.gradients, 0.025, groups=groups)
    for method in ("bg", "greedy", "exact"):
        r = solve(pr, pr.gamma_all * 1.5, method)
        chosen = set(r.probes.tolist())
        for g in groups:
            assert set(g.tolist()) <= chosen or not (set(g.tolist()) & chosen)


def test_costs_steer_exact_and_greedy_to_cheap_probes():
    c = candidates(Part.builtin("l-bracket"), 0.5)
    unit = CoverProblem(c.gradients, 0.025)
    target = unit.gamma_all * 1.3
    base = exact(unit, target)
    costs = np.ones(len(c))
    costs[base.elements] = 10.0  # make the unit-cost optimum expensive
    pr = CoverProblem(c.gradients, 0.025, costs=costs)
    for method in ("exact", "greedy"):
        r = solve(pr, target, method)
        assert r.cost <= costs[base.elements].sum()
    r = exact(pr, target)
    assert r.optimal and r.cost < costs[base.elements].sum()


def test_fixed_k_exact_is_never_beaten():
    pr = _problem("star")
    ex = best_with_k(pr, 4, "exact", time_limit=120)
    for method in ("bg", "greedy"):
        r = best_with_k(pr, 4, method)
        assert r.count <= 4
        assert r.gamma >= ex.gamma * (1 - 2e-4)
    assert ex.count <= 4 and ex.bracket[0] <= ex.gamma


def test_too_few_probes_for_fixed_k():
    with pytest.raises(PlanError, match="at least 3"):
        best_with_k(_problem("triangle"), 2)


def test_bad_groups_and_costs():
    G = np.eye(3)
    with pytest.raises(PlanError, match="partition"):
        CoverProblem(G, 0.1, groups=[[0, 1]])
    with pytest.raises(PlanError, match="positive"):
        CoverProblem(G, 0.1, costs=[1, 0, 1])


def test_weighted_sample_is_distinct_and_proportional():
    from planner.cover.bg import _weighted_sample

    rng = np.random.default_rng(0)
    w = np.array([8.0, 4.0, 2.0, 1.0, 1.0])
    counts = np.zeros(5)
    for _ in range(4000):
        s = _weighted_sample(rng, w, 1)
        counts[s] += 1
    np.testing.assert_allclose(counts / 4000, w / w.sum(), atol=0.03)
    for _ in range(200):
        s = _weighted_sample(rng, w, 3)
        assert len(set(s.tolist())) == 3
    # Weight concentrated on fewer elements than asked for still gives distinct ones.
    spiky = np.array([1e300, 1e-300, 1e-300, 1e-300])
    assert len(set(_weighted_sample(rng, spiky, 3).tolist())) == 3


def test_smallest_subcover_finds_the_minimum_inside_a_cover():
    from planner.cover import smallest_subcover

    pr = _problem("rectangle")
    target = pr.gamma_all * 1.3
    sub = smallest_subcover(pr, np.arange(pr.n_elements), target)
    assert len(sub) == exact(pr, target).count
    assert not len(pr.violations(sub, target, most=1)[0])


@pytest.mark.parametrize("dim, n", [(4, 40), (6, 12)])
def test_covers_are_generic_in_the_gradient_dimension(dim, n):
    rng = np.random.default_rng(dim)
    G = rng.normal(size=(n, dim))
    pr = CoverProblem(G, 0.025)
    assert pr.dim == dim and pr.min_elements == dim
    target = pr.gamma_all * 1.2
    ex = exact(pr, target, time_limit=60)
    assert ex.optimal and ex.count >= dim
    for method in ("bg", "greedy", "auto"):
        r = solve(pr, target, method)
        assert gamma(G[r.probes], pr.eps) <= target * (1 + 1e-9), method
        assert r.count >= ex.count, method
    with pytest.raises(PlanError, match=f"at least {dim} probes"):
        best_with_k(pr, dim - 1)


@settings(max_examples=25, deadline=None)
@given(
    dim=st.integers(2, 4),
    n=st.integers(5, 9),
    seed=st.integers(0, 2**16),
    slack=st.floats(0.05, 1.0),
)
def test_exact_matches_brute_force_and_heuristics_never_beat_it(dim, n, seed, slack):
    from itertools import combinations

    G = np.random.default_rng(seed).normal(size=(n, dim))
    pr = CoverProblem(G, 0.5)
    target = pr.gamma_all * (1 + slack)
    # Independent oracle: the smallest subset whose Gamma (by hull) meets the target.
    brute = next(
        k
        for k in range(dim, n + 1)
        if any(gamma(G[list(s)], 0.5) <= target * (1 + 1e-9) for s in combinations(range(n), k))
    )
    ex = exact(pr, target, time_limit=60)
    assert ex.optimal and ex.count == brute and ex.lower_bound == brute
    for method in ("bg", "greedy", "auto"):
        assert solve(pr, target, method).count >= brute, method


@pytest.mark.parametrize("name", ["l-bracket", "gear:12", "random:60:2:twist"])
def test_every_method_reports_a_valid_lower_bound(name):
    pr = _problem(name)
    target = pr.gamma_all * 1.1
    optimum = exact(pr, target, time_limit=60)
    assert optimum.optimal
    for method in ("bg", "greedy", "exact", "auto"):
        r = solve(pr, target, method)
        # A proven bound: never above the optimum, and at least the d probes S needs.
        assert r.lower_bound is not None, method
        assert pr.dim <= r.lower_bound <= optimum.count, method
        assert r.optimal == (r.lower_bound >= r.cost), method


def test_exact_out_of_time_is_never_worse_than_the_heuristics():
    pr = _problem("random:60:2:twist")
    target = pr.gamma_all * 1.1
    bg = bronnimann_goodrich(pr, target, seed=0)
    gr = greedy(pr, target)
    r = exact(pr, target, time_limit=1e-3)
    assert r.count <= min(bg.count, gr.count)
    assert r.lower_bound is not None and r.lower_bound <= r.count


def test_bg_out_of_time_returns_greedys_certified_cover():
    """bg once pruned the whole candidate set on expiry: 200 s on 376 6-D candidates
    where bg itself takes 0.4 s, so a time limit made it 500 times slower."""
    pr = _problem("random:60:2:twist")
    target = pr.gamma_all * 1.1
    r = bronnimann_goodrich(pr, target, seed=0, time_limit=0.0)
    assert r.method == "greedy" and any("limit" in n for n in r.notes)
    assert r.elements.tolist() == greedy(pr, target).elements.tolist()
    assert r.gamma <= target and r.gamma == pr.gamma(r.elements)


def test_restricted_problem_keeps_gradients_groups_and_costs():
    from planner.cover.subsets import restrict

    c = candidates(Part.builtin("rectangle"), 0.5)
    groups = [np.flatnonzero(c.edges == e) for e in range(4)]
    pr = CoverProblem(c.gradients, 0.025, groups=groups, costs=[1.0, 2.0, 3.0, 4.0])
    sub = restrict(pr, np.array([3, 1]))
    assert sub.costs.tolist() == [4.0, 2.0]
    np.testing.assert_array_equal(sub.G[sub.groups[0]], pr.G[pr.groups[3]])
    assert sub.gamma(np.array([0, 1])) == pr.gamma(np.array([1, 3]))


# --- Large candidate sets (issue 12): cutting-plane Gamma_all, pooled auto, swaps ---


@settings(max_examples=30, deadline=None)
@given(
    dim=st.sampled_from([3, 4, 6]),
    n=st.integers(10, 400),
    seed=st.integers(0, 10_000),
    norm=st.sampled_from(["1", "2", "inf"]),
    spread=st.floats(0.05, 1.0),
)
def test_cutting_plane_gamma_matches_the_full_hull(dim, n, seed, norm, spread):
    from planner.cover.large import cut_gamma

    rng = np.random.default_rng(seed)
    # Anisotropic gradients (thin polytopes, as nearly circular parts give).
    G = rng.normal(size=(n, dim)) * np.geomspace(1.0, spread, dim)
    cut = cut_gamma(G, 0.01, norm)
    exact_gamma = gamma(G, 0.01, norm)
    # Both are hull computations on well-conditioned (whitened) rows: they agree to
    # rounding; the cut stops within a relative 1e-10 of the optimum, from above.
    assert cut.gamma == pytest.approx(exact_gamma, rel=1e-9)
    assert gamma(G[cut.core], 0.01, norm) == pytest.approx(exact_gamma, rel=1e-9)


def _large_problem(name="random:2200:3:star", groups=False):
    from planner.cover.large import LARGE_ABOVE

    part = Part.builtin(name)
    sigma = 0.05 * float(part.edge_lengths.mean())
    c = candidates(part, sigma)
    assert len(c.gradients) > LARGE_ABOVE  # the large path, not the full hull
    if not groups:
        return CoverProblem(c.gradients, sigma / 20), c
    pairs = [np.arange(k, min(k + 2, len(c.gradients))) for k in range(0, len(c.gradients), 2)]
    return CoverProblem(c.gradients, sigma / 20, groups=pairs), c


def test_large_gamma_all_is_the_hull_gamma():
    pr, c = _large_problem()
    assert pr.large
    assert pr.gamma_all == pytest.approx(gamma(pr.G, pr.eps, "2"), rel=1e-9)
    assert pr.gamma(pr.core_elements) == pytest.approx(pr.gamma_all, rel=1e-9)


def test_large_auto_is_certified_and_no_worse_than_bg_on_everything():
    pr, _ = _large_problem()
    target = pr.gamma_all * 1.1
    r = solve(pr, target, "auto")
    assert any("pool" in note for note in r.notes)
    # Independent check: Gamma recomputed from the chosen gradients of the full set.
    assert gamma(pr.G[r.probes], pr.eps, "2") <= target * (1 + 1e-9)
    bg = bronnimann_goodrich(pr, target, seed=0)
    assert r.count <= bg.count
    assert pr.dim <= r.lower_bound <= r.count


def test_large_groups_map_the_core_to_their_elements():
    pr, _ = _large_problem(groups=True)
    core = pr.core_elements
    assert set(pr.probes_of(core).tolist()) >= set(pr.cut.core.tolist())
    r = solve(pr, pr.gamma_all * 1.1, "auto")
    for e in r.elements:  # all or none
        assert set(pr.groups[e].tolist()) <= set(r.probes.tolist())
    assert gamma(pr.G[r.probes], pr.eps, "2") <= pr.gamma_all * 1.1 * (1 + 1e-9)


@settings(max_examples=10, deadline=None)
@given(n=st.integers(8, 40), seed=st.integers(0, 10_000), slack=st.floats(0.05, 0.6))
def test_swaps_never_grow_a_cover_and_keep_it_certified(n, seed, slack):
    from planner.cover.swap import swap_down

    G = np.random.default_rng(seed).normal(size=(n, 3))
    pr = CoverProblem(G, 0.01)
    target = pr.gamma_all * (1 + slack)
    start = np.arange(n)  # the whole set: a valid, maximally redundant cover
    rho = 2 * pr.eps / target
    out = swap_down(pr, start, target, rho, np.eye(3))
    assert len(out) <= n
    assert gamma(G[out], 0.01, "2") <= target * (1 + 1e-9)
    # Two-for-one swaps from the whole set reach at most the optimum's neighbourhood;
    # they can never go below the true optimum.
    assert len(out) >= exact(pr, target, time_limit=60).count


def test_bg_with_known_ranges_is_certified_and_reproducible():
    pr = _problem("random:60:2:twist")
    target = pr.gamma_all * 1.1
    W = greedy(pr, target).directions
    a = bronnimann_goodrich(pr, target, seed=3, directions=W)
    b = bronnimann_goodrich(pr, target, seed=3, directions=W)
    assert a.elements.tolist() == b.elements.tolist()
    assert gamma(pr.G[a.probes], pr.eps, "2") <= target * (1 + 1e-9)
    assert a.count >= exact(pr, target, time_limit=60).count


def test_fixed_k_claims_optimal_only_with_a_proof():
    # Found by review: on the block-pocket's 6-D candidates, best_with_k(k=6) returned
    # bg's result flagged optimal with a "bracket" [0.144616, 0.144625], while the
    # A-optimal pick of 6 probes reaches 0.1407.
    from planner.peers.select import a_optimal
    from planner.spatial.mesh import Mesh
    from planner.spatial.probes import spatial_candidates

    c = spatial_candidates(Mesh.builtin("block-pocket"), 0.5, "2")
    p = CoverProblem(c.gradients, 0.025, "2")
    peer = gamma(c.gradients[a_optimal(c.gradients, 6)], 0.025, "2")
    for method in ("bg", "auto"):
        r = best_with_k(p, 6, method=method, time_limit=3)
        assert r.bracket[0] <= peer * (1 + 1e-9)
        if r.optimal:
            assert r.gamma <= peer * (1 + 1e-4)


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
@pytest.mark.parametrize("d", [3, 6])
def test_rank_deficient_sets_on_the_cutting_plane_path_are_unbounded_at_once(d, norm):
    # Review: a null direction of G looped forever in cut_gamma's unbounded branch.
    import signal

    from planner.cover.large import LARGE_ABOVE, LARGE_ABOVE_6D, cut_gamma

    n = (LARGE_ABOVE if d < 6 else LARGE_ABOVE_6D) + 10
    G = np.random.default_rng(d).normal(size=(n, d))
    G[:, -1] = 0.5 * G[:, 0] + G[:, 1]  # every row orthogonal to (0.5, 1, 0.., -1)
    signal.signal(signal.SIGALRM, lambda *_: pytest.fail("cut_gamma did not return"))
    signal.alarm(30)
    try:
        assert cut_gamma(G, 0.025, norm).gamma == np.inf
        assert CoverProblem(G, 0.025, norm).gamma_all == np.inf
    finally:
        signal.alarm(0)
