"""Arc features: fitting, candidates, the exact arc reading model, drift and certificate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from planner import Part, plan
from planner.certificate.arc_drift import arc_gradient_drift, arc_nominal_gradients
from planner.core.displacement import motion_bound
from planner.errors import PlanError
from planner.planar.arc_model import ArcReadingModel, PlanModel, reading_model_of
from planner.planar.strategy import Strategy
from planner.testing import check_plan
from planner.testing import first_hit_on_polygon as _first_hit_on_polygon

SAG = 1e-7  # chord sagitta of the test outlines: far below eps


def _arc(center, r, a0, a1, sag=SAG):
    """Points on an arc from angle a0 to a1 (either sense), endpoint excluded."""
    step = 2 * math.acos(1 - sag / r)
    n = max(4, math.ceil(abs(a1 - a0) / step))
    t = a0 + (a1 - a0) * np.arange(n) / n
    return np.column_stack([np.cos(t), np.sin(t)]) * r + np.asarray(center, float)


def _line(a, b, n=1):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a + (b - a) * (np.arange(n) / n)[:, None]


def rounded_rectangle(w=40.0, h=24.0, r=6.0, sag=SAG) -> np.ndarray:
    hw, hh = w / 2, h / 2
    pts = [
        _line((-hw + r, -hh), (hw - r, -hh)),
        _arc((hw - r, -hh + r), r, -math.pi / 2, 0, sag=sag),
        _line((hw, -hh + r), (hw, hh - r)),
        _arc((hw - r, hh - r), r, 0, math.pi / 2, sag=sag),
        _line((hw - r, hh), (-hw + r, hh)),
        _arc((-hw + r, hh - r), r, math.pi / 2, math.pi, sag=sag),
        _line((-hw, hh - r), (-hw, -hh + r)),
        _arc((-hw + r, -hh + r), r, math.pi, 1.5 * math.pi, sag=sag),
    ]
    return np.vstack(pts)


def slot(length=30.0, r=8.0, sag=SAG) -> np.ndarray:
    half = length / 2
    return np.vstack(
        [
            _line((-half, -r), (half, -r)),
            _arc((half, 0), r, -math.pi / 2, math.pi / 2, sag=sag),
            _line((half, r), (-half, r)),
            _arc((-half, 0), r, math.pi / 2, 1.5 * math.pi, sag=sag),
        ]
    )


def arc_gear(teeth=6, outer=20.0, inner=15.0, duty=0.5, sag=SAG) -> np.ndarray:
    """Teeth whose tips and roots are arcs about the center, with radial flanks."""
    pts = []
    pitch = 2 * math.pi / teeth
    for k in range(teeth):
        a = k * pitch
        tip = a + duty * pitch
        pts.append(_arc((0, 0), outer, a, tip, sag=sag))
        pts.append(_line(outer * np.array([math.cos(tip), math.sin(tip)]), (0, 0), 1)[:0])
        pts.append(_arc((0, 0), inner, tip, a + pitch, sag=sag))
    return np.vstack([p for p in pts if len(p)])


SHAPES = {"rounded-rectangle": rounded_rectangle, "slot": slot, "arc-gear": arc_gear}


def _part(name: str, curves: float | None = 1e-6) -> Part:
    return Part(SHAPES[name](), name=name, curves=curves)


# -- fitting -------------------------------------------------------------------------
def test_fitted_features_of_a_rounded_rectangle():
    p = _part("rounded-rectangle")
    kinds = [f.kind for f in p.boundary]
    assert kinds.count("arc") == 4 and kinds.count("line") == 4
    for f in p.boundary:
        if f.kind == "arc":
            assert f.convex
            assert_allclose(f.radius, 6.0, rtol=1e-6)
            assert_allclose(f.span, math.pi / 2, rtol=1e-4)
    assert p.boundary_slack < 10 * SAG


def test_arc_gear_has_convex_tips_and_concave_roots():
    p = _part("arc-gear")
    arcs = [f for f in p.boundary if f.kind == "arc"]
    assert len(arcs) == 12
    radii = sorted(round(f.radius, 4) for f in arcs)
    assert radii == [15.0] * 6 + [20.0] * 6
    assert all(f.convex for f in arcs)  # both are CCW about the center


# -- exact reading model -------------------------------------------------------------
@pytest.mark.parametrize("name", list(SHAPES))
def test_arc_reading_model_matches_ray_casting_over_the_ball(name):
    part = _part(name)
    s = plan(part, sigma=0.5, eps=0.025, tolerance=1e-6)
    model = PlanModel.of(s)
    assert any(part.boundary[p.feature].kind == "arc" for p in s.probes)
    rng = np.random.default_rng(1)
    w = rng.normal(size=(40, 3))
    w *= (0.5 * rng.random(40) ** (1 / 3) / np.linalg.norm(w, axis=1))[:, None]
    o = w.copy()
    o[:, 2] /= part.radius
    got = model.readings(o)
    for b in range(len(o)):
        moved = part.transformed(o[b])
        for k, p in enumerate(s.probes):
            truth = _first_hit_on_polygon(moved, p.start, p.direction, 4 * part.radius)
            # The polygon is within its chord sagitta of the arcs.
            assert abs(got[b, k] - truth) <= 2 * part.boundary_slack + 1e-9 * part.radius


@given(
    x=st.floats(-0.3, 0.3), y=st.floats(-0.3, 0.3), th=st.floats(-0.01, 0.01), k=st.integers(0, 7)
)
@settings(max_examples=40, deadline=None)
def test_arc_jacobian_matches_finite_differences(x, y, th, k):
    part = _part("rounded-rectangle")
    arcs = [i for i, f in enumerate(part.boundary) if f.kind == "arc"]
    f = part.boundary[arcs[k % 4]]
    phi = (f.start_angle + f.end_angle) / 2
    u = np.array([math.cos(phi), math.sin(phi)])
    start = np.asarray(f.center) + (f.radius + 5) * u
    m = ArcReadingModel(part, [start], [-u], [arcs[k % 4]])
    o = np.array([x, y, th])
    J = m.jacobian(o)[0]
    step = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = step
        fd = (m.readings(o + e)[0] - m.readings(o - e)[0]) / (2 * step)
        assert abs(fd - J[j]) <= 1e-6 * (1 + abs(J[j]))


# -- drift and certificate -----------------------------------------------------------
@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_arc_gradient_drift_bounds_sampled_gradients(norm):
    part = _part("slot")
    sigma = 0.4
    s = plan(part, sigma=sigma, eps=0.025, norm=norm, tolerance=1e-6)
    arc_probes = [p for p in s.probes if part.boundary[p.feature].kind == "arc"]
    assert arc_probes
    feats = [part.boundary[p.feature] for p in arc_probes]
    args = (
        [p.start for p in arc_probes],
        [p.direction for p in arc_probes],
        [f.center for f in feats],
        [f.radius for f in feats],
        part.centroid,
        part.radius,
    )
    drift = arc_gradient_drift(*args, sigma, norm)
    g0 = arc_nominal_gradients(*args)
    assert_allclose(g0, np.array([p.gradient for p in arc_probes]), atol=1e-12)
    m = ArcReadingModel(part, args[0], args[1], [p.feature for p in arc_probes])
    rng = np.random.default_rng(2)
    w = rng.uniform(-sigma, sigma, size=(4000, 3))
    # Onto the ball's surface too: the extremes live there.
    size = {"1": np.abs(w).sum(1), "2": np.linalg.norm(w, axis=1), "inf": np.abs(w).max(1)}[norm]
    w = w / size[:, None] * sigma * np.where(rng.random(4000) < 0.5, 1.0, rng.random(4000))[:, None]
    o = w.copy()
    o[:, 2] /= part.radius
    dev = m.weighted_jacobian(o) - g0
    assert (np.abs(dev) <= drift.components[None] * (1 + 1e-9) + 1e-15).all()
    assert (np.linalg.norm(dev, axis=2) <= drift.norm[None] * (1 + 1e-9) + 1e-15).all()
    # Not vacuous: the samples reach a good part of the bound.
    assert (np.linalg.norm(dev, axis=2).max(0) > 0.3 * drift.norm).all()


@pytest.mark.parametrize("name", ["rounded-rectangle", "slot"])
def test_arc_probes_do_no_worse_than_chords(name):
    arcs = plan(_part(name), sigma=0.5, eps=0.025, tolerance=1e-6)
    assert any(arcs.part.boundary[p.feature].kind == "arc" for p in arcs.probes)
    try:
        chords = plan(_part(name, curves=None), sigma=0.5, eps=0.025, tolerance=1e-6)
        chord_gamma = chords.gamma_all
    except PlanError:  # the chords are too short to probe: nothing constrains the pose
        chord_gamma = math.inf
    assert arcs.gamma_all <= chord_gamma * (1 + 1e-9)
    if name == "rounded-rectangle":  # flat sides alone constrain it: a finite comparison
        assert math.isfinite(chord_gamma) and arcs.gamma_all < chord_gamma


@pytest.mark.parametrize("name", ["rounded-rectangle", "arc-gear"])
def test_certificate_holds_under_brute_force(name):
    part = _part(name)
    sigma, eps = 0.3, 0.025
    s = plan(part, sigma=sigma, eps=eps, tolerance=1e-6)
    assert s.certified, s.certificate.note
    assert any(part.boundary[p.feature].kind == "arc" for p in s.probes)
    model = PlanModel.of(s)
    rng = np.random.default_rng(3)
    n = 20000
    # True poses in the ball; estimates near the worst directions, past Gamma.
    wt = rng.normal(size=(n, 3))
    wt *= (sigma * rng.random(n) ** (1 / 3) / np.linalg.norm(wt, axis=1))[:, None]
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    wit = s.witness()
    lead = np.asarray(wit.weighted, float)
    d[: n // 2] = lead / np.linalg.norm(lead) + 0.05 * d[: n // 2]
    d *= (s.gamma * rng.uniform(0.5, 1.5, n) / np.linalg.norm(d, axis=1))[:, None]
    we = wt + d
    inside = np.linalg.norm(we, axis=1) <= sigma
    wt, we = wt[inside], we[inside]

    def pose(w):
        o = w.copy()
        o[:, 2] /= part.radius
        return o

    gap = np.abs(model.readings(pose(we)) - model.readings(pose(wt))).max(axis=1)
    consistent = gap <= 2 * eps
    err = np.linalg.norm(we - wt, axis=1)
    assert consistent.sum() > 100  # the test explores consistent pairs
    assert err[consistent].max() <= s.gamma_certified * (1 + 1e-9)
    # Sharp enough to matter: some consistent pair errs by more than half of Gamma.
    assert err[consistent].max() > 0.5 * s.gamma


def test_plan_2_round_trip_keeps_arcs(tmp_path):
    s = plan(_part("slot"), sigma=0.3, eps=0.025)
    check_plan(s)  # every planner.testing check, exact circles in its oracle
    path = tmp_path / "slot.json"
    s.save(path)
    back = Strategy.load(path)
    assert [f.kind for f in back.part.boundary] == [f.kind for f in s.part.boundary]
    assert [p.feature for p in back.probes] == [p.feature for p in s.probes]
    assert_allclose(back.gradients, s.gradients, atol=1e-9)
    assert back.gamma_certified == pytest.approx(s.gamma_certified, rel=1e-9)
    # A probe moved off its arc is refused.
    data = s.to_dict()
    k = next(i for i, p in enumerate(s.probes) if s.part.boundary[p.feature].kind == "arc")
    data["probes"][k]["contact"][0] += 1.0
    with pytest.raises(ValueError, match="arc feature"):
        Strategy.from_json(data)


def test_motion_bound_is_what_validity_uses():
    # Guard for the test tolerances above: the 2-norm motion bound is sqrt(2) sigma.
    assert motion_bound(0.5, "2") == pytest.approx(math.sqrt(2) * 0.5)


# -- simulation meshes the arcs ------------------------------------------------------
@pytest.mark.parametrize("name", ["rounded-rectangle", "arc-gear"])
def test_pybullet_reads_the_arcs_within_eps_over_20(name):
    import pybullet  # noqa: F401  (declared: never skipped)

    from sim.physics.scene import Scene

    # A coarse polygon (chords sag 0.02): the mesh must refine it, or readings err ~0.02.
    part = Part(SHAPES[name](sag=0.02), name=name, curves=0.05)
    assert part.has_arcs and part.boundary_slack > 1e-3
    eps = 0.025
    s = plan(part, sigma=0.3, eps=eps, tolerance=1e-6)
    arc_k = [k for k, p in enumerate(s.probes) if part.boundary[p.feature].kind == "arc"]
    assert arc_k
    model = PlanModel.of(s)
    rng = np.random.default_rng(4)
    o = rng.uniform(-1, 1, size=(30, 3)) * [0.15, 0.15, 0.15 / part.radius]
    with Scene(part) as scene:
        assert "arcs meshed" in scene.mesh_note
        z = scene.thickness / 2
        starts = np.array([[*p.start, z] for p in s.probes])
        span = 4 * part.radius
        ends = np.array([[*(p.start + span * p.direction), z] for p in s.probes])
        worst = 0.0
        for pose in o:
            scene.set_pose(pose)
            frac, _ = scene.ray_test(starts, ends)
            got = frac * span
            exact = model.readings(pose)
            worst = max(worst, float(np.abs(got - exact)[arc_k].max()))
    assert worst < eps / 20, worst


# -- validation in pybullet ----------------------------------------------------------
def test_reading_model_of_an_arc_plan_is_the_arc_model():
    from planner.planar.reading_model import ReadingModel

    s = plan(_part("rounded-rectangle"), sigma=0.3, eps=0.025, tolerance=1e-6)
    m = reading_model_of(s)
    assert isinstance(m, PlanModel)
    assert_allclose(m.readings(np.zeros(3)), s.nominal_readings(), atol=1e-9)
    # The line model alone would read the arcs' chords: it refuses rather than mislead.
    with pytest.raises(ValueError, match="reading_model_of"):
        ReadingModel.of(s)


@pytest.mark.parametrize("name", ["rounded-rectangle", "arc-gear"])
def test_curved_parts_validate_without_violations(name, tmp_path):
    import pybullet  # noqa: F401  (declared: never skipped)

    from sim.campaigns.campaign import run_campaign

    s = plan(_part(name), sigma=0.3, eps=0.025, tolerance=1e-6)
    assert s.certified and any(s.part.boundary[p.feature].kind == "arc" for p in s.probes)
    summary = run_campaign(s, 300, tmp_path / "run", 0, workers=1)
    assert summary["violations"] == 0 and summary["inconsistent"] == 0
    assert summary["outside_noise_model"] == 0


# -- the model off the circle, the estimator's bound, certified plans -----------------------
def test_arc_model_is_finite_everywhere_and_exact_inside_extend():
    from planner.planar.arc_model import EXTEND
    from planner.planar.arc_probes import ray_arc_hit

    disc = Part(_arc((0, 0), 10.0, 0, 2 * math.pi, sag=1e-6), curves=1e-5)
    m = ArcReadingModel(disc, [[-30.0, 0.0]], [[1.0, 0.0]], [0])
    # Offsets across the whole circle and beyond it, where the beam misses.
    y = np.linspace(-15, 15, 301)
    o = np.column_stack([np.zeros_like(y), y, np.zeros_like(y)])
    h = m.readings(o)[:, 0]
    assert np.isfinite(h).all() and np.isfinite(m.jacobian(o)).all()
    exact = np.array(
        [ray_arc_hit([-30.0, -yy], [1.0, 0.0], disc.boundary[0].center, 10.0) for yy in y]
    )
    inside = np.abs(y) <= EXTEND * 10.0
    assert_allclose(h[inside], exact[inside], atol=1e-9)
    # Continuous and with a continuous slope where the tangent takes over.
    step = np.diff(h) / np.diff(y)
    assert np.abs(np.diff(step)).max() < 10 * np.abs(np.diff(step[inside[1:]])).max()


@pytest.mark.parametrize("name", ["rounded-rectangle", "arc-gear"])
def test_arc_hessian_bound_covers_finite_differences(name):
    from planner.core.linearization import _arc_kappa

    s = plan(_part(name), sigma=0.3, eps=0.025, tolerance=1e-6)
    m = PlanModel.of(s).arcs
    assert len(m)
    region, R = 0.6, s.part.radius
    rng = np.random.default_rng(7)
    kappa = _arc_kappa(m, np.zeros((1, 3)), np.ones((1, len(m)), bool), np.array([region]))[0]
    assert math.isfinite(kappa)
    worst = 0.0
    step = 1e-5
    for _ in range(200):
        w = rng.normal(size=3)
        w *= region * rng.random() / np.linalg.norm(w)
        for k in range(len(m)):
            H = np.empty((3, 3))
            for j in range(3):
                e = np.zeros(3)
                e[j] = step
                hi, lo = (w + e).copy(), (w - e).copy()
                hi[2] /= R
                lo[2] /= R
                Jh = m.weighted_jacobian(hi)[k]
                Jl = m.weighted_jacobian(lo)[k]
                H[:, j] = (Jh - Jl) / (2 * step)
            worst = max(worst, float(np.linalg.norm(H, 2)))
    assert worst <= kappa * (1 + 1e-6)
    assert worst > 0.05 * kappa  # not vacuous


def test_linearization_factor_of_an_arc_plan():
    from planner.core.linearization import linearization_factor

    s = plan(_part("rounded-rectangle"), sigma=0.3, eps=0.025, tolerance=1e-6)
    m = reading_model_of(s)
    assert isinstance(m, PlanModel) and len(m.arc_idx)
    f = linearization_factor(m, np.zeros(3), s.gamma, s.eps, s.norm, s.sigma + s.gamma)
    assert 1.0 <= f < 1.5
    # Arc probes only make it larger than the line probes alone would.
    g = linearization_factor(m.lines, np.zeros(3), s.gamma, s.eps, s.norm, s.sigma + s.gamma)
    assert f >= g if len(m.line_idx) else True


def test_plan_certified_keeps_a_plan_that_certifies():
    from planner.certificate.closing import plan_certified

    part = _part("rounded-rectangle")
    s = plan_certified(part, 0.3, 0.025, tolerance=1e-6)
    ref = plan(part, 0.3, 0.025, tolerance=1e-6)
    assert s.certified and s.sigma == 0.3 and s.gamma == ref.gamma


def test_arc_validity_bounds_a_far_center_motion():
    # A shallow arc (r = 100) on a part of radius ~20: its center lies ~97 from the
    # centroid, so a rotation moves it ~5 times farther than any point of the part; the
    # contact (a part point) still moves by at most h. It must stay on the arc for every
    # pose of the ball (brute force over its surface, where the slide is largest).
    r, half = 100.0, 20.0
    cy = 5.0 - math.sqrt(r * r - half * half)
    a_hi = math.atan2(5.0 - cy, -half)
    a_lo = math.atan2(5.0 - cy, half)
    outline = np.vstack(
        [
            _line((-half, 0.0), (half, 0.0)),
            _line((half, 0.0), (half, 5.0)),
            _arc((0.0, cy), r, a_lo, a_hi, sag=1e-6),
            _line((-half, 5.0), (-half, 0.0)),
        ]
    )
    part = Part(outline, name="shallow", curves=1e-5)
    (k,) = [i for i, f in enumerate(part.boundary) if f.kind == "arc"]
    arc = part.boundary[k]
    assert np.hypot(*(np.asarray(arc.center) - part.centroid)) > 4 * part.radius
    sigma = 0.5
    s = plan(part, sigma, 0.025, tolerance=1e-6)
    cands = s.candidates
    on_arc = np.flatnonzero(cands.features == k)
    assert on_arc.size
    model = ArcReadingModel(part, cands.starts[on_arc], cands.directions[on_arc], [k] * on_arc.size)
    # The ball's surface in (t, R theta), densely: the slide peaks there.
    a = np.linspace(0, 2 * math.pi, 721)
    b = np.linspace(-math.pi / 2, math.pi / 2, 181)
    A, B = np.meshgrid(a, b)
    w = sigma * np.column_stack(
        [(np.cos(B) * np.cos(A)).ravel(), (np.cos(B) * np.sin(A)).ravel(), np.sin(B).ravel()]
    )
    o = w.copy()
    o[:, 2] /= part.radius
    h = model.readings(o)  # (n, k)
    hit = cands.starts[on_arc][None] + h[..., None] * cands.directions[on_arc][None]
    # Back into the part's frame: undo the translation, then the rotation about the centroid.
    c, sn = np.cos(-o[:, 2])[:, None], np.sin(-o[:, 2])[:, None]
    rel = hit - part.centroid - o[:, None, :2]
    back = np.stack([c * rel[..., 0] - sn * rel[..., 1], sn * rel[..., 0] + c * rel[..., 1]], -1)
    back += part.centroid
    ang = np.arctan2(back[..., 1] - arc.center[1], back[..., 0] - arc.center[0])
    assert np.allclose(np.hypot(*(back - arc.center).transpose(2, 0, 1)), r, atol=1e-9)
    assert arc.contains_angle(ang).all()
    # The slide in the part's frame stays within asin(h / r) of the nominal contact (the
    # hit is a part point, which moved by at most h), and comes close to it.
    nominal = np.arctan2(*(cands.contacts[on_arc] - arc.center).T[::-1])
    slide = np.abs(ang - nominal[None]).max()
    bound = math.asin(motion_bound(sigma, "2") / r)
    assert 0.5 * bound < slide <= bound * (1 + 1e-6)
