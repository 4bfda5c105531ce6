"""Missed ranges by vertex walks (planner/cover/separate.py) against the hull oracle.

The walk may only ever report a range the hull would report (a point of S beyond the
target); "none" always comes from a hull. Covers in 6-D stay certified by Gamma of
the chosen gradients, and planar covers are exactly what they were before the walks.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.core.displacement import gamma, norm_values
from planner.cover import CoverProblem, bronnimann_goodrich, greedy, solve
from planner.cover.separate import WALK_MIN_DIM, find_missed, missed_by_walk, walk
from planner.errors import PlanError
from planner.planar.part import Part
from planner.planar.probes import candidates

NORMS = ["1", "2", "inf"]


def _gradients(dim, n, seed, spread, degenerate):
    """Random rows, anisotropic; optionally with duplicates, antipodes or a lost rank."""
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(n, dim)) * np.geomspace(1.0, spread, dim)
    if degenerate == "duplicates":
        G = np.vstack([G, G[: n // 2]])
    elif degenerate == "antipodes":
        G = np.vstack([G, -G[: n // 2]])
    elif degenerate == "rank":
        G[:, -1] = 0.0  # the last coordinate unconstrained: S unbounded
    return G


@settings(max_examples=60, deadline=None)
@given(
    dim=st.sampled_from([3, 4, 6]),
    n=st.integers(6, 30),
    seed=st.integers(0, 10_000),
    norm=st.sampled_from(NORMS),
    spread=st.floats(0.05, 1.0),
    factor=st.floats(0.5, 1.5),
    degenerate=st.sampled_from([None, "duplicates", "antipodes"]),
)
def test_a_walk_reports_only_ranges_the_hull_confirms(
    dim, n, seed, norm, spread, factor, degenerate
):
    G = _gradients(dim, max(n, dim), seed, spread, degenerate)
    b = 0.05
    hull = gamma(G, b / 2, norm)  # Gamma by hull; eps = b / 2
    target = factor * hull
    starts = np.random.default_rng(seed + 1).normal(size=(4, dim))
    for u in starts:
        v = walk(G, b, norm, u)
        # Every walk ends inside S, so never beyond the farthest vertex.
        assert np.abs(G @ v).max() <= b * (1 + 1e-9)
        assert norm_values(v, norm) <= hull * (1 + 1e-9)
    found = missed_by_walk(G, b, norm, target, starts, most=4)
    for u in found:
        # A genuine missed range: unit in the m-norm, every row below rho = b / target.
        assert norm_values(u, norm) == pytest.approx(1.0, rel=1e-12)
        assert np.abs(G @ u).max() < b / target
    if len(found):
        assert hull > target


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(6, 24),
    seed=st.integers(0, 10_000),
    norm=st.sampled_from(NORMS),
    factor=st.floats(0.6, 1.6),
    degenerate=st.sampled_from([None, "duplicates", "antipodes", "rank"]),
)
def test_find_missed_gives_the_hulls_verdict_in_6d(n, seed, norm, factor, degenerate):
    G = _gradients(6, n, seed, 0.3, degenerate)
    p = CoverProblem(G, 0.025, norm)
    elements = np.arange(len(G))
    g = gamma(G, 0.025, norm)
    target = factor * (g if np.isfinite(g) else 1.0)
    known = np.random.default_rng(seed).normal(size=(5, 6))
    known /= norm_values(known, norm)[:, None]
    dirs, _ = find_missed(p, elements, target, known, most=3)
    hull_dirs, hull_gamma = p.violations(elements, target, most=1)
    assert bool(len(dirs)) == bool(len(hull_dirs))
    if degenerate == "rank":
        assert hull_gamma == np.inf and len(dirs)
    rho = 2 * 0.025 / target
    for u in dirs:
        assert np.abs(G @ u).max() < rho or not np.isfinite(g)


@pytest.mark.parametrize("norm", NORMS)
def test_the_walk_reaches_the_farthest_corner_of_a_box(norm):
    # S is the box |w_i| <= b / s_i: every vertex is a corner, all equally far in the
    # 2- and 1-norms, and the walk must reach one of them from any start.
    s = np.array([1.0, 2.0, 0.5, 1.0, 4.0, 1.0])
    G = np.diag(s)
    corner = 1.0 / s
    v = walk(G, 1.0, norm, np.array([1.0, 0.1, -0.3, 0.2, 0.05, 0.4]))
    assert norm_values(v, norm) == pytest.approx(float(norm_values(corner, norm)), rel=1e-12)


def test_walks_are_off_below_their_dimension():
    # Planar problems (d = 3) keep the hull's farthest vertex: find_missed is violations.
    G = np.random.default_rng(0).normal(size=(8, 3))
    p = CoverProblem(G, 0.025)
    assert WALK_MIN_DIM > 3
    t = 0.7 * p.gamma_all
    a, ga = find_missed(p, np.arange(8), t, np.eye(3))
    b, gb = p.violations(np.arange(8), t, most=1)
    np.testing.assert_array_equal(a, b)
    assert ga == gb


@settings(max_examples=12, deadline=None)
@given(
    n=st.integers(7, 9),
    seed=st.integers(0, 10_000),
    norm=st.sampled_from(NORMS),
    slack=st.floats(0.05, 0.8),
    degenerate=st.sampled_from([None, "duplicates", "antipodes"]),
)
def test_6d_covers_are_certified_and_never_beat_brute_force(n, seed, norm, slack, degenerate):
    G = _gradients(6, n, seed, 0.5, degenerate)
    p = CoverProblem(G, 0.025, norm)
    target = p.gamma_all * (1 + slack)
    # Independent oracle: the smallest subset whose Gamma (by hull) meets the target.
    brute = next(
        k
        for k in range(6, len(G) + 1)
        if any(
            gamma(G[list(c)], 0.025, norm) <= target * (1 + 1e-9)
            for c in combinations(range(len(G)), k)
        )
    )
    for method in ("bg", "greedy", "auto"):
        r = solve(p, target, method)
        assert gamma(G[r.probes], 0.025, norm) <= target * (1 + 1e-9), method
        assert r.count >= brute, method
        assert r.lower_bound <= brute, method


def test_6d_rank_deficient_candidates_are_refused_in_one_line():
    G = _gradients(6, 20, 3, 1.0, "rank")
    p = CoverProblem(G, 0.025)
    with pytest.raises(PlanError, match="unconstrained"):
        solve(p, 1.0, "auto")


def test_6d_bg_certifies_few_nets_by_hull_and_is_reproducible(monkeypatch):
    from planner.spatial.mesh import Mesh
    from planner.spatial.probes import spatial_candidates

    c = spatial_candidates(Mesh.builtin("block-pocket"), 0.5, "2")
    p = CoverProblem(c.gradients, 0.025, "2")
    target = p.gamma_all * 1.1
    hulls = []
    original = CoverProblem.violations

    def counted(self, *args, **kwargs):
        hulls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(CoverProblem, "violations", counted)
    a = bronnimann_goodrich(p, target, seed=4)
    monkeypatch.setattr(CoverProblem, "violations", original)
    b = bronnimann_goodrich(p, target, seed=4)
    assert a.elements.tolist() == b.elements.tolist()
    assert gamma(c.gradients[a.probes], 0.025, "2") <= target * (1 + 1e-9)
    # Most nets miss a range the walk finds: far fewer hulls than reweighting rounds.
    assert len(hulls) * 5 < a.rounds
    gr = greedy(p, target)
    assert gamma(c.gradients[gr.probes], 0.025, "2") <= target * (1 + 1e-9)


# Planar covers recorded before the walks existed (count, Gamma): the walks are off
# below WALK_MIN_DIM dimensions, so the counts must not move. Which probes reach that
# count is a tie break between near-equal candidates that rounding decides (numpy 2.4 /
# scipy 1.17 chose others than the versions these were recorded with, within the
# target), so only the count, the target and the cover's own Gamma are asserted.
# (bg and greedy only: auto's exact stage has a wall-clock budget.)
PLANAR = {
    ("l-bracket", "2", "bg"): 4,
    ("l-bracket", "inf", "greedy"): 3,
    ("t-slot", "1", "bg"): 7,
    ("t-slot", "2", "greedy"): 4,
    ("star", "2", "bg"): 5,
    ("star", "inf", "greedy"): 4,
    ("gear:12", "1", "bg"): 5,
    ("gear:12", "2", "greedy"): 6,
    ("random:40:1", "inf", "bg"): 3,
    ("random:40:1", "2", "greedy"): 5,
}


@pytest.mark.parametrize("name, norm, method", sorted(PLANAR))
def test_planar_cover_counts_are_unchanged(name, norm, method):
    c = candidates(Part.builtin(name), 0.5, norm)
    p = CoverProblem(c.gradients, 0.025, norm)
    target = p.gamma_all * 1.1
    r = solve(p, target, method)
    assert r.count == PLANAR[name, norm, method]
    assert len(set(r.probes.tolist())) == r.count
    # The reported Gamma is the chosen probes' own, re-derived here, and meets the target.
    assert gamma(c.gradients[r.probes], 0.025, norm) == pytest.approx(r.gamma, rel=1e-9)
    assert r.gamma <= target * (1 + 1e-9)


@pytest.mark.parametrize("fail", [False, True])
def test_6d_cutting_planes_match_the_hull_with_or_without_the_incremental_hull(fail, monkeypatch):
    import planner.cover.large as large

    if fail:  # qhull refusing the incremental hull must leave only fresh hulls

        def refuse(*args, **kwargs):
            raise large.QhullError("refused")

        monkeypatch.setattr(large, "ConvexHull", refuse)
    G = _gradients(6, 600, 11, 0.2, "antipodes")
    cut = large.cut_gamma(G, 0.01, "2")
    assert cut.gamma == pytest.approx(gamma(G, 0.01, "2"), rel=1e-9)
    assert gamma(G[cut.core], 0.01, "2") == pytest.approx(cut.gamma, rel=1e-12)
