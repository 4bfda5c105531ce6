"""The finite-sigma certificate against independent oracles on the exact reading model.

Oracles: (1) the gradient drift bound against the largest drift found by sampling the
sigma-ball and its surface; (2) gamma_certified against a brute-force search (SLSQP
from many starts, toward the witness and at random) for the worst pair of poses in the
ball that explain the same readings within eps; hypothesis drives that search over
random parts and random sign patterns of worst-case readings.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import Part, plan
from planner.certificate.bound import (
    Drift,
    certified_for_subsets,
    certified_gamma,
    gradient_drift,
)
from planner.certificate.coupled import LineProbes
from planner.certificate.dispatch import certify, largest_closing_sigma
from planner.certificate.polytope import _vertex_bounds
from planner.core.displacement import gamma
from planner.core.interval import Interval
from planner.estimation.estimate import ReadingModel
from planner.planar.arc_model import reading_model_of
from planner.raycast import sample_ball
from planner.testing import worst_pair as _worst_pair

CYCLOID = Path(__file__).resolve().parents[2] / "shared" / "data" / "cad2d" / "125_cycloidal.DXF"

BUILTINS = ["triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12"]


def _weighted_jacobian(model: ReadingModel, poses: np.ndarray) -> np.ndarray:
    J = model.jacobian(poses)
    J[..., 2] /= model.part.radius
    return J


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
@pytest.mark.parametrize("name", ["rectangle", "t-slot", "gear:12", "random:80:5"])
def test_drift_bound_holds_and_is_tight_against_sampling(name, norm):
    s = plan(Part.resolve(name), norm=norm)
    c = certify(s)
    model = reading_model_of(s)
    rng = np.random.default_rng(7)
    R = s.part.radius
    poses = np.vstack(
        [
            sample_ball(rng, 20000, s.sigma, R, norm),
            sample_ball(rng, 20000, s.sigma, R, norm, surface=True),
        ]
    )
    deviation = _weighted_jacobian(model, poses) - s.gradients[None]
    sampled = np.linalg.norm(deviation, axis=2).max(0)
    assert (sampled <= c.drift.norm * (1 + 1e-12)).all(), sampled / c.drift.norm
    # Tight: sampling the surface reaches most of the enclosure (cells of 1/64 of the range).
    assert (sampled >= 0.9 * c.drift.norm).all(), sampled / c.drift.norm
    per_axis = np.abs(deviation).max(0)
    assert (per_axis <= c.drift.components * (1 + 1e-12)).all()
    assert (per_axis.max(1) >= 0.9 * c.drift.components.max(1)).all()


@pytest.mark.parametrize("name", BUILTINS)
def test_certificate_closes_within_ten_percent_and_no_pair_breaks_it(name):
    s = plan(Part.resolve(name))
    c = certify(s)
    assert c.certified and s.gamma <= c.gamma_certified <= 1.10 * s.gamma
    worst = _worst_pair(
        reading_model_of(s),
        s.gradients,
        s.sigma,
        s.eps,
        s.part.radius,
        s.norm,
        np.random.default_rng(3),
    )
    assert worst <= c.gamma_certified
    # The search is a real adversary: it gets near Gamma (the first-order worst case).
    assert worst >= 0.9 * s.gamma


@pytest.mark.slow
@settings(max_examples=10, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    n=st.integers(20, 200),
    seed=st.integers(0, 10_000),
    radius=st.floats(10.0, 100.0),
    norm=st.sampled_from(["1", "2", "inf"]),
    sign_seed=st.integers(0, 2**32 - 1),
)
def test_property_search_finds_no_pair_beyond_the_certificate(n, seed, radius, norm, sign_seed):
    base = Part.resolve(f"random:{n}:{seed}")
    part = Part(base.vertices * (radius / base.radius), name="scaled")
    try:
        s = plan(part, norm=norm, method="bg")
    except ValueError:
        return  # no valid probes at this sigma on this part: nothing to certify
    c = certify(s)
    if not c.certified:
        assert largest_closing_sigma(s) < s.sigma
        return
    rng = np.random.default_rng(sign_seed)
    signs = rng.choice([-1.0, 1.0], size=s.count)
    worst = _worst_pair(
        reading_model_of(s), s.gradients, s.sigma, s.eps, s.part.radius, norm, rng, signs, 6
    )
    assert worst <= c.gamma_certified, (worst, c.gamma_certified)


def _uniform_drift(k: int, value: float) -> Drift:
    return Drift(np.full((k, 3), value), np.full(k, value * math.sqrt(3)))


def test_no_drift_gives_gamma_and_large_drift_gives_no_certificate():
    G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0]])
    g0 = certified_gamma(G, _uniform_drift(4, 0.0), eps=0.5, sigma=10.0, norm="inf")
    assert math.isclose(g0, 1.0, rel_tol=1e-9)
    g1 = certified_gamma(G, _uniform_drift(4, 0.05), eps=0.5, sigma=10.0, norm="inf")
    assert g0 < g1 < 1.5
    assert certified_gamma(G, _uniform_drift(4, 5.0), eps=0.5, sigma=10.0) == math.inf
    assert certified_gamma(G[:2], _uniform_drift(2, 0.0), eps=0.5, sigma=10.0) == math.inf


def test_an_edge_that_can_turn_edge_on_has_infinite_drift():
    # The beam grazes its edge at 1 degree; a ball of 2 degrees of rotation can flip it.
    ell = np.array([[math.cos(math.radians(1)), math.sin(math.radians(1))]])
    d = gradient_drift([[-50.0, 0.0]], ell, [[0.0, 0.0]], [[0.0, 1.0]], [0.0, -5.0], 10.0, 0.35)
    assert math.isinf(d.norm[0]) and np.isinf(d.components[0]).all()


def test_too_large_sigma_says_so_and_suggests_one_that_closes(monkeypatch):
    import planner.certificate.dispatch as certificate

    small = Part(Part.builtin("rectangle").vertices * 0.15, name="small")  # R = 3.5 mm
    # The coupled midpoint bound closes here (1.39 Gamma), the per-probe one does not.
    coupled = plan(small, sigma=1.0)
    assert coupled.certified and "coupled midpoint bound" in coupled.certificate.note
    # With the per-probe bound alone: the bisection and the note.
    monkeypatch.setattr(certificate, "COUPLED_ABOVE", math.inf)
    s = plan(small, sigma=1.0)
    c = certify(s)
    assert not c.certified and math.isinf(c.gamma_certified)
    best = largest_closing_sigma(s)
    assert 0 < best < s.sigma
    assert certify(s, sigma=best).certified and not certify(s, sigma=best * 1.02).certified
    assert f"closes for sigma <= {best:.3g}" in c.note and "\n" not in c.note
    assert s.to_dict()["gamma_certified"] is None and s.to_dict()["certified"] is False
    assert coupled.gamma_certified < 2 * s.sigma


def test_no_bound_closes_when_gamma_nears_the_ball_and_no_sigma_is_suggested():
    # Gamma = 1.87 against the ball's diameter 2: the exact model's curvature cannot fit,
    # and a smaller ball (diameter < Gamma) never fits.
    small = Part(Part.builtin("rectangle").vertices * 0.15, name="small")
    s = plan(small, sigma=1.0, eps=0.4)
    assert not s.certified and math.isinf(s.gamma_certified)
    assert largest_closing_sigma(s) < s.gamma / 2 + 1e-12
    assert "\n" not in s.certificate.note and "no finite-sigma certificate" in s.certificate.note


def test_readings_no_sharper_than_the_ball_say_so_not_that_the_part_is_small():
    # Found by review: the triangle (R = 30.6 mm) at sigma 0.02, eps 0.025 was "too
    # small"; Gamma 0.067 mm is above the ball's diameter, which bounds the error. (eps
    # must now be below sigma: at 0.03 the diameter 0.06 is still below Gamma.)
    s = plan(Part.resolve("triangle"), sigma=0.03, eps=0.025)
    assert s.gamma >= 2 * s.sigma and not s.certified
    note = s.certificate.note
    assert "not below the ball diameter 2 sigma = 0.06 mm" in note and "small" not in note


def test_lost_readings_certify_the_probes_left():
    s = plan(Part.builtin("star"), tolerance=0.5)
    used = np.ones((3, s.count), bool)
    used[1, 0] = False
    used[2, :] = False
    got = certified_for_subsets(s, used)
    assert got[0] == s.gamma_certified and got[1] >= s.gamma_certified
    assert got[2] == math.inf


# -- the coupled midpoint bound (planner/certificate/coupled.py) ---------------------


def _lines(s) -> LineProbes:
    P, part = s.probes, s.part
    return LineProbes(
        [p.start for p in P],
        [p.direction for p in P],
        part.vertices[[p.edge for p in P]],
        part.normals[[p.edge for p in P]],
        part.centroid,
        part.radius,
    )


def _scaled(name: str, radius: float) -> Part:
    base = Part.resolve(name)
    return Part(base.vertices * (radius / base.radius), name="scaled")


def _point(x) -> Interval:
    return Interval.point(np.asarray(x, float)[None, :])


@pytest.mark.parametrize("name", ["t-slot", "random:80:5:twist"])
def test_midpoint_gradient_and_remainder_bound_the_exact_reading_differences(name):
    s = plan(_scaled(name, 12.0))
    L, model, R = _lines(s), reading_model_of(s), s.part.radius
    rng = np.random.default_rng(1)
    w_t = sample_ball(rng, 3000, s.sigma, R, "2")
    w_e = sample_ball(rng, 3000, s.sigma, R, "2")
    unweight = np.array([1.0, 1.0, 1.0 / R])
    h_t, h_e = model.readings(w_t * unweight), model.readings(w_e * unweight)
    mid, d = 0.5 * (w_t + w_e), w_e - w_t
    g = L.gradient(_point(mid[:, 2] / R), _point(mid[:, 0]), _point(mid[:, 1]))
    g_m = np.stack([x.lo for x in g], axis=-1)  # (k, N, 3)
    # The analytic midpoint gradient is the exact model's.
    assert np.allclose(g_m, model.weighted_jacobian(mid * unweight).transpose(1, 0, 2), atol=1e-12)
    first = np.einsum("knj,nj->kn", g_m, d)
    gap = np.abs((h_e - h_t).T - first)
    # Step 3's remainder over the whole rotation range of the ball.
    top = s.sigma / R
    whole = Interval(np.full((1, len(d)), -top), np.full((1, len(d)), top))
    e_r = L.remainder(whole, _point(mid[:, 0]), _point(mid[:, 1]))  # (k, N, 3)
    dth = np.abs(d[:, 2]) / R
    bound = dth**2 / 8 * (e_r[..., 0] * np.abs(d[:, 0]) + e_r[..., 1] * np.abs(d[:, 1]))
    bound += dth**2 / 8 * e_r[..., 2] * np.abs(d[:, 2])  # dth^3/24 sup|F'''| in its form
    assert (gap <= bound * (1 + 1e-9) + 1e-13).all()
    # The remainder is second order: it is small beside the first-order change, and real.
    assert gap.max() > 1e-3 * bound.max() and gap.max() < 1e-2 * np.abs(first).max()


def test_cell_enclosures_hold_the_sampled_gradients():
    s = plan(_scaled("random:147:2306:twist", 14.7))
    L, model, R = _lines(s), reading_model_of(s), s.part.radius
    rng = np.random.default_rng(2)
    lo = np.array([0.1, -0.2, -0.3]) * s.sigma
    hi = lo + 0.25 * s.sigma
    pts = rng.uniform(lo, hi, size=(5000, 3))
    th = Interval(np.array([[lo[2] / R]]), np.array([[hi[2] / R]]))
    tx, ty = Interval(lo[None, :1], hi[None, :1]), Interval(lo[None, 1:2], hi[None, 1:2])
    mid, w = 0.5 * (lo + hi), 0.5 * (hi - lo)
    c = np.stack(
        [x.lo[:, 0] for x in L.gradient(_point([mid[2] / R]), _point([mid[0]]), _point([mid[1]]))],
        axis=-1,
    )
    rad = L.cell_radius(th, tx, ty, w[2] / R, w[0], w[1])[:, 0]
    sampled = model.weighted_jacobian(pts * np.array([1, 1, 1 / R])) - c[None]
    reach = np.abs(sampled).max(axis=0)
    assert (reach <= rad * (1 + 1e-12)).all()
    assert (reach >= 0.5 * rad).all()  # a mean-value enclosure: tight to first order


def test_vertex_enumeration_matches_qhull():
    rng = np.random.default_rng(3)
    for k in (3, 4, 7, 12):
        A = rng.normal(size=(20, k, 3))
        got_2, got_inf = _vertex_bounds(A, 0.05, "2")[0], _vertex_bounds(A, 0.05, "inf")[0]
        want_2 = np.array([gamma(a, 0.025, "2") for a in A])
        want_inf = np.array([gamma(a, 0.025, "inf") for a in A])
        assert np.allclose(got_2, want_2, rtol=1e-8) and np.allclose(got_inf, want_inf, rtol=1e-8)
        assert (got_2 >= want_2 * (1 - 1e-12)).all()


def test_the_worst_small_part_certifies_within_ten_percent_and_no_pair_breaks_it():
    # Issue 9: 1.61 Gamma with the per-probe bound; brute force finds 1.08.
    s = plan(_scaled("random:147:2306:twist", 14.7), method="bg")
    assert s.certified and s.gamma_certified <= 1.10 * s.gamma, s.gamma_certified / s.gamma
    rng = np.random.default_rng(5)
    worst = _worst_pair(
        reading_model_of(s), s.gradients, s.sigma, s.eps, s.part.radius, "2", rng, None, 16
    )
    assert 1.0 * s.gamma <= worst <= s.gamma_certified


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    n=st.integers(20, 200),
    seed=st.integers(0, 10_000),
    variant=st.sampled_from(["", ":twist", ":star"]),
    radius=st.floats(10.0, 20.0),
    norm=st.sampled_from(["1", "2", "inf"]),
    sign_seed=st.integers(0, 2**32 - 1),
)
def test_property_search_at_small_radius_never_beats_the_coupled_bound(
    n, seed, variant, radius, norm, sign_seed
):
    try:
        s = plan(_scaled(f"random:{n}:{seed}{variant}", radius), norm=norm, method="bg")
    except ValueError:
        return  # no valid probes at this sigma on this part
    if not s.certified:
        return
    rng = np.random.default_rng(sign_seed)
    signs = rng.choice([-1.0, 1.0], size=s.count)
    model = reading_model_of(s)
    for pattern in (None, signs):
        worst = _worst_pair(
            model, s.gradients, s.sigma, s.eps, s.part.radius, norm, rng, pattern, 6
        )
        assert worst <= s.gamma_certified, (worst, s.gamma_certified)
    assert math.isfinite(s.gamma_certified)


def test_where_the_exact_model_itself_exceeds_ten_percent_the_bound_follows_it():
    # At R = 10 mm this plan's three probes lose conditioning as the part turns: pose
    # pairs in the ball explain the same readings 1.18 Gamma apart, so no sound bound
    # can be within 10%. The coupled bound stays within 3% of what the search finds.
    s = plan(_scaled("random:155:9616", 10.0), method="bg")
    rng = np.random.default_rng(0)
    model = reading_model_of(s)
    worst = _worst_pair(model, s.gradients, s.sigma, s.eps, s.part.radius, "2", rng, None, 16)
    assert 1.10 * s.gamma < worst <= s.gamma_certified <= 1.03 * worst


def test_coupled_bound_with_per_cell_arc_rows_survives_the_adversary():
    # The cycloid's lobes (planner/certificate/arc_cells.py): at a quarter of the default sigma the
    # coupled bound with per-cell arc rows closes; no pose pair found beats it.
    from planner.certificate.coupled import coupled_gamma_of
    from planner.planar.arc_model import PlanModel

    part = Part.from_file(CYCLOID)
    s = plan(part, sigma=0.5 / 25.4 / 4, eps=0.025 / 25.4)
    g = coupled_gamma_of(s)
    assert s.gamma <= g < 2 * s.sigma
    rng = np.random.default_rng(0)
    worst = _worst_pair(
        PlanModel.of(s), s.gradients, s.sigma, s.eps, part.radius, "2", rng, None, 8
    )
    assert 0.9 * s.gamma <= worst <= g, (worst, g, s.gamma)
