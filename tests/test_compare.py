"""Peers return k distinct valid candidates; the exact fixed-k optimum is never beaten."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.displacement import gamma
from planner.cover import CoverProblem, best_with_k
from planner.errors import PlanError
from planner.peers.compare import compare, markdown, plot_comparison
from planner.peers.select import (
    PEERS,
    a_optimal,
    d_optimal,
    e_optimal,
    joshi_boyd,
    max_min,
    peer_select,
    random_subsets,
    three_two_one,
)
from planner.planar.part import Part
from planner.planar.probes import candidates


@pytest.fixture(scope="module", params=["l-bracket", "star", "random:60:4"])
def cands(request):
    return candidates(Part.builtin(request.param), 0.3)


@pytest.mark.parametrize("k", [3, 4, 6])
def test_every_peer_returns_k_distinct_candidates(cands, k):
    G = cands.gradients
    picks = {
        "3-2-1": three_two_one(cands, k),
        "d-optimal": d_optimal(G, k),
        "e-optimal": e_optimal(G, k),
        "a-optimal": a_optimal(G, k),
        "joshi-boyd": joshi_boyd(G, k),
        "max-min": max_min(G, k, 0.025),
        "random": random_subsets(len(G), k, 3)[0],
    }
    assert set(picks) == set(PEERS)
    for name, idx in picks.items():
        assert len(idx) == k and len(set(idx.tolist())) == k, name
        assert ((0 <= idx) & (idx < len(G))).all(), name


def test_d_optimal_swaps_reach_a_local_optimum(cands):
    G = cands.gradients
    idx = d_optimal(G, 4)

    def logdet(s):
        return np.linalg.slogdet(G[s].T @ G[s] + 1e-9 * np.eye(3))[1]

    base = logdet(idx)
    for pos in range(4):
        for j in range(len(G)):
            if j not in idx:
                trial = idx.copy()
                trial[pos] = j
                assert logdet(trial) <= base + 1e-9


# Each part at the counts that exercise both exact paths (enumeration: l-bracket k=3;
# the MILP's bisection elsewhere) without running every part at every k.
@pytest.mark.parametrize("name, ks", [("l-bracket", (3, 4)), ("star", (4,)), ("random:60:4", (4,))])
def test_exact_fixed_k_is_never_beaten(name, ks):
    c = compare(candidates(Part.builtin(name), 0.3), 0.025, ks=ks, exact_limit=60)
    for k in c.ks:
        assert c.exact_finished[k]
        for m, values in c.gamma.items():
            assert values[k] >= c.gamma["exact"][k] * (1 - 1e-4), (m, k)
        # The bracket's lower end is a proven bound below the optimum.
        assert c.exact_lower[k] <= c.gamma["exact"][k]
    assert c.counts["exact"] <= min(v for v in c.counts.values() if v is not None)
    assert c.count_optimal and c.to_dict()["count_optimal"] is True


def test_exact_fixed_k_matches_brute_force_on_a_small_part():
    from itertools import combinations

    c = candidates(Part.builtin("l-bracket"), 0.5)
    pr = CoverProblem(c.gradients, 0.025)
    brute = min(gamma(c.gradients[list(s)], 0.025) for s in combinations(range(len(c)), 3))
    r = best_with_k(pr, 3, "exact")
    assert r.optimal
    np.testing.assert_allclose(r.gamma, brute, rtol=1e-4)


def test_markdown_reports_the_tolerance_it_was_given():
    c = compare(candidates(Part.builtin("rectangle"), 0.5), 0.025, ks=(3,), tolerance=0.3)
    assert c.tolerance == 0.3 and c.to_dict()["tolerance"] == 0.3
    np.testing.assert_allclose(c.target, 1.3 * c.gamma_all, rtol=1e-12)
    assert "(tolerance 0.3)" in markdown(c) and "(tolerance 0.1)" not in markdown(c)


def test_bad_comparison_inputs_are_plan_errors():
    c = candidates(Part.builtin("rectangle"), 0.5)
    with pytest.raises(PlanError, match="at least 3"):
        compare(c, 0.025, ks=(2,))
    with pytest.raises(PlanError, match="no k in the list fits"):
        compare(c, 0.025, ks=(len(c) + 1,))
    with pytest.raises(PlanError, match="tolerance"):
        compare(c, 0.025, ks=(3,), tolerance=-1)
    with pytest.raises(PlanError, match="peer must be one of"):
        peer_select("nosuch", c, 3, 0.025)


def test_plot_comparison_writes_a_png_without_pyplot_state(tmp_path):
    import matplotlib.pyplot as plt

    c = compare(candidates(Part.builtin("rectangle"), 0.5), 0.025, ks=(3, 4))
    before = plt.get_fignums()
    plot_comparison(c, tmp_path / "c.png")
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"
    assert plt.get_fignums() == before


def test_design_peers_work_in_higher_dimensions():
    rng = np.random.default_rng(3)
    G = rng.normal(size=(30, 6))
    for fn in (d_optimal, e_optimal, a_optimal, joshi_boyd):
        idx = fn(G, 7)
        assert len(set(idx.tolist())) == 7
        assert np.linalg.matrix_rank(G[idx]) == 6, fn.__name__
    idx = max_min(G, 7)
    assert np.isfinite(gamma(G[idx], 0.025))


# -- 6-D peers (meshes) ----------------------------------------------------------------
@pytest.fixture(scope="module")
def pocket():
    from planner.spatial.mesh import Mesh
    from planner.spatial.probes import spatial_candidates

    return spatial_candidates(Mesh.builtin("block-pocket"), 0.5)


def test_spatial_three_two_one_uses_three_independent_datums(pocket):
    from planner.peers.select import three_two_one_spatial

    idx = three_two_one_spatial(pocket, 6)
    facets, counts = np.unique(pocket.facets[idx], return_counts=True)
    assert sorted(counts.tolist()) == [1, 2, 3]
    primary = facets[counts == 3][0]
    areas = pocket.mesh.facets.areas
    assert areas[primary] == areas[np.unique(pocket.facets)].max()
    normals = pocket.mesh.facets.normals[facets]
    assert abs(np.linalg.det(normals)) > 1e-3  # the datums fix all six DOF
    # Locators travel along their datum's normal.
    assert np.allclose(-pocket.directions[idx] @ np.eye(3), pocket.normals[idx], atol=1e-9)
    assert len(np.unique(three_two_one_spatial(pocket, 11))) == 11


def test_best_addition_matches_brute_force():
    from planner.peers.select import best_addition

    rng = np.random.default_rng(3)
    for trial in range(6):
        G = rng.normal(size=(25, 6))
        chosen = list(rng.choice(25, 5 + trial % 3, replace=False))
        rest = np.setdiff1d(np.arange(25), chosen)
        j, value = best_addition(G, chosen, rest, 0.025, ["2", "1", "inf"][trial % 3])
        brute = [gamma(G[[*chosen, r]], 0.025, ["2", "1", "inf"][trial % 3]) for r in rest]
        assert value == pytest.approx(min(brute), rel=1e-9)
        assert j == rest[int(np.argmin(brute))]


def test_batched_design_greedy_matches_one_at_a_time(pocket):
    G = pocket.gradients
    chosen: list[int] = []
    for _ in range(8):  # the greedy stage by hand, one slogdet per candidate
        rest = [j for j in range(len(G)) if j not in chosen]
        scores = [
            np.linalg.slogdet(G[[*chosen, j]].T @ G[[*chosen, j]] + 1e-9 * np.eye(6))[1]
            for j in rest
        ]
        chosen.append(rest[int(np.argmax(scores))])
    from planner.peers.design import _crit_logdet, _greedy_then_swaps

    assert _greedy_then_swaps(G, 8, _crit_logdet, swaps=0).tolist() == sorted(chosen)


def test_max_min_is_a_prefix_order(pocket):
    from planner.peers.select import max_min_order

    order = max_min_order(pocket.gradients, 9, 0.025)
    assert max_min_order(pocket.gradients, 7, 0.025) == order[:7]
    assert max_min_order(pocket.gradients, 9, 0.025, start=order[:7]) == order


def test_spatial_compare_planner_no_worse_than_any_peer(pocket):
    # k = 6 on the block-pocket is the close call (A-optimal 0.1407, E-optimal 0.1499,
    # the cover alone 0.1417); tolerance 0.5 keeps the counts' covers small.
    c = compare(pocket, 0.025, ks=(6,), exact_limit=3.0, count_cap=14, tolerance=0.5)
    assert c.ks == [6] and set(c.gamma) >= {*PEERS, "planner", "planner-bg", "exact"}
    best_peer = min(c.gamma[m][6] for m in PEERS if 6 in c.gamma[m])
    assert c.gamma["planner"][6] <= best_peer * (1 + 1e-9)
    assert c.gamma["planner"][6] <= c.gamma["planner-bg"][6] * (1 + 1e-9)
    for m, values in c.gamma.items():  # the exact search's bracket is a proven bound
        assert values[6] >= c.exact_lower[6] * (1 - 1e-9), m
    # The exact cover's proven lower bound on the count holds for every method's count.
    assert c.count_lower is not None and c.count_lower >= 6
    assert all(v >= c.count_lower for v in c.counts.values() if v is not None)
    with pytest.raises(PlanError, match="at least 6"):
        compare(pocket, 0.025, ks=(4,))
