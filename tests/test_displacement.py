"""Displacement polytope S, Gamma in three norms, the dual, degenerate inputs, witnesses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import linprog

from planner.core.displacement import gamma, gamma_dual, rank, vertices, witness
from planner.planar.part import Part
from planner.planar.probes import candidates


def _random_G(rng, k):
    return rng.normal(size=(k, 3))


@pytest.mark.parametrize("k", [3, 4, 8, 40, 400])
def test_primal_and_dual_gamma_agree(k, rng):
    for _ in range(5):
        G = _random_G(rng, k)
        assert_allclose(gamma(G, 0.3, "2"), gamma_dual(G, 0.3), rtol=1e-9)


@pytest.mark.parametrize("name", ["triangle", "star", "gear:30", "random:500:2"])
def test_primal_and_dual_agree_on_part_candidates(name):
    c = candidates(Part.builtin(name), 0.2)
    assert_allclose(gamma(c.gradients, 0.025, "2"), gamma_dual(c.gradients, 0.025), rtol=1e-9)


@pytest.mark.parametrize("norm", ["1", "inf"])
def test_gamma_matches_linear_programs(norm, rng):
    """For 1 and inf the maximum of a polyhedral norm over S is a finite set of LPs."""
    G = _random_G(rng, 7)
    A = np.vstack([G, -G])
    b = np.full(14, 2 * 0.1)
    signs = (
        [np.array(s) for s in np.ndindex(2, 2, 2)]
        if norm == "1"
        else [np.eye(3)[i] * sgn for i in range(3) for sgn in (1, -1)]
    )
    best = 0.0
    for s in signs:
        c = -(2 * s - 1.0) if norm == "1" else -s
        res = linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * 3, method="highs")
        best = max(best, -res.fun)
    assert_allclose(gamma(G, 0.1, norm), best, rtol=1e-9)


def test_gamma_is_linear_in_eps(rng):
    G = _random_G(rng, 10)
    for norm in ("1", "2", "inf"):
        assert_allclose(gamma(G, 0.2, norm), 4 * gamma(G, 0.05, norm), rtol=1e-12)


def test_adding_a_probe_never_increases_gamma(rng):
    G = _random_G(rng, 30)
    for norm in ("1", "2", "inf"):
        values = [gamma(G[:k], 0.1, norm) for k in range(3, 31)]
        assert all(b <= a * (1 + 1e-12) for a, b in zip(values, values[1:], strict=False))


@pytest.mark.parametrize(
    "G",
    [
        np.zeros((0, 3)),
        np.array([[1.0, 0, 0], [0, 1, 0]]),
        np.array([[1.0, 0, 0], [0, 1, 0], [1, 1, 0], [2, -1, 0]]),  # all in a plane
        np.array([[1.0, 0, 0]] * 5),
    ],
)
def test_rank_deficient_gives_infinite_gamma_not_a_crash(G):
    assert rank(G) < 3
    assert gamma(G, 0.1) == math.inf
    assert gamma_dual(G, 0.1) == math.inf
    assert vertices(G, 0.1) is None


def test_nearly_coplanar_dual_points_do_not_raise():
    """A nearly circular part: theta barely changes any reading (tiny third column)."""
    n = 720
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    part = Part(np.column_stack([np.cos(a), np.sin(a)]) * 20)
    c = candidates(part, 0.001)
    assert np.abs(c.gradients[:, 2]).max() < 1e-2  # vs 1 for x and y
    g = gamma(c.gradients, 0.025)
    assert math.isfinite(g) and g > 0
    assert_allclose(g, gamma_dual(c.gradients, 0.025), rtol=1e-6)
    G = np.array([[1, 0, 1e-13], [0, 1, -1e-13], [-1, 1, 2e-13], [1, 1, 1e-13]], float)
    assert gamma(G, 0.1) > 1e10 or gamma(G, 0.1) == math.inf
    assert gamma_dual(G, 0.1) > 1e10 or gamma_dual(G, 0.1) == math.inf


def test_witness_is_a_vertex_explained_by_both_poses(rng):
    part = Part.builtin("triangle")
    c = candidates(part, 0.5)
    eps = 0.025
    w = witness(c.gradients, eps, part.radius, "2")
    assert_allclose(w.gamma, gamma(c.gradients, eps), rtol=1e-12)
    assert_allclose(np.linalg.norm(w.weighted), w.gamma, rtol=1e-12)
    # Readings r = nominal + offsets are within eps of both nominal and witness predictions.
    assert (np.abs(w.reading_offsets) <= eps * (1 + 1e-9)).all()
    assert (np.abs(c.gradients @ w.weighted - w.reading_offsets) <= eps * (1 + 1e-9)).all()
    # At a vertex, three constraints are tight.
    assert (np.isclose(np.abs(c.gradients @ w.weighted), 2 * eps, rtol=1e-9)).sum() >= 3


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_one_coordinate_gamma_is_the_strongest_row(norm):
    # Found by review: qhull needs two dimensions, so --dofs x crashed.
    rng = np.random.default_rng(5)
    for _ in range(20):
        g = rng.normal(size=(int(rng.integers(1, 6)), 1))
        expected = 2 * 0.025 / np.abs(g).max()
        assert gamma(g, 0.025, norm) == pytest.approx(expected, rel=1e-12)
    assert gamma(np.zeros((3, 1)), 0.025, norm) == math.inf
