"""Conveyor planning (issue 11): readings, gradients, validity, timing, layouts, comparisons."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from planner import Part
from planner.conveyor.beams import (
    beam_readings,
    belt_axes,
    lateral_extent,
    scan_step,
    timing_eps,
)
from planner.conveyor.compare import compare_conveyor, offsets_gamma
from planner.conveyor.layout import conflict_cliques, layout_candidates
from planner.conveyor.plan import layout_gamma, plan_conveyor
from planner.core.displacement import gamma, motion_bound, norm_values
from planner.errors import PlanError
from planner.planar.reading_model import ReadingModel
from planner.raycast import sample_ball
from planner.testing import check_plan

BUILTINS = ["triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12"]
SPEED, RATE = 200.0, 1000.0
DEG = 20.0


def _model(probes, part):
    return ReadingModel(
        part, [p.start for p in probes], [p.direction for p in probes], [p.edge for p in probes]
    )


def _brute_crossings(part, pose, offset, deg):
    """Crossing positions ``b . x`` of the beam line with the displaced outline (shapely)."""
    b, a = belt_axes(deg)
    poly = shapely.Polygon(part.transformed(pose))
    span = 10 * part.radius + np.abs(part.vertices).max()
    line = shapely.LineString([offset * a - span * b, offset * a + span * b])
    pts = shapely.get_coordinates(shapely.intersection(poly.exterior, line))
    return np.sort(pts @ b)[::-1]


def _valid_offsets(part, deg, sigma, step=0.0, n=60):
    lo, hi = lateral_extent(part, belt_axes(deg)[1])
    out = []
    for o in np.linspace(lo, hi, n + 2)[1:-1]:
        bm = beam_readings(part, float(o), deg, sigma, "2", step)
        if bm.valid:
            out.append(bm)
    return out


@pytest.mark.parametrize("name", ["l-bracket", "star", "t-slot"])
def test_readings_match_exact_crossings_and_gradients_match_finite_differences(name):
    part = Part.builtin(name)
    sigma = 0.3
    rng = np.random.default_rng(1)
    beams = _valid_offsets(part, DEG, sigma)
    assert any(len(bm.probes) > 2 for bm in beams) or name != "star"  # inner crossings exist
    b, _ = belt_axes(DEG)
    for bm in beams:
        model = _model(bm.probes, part)
        for pose in sample_ball(rng, 3, sigma, part.radius):
            brute = _brute_crossings(part, pose, bm.offset, DEG)
            assert len(brute) == len(bm.probes)
            r = model.readings(pose)
            starts_b = np.array([p.start @ b for p in bm.probes])
            # entries: r = (b . start) - (b . x); exits: r = (b . x) - (b . start)
            expected = np.where(np.array(bm.kinds) == "entry", starts_b - brute, brute - starts_b)
            np.testing.assert_allclose(r, expected, atol=1e-9 * part.radius)
        # Gradients by central differences on the exact model, weighted coordinates.
        hstep = 1e-6 * part.radius
        fd = np.empty((len(bm.probes), 3))
        for j in range(3):
            d = np.zeros(3)
            d[j] = hstep / (part.radius if j == 2 else 1.0)
            fd[:, j] = (model.readings(d) - model.readings(-d)) / (2 * hstep)
        G = np.array([p.gradient for p in bm.probes])
        np.testing.assert_allclose(fd, G, atol=1e-6 * (1 + np.abs(G).max()))
        # Moving the part forward by d brings every event d earlier in belt position: an
        # entry reading shrinks by d, an exit reading grows by d (opposite conventions).
        along_b = G[:, :2] @ b
        np.testing.assert_allclose(along_b, np.where(np.array(bm.kinds) == "exit", 1.0, -1.0))


@settings(max_examples=25, deadline=None)
@given(
    name=st.sampled_from(["l-bracket", "star", "t-slot", "gear:12"]),
    frac=st.floats(0.02, 0.98),
    seed=st.integers(0, 2**16),
)
def test_valid_beams_keep_their_crossing_structure_over_the_ball(name, frac, seed):
    part = Part.builtin(name)
    sigma = 0.3
    lo, hi = lateral_extent(part, belt_axes(DEG)[1])
    offset = lo + frac * (hi - lo)
    bm = beam_readings(part, offset, DEG, sigma)
    if not bm.valid:
        return
    model = _model(bm.probes, part)
    poses = sample_ball(np.random.default_rng(seed), 40, sigma, part.radius, surface=True)
    b, _ = belt_axes(DEG)
    for pose in poses:
        brute = _brute_crossings(part, pose, offset, DEG)
        assert len(brute) == len(bm.probes)
        starts_b = np.array([p.start @ b for p in bm.probes])
        expected = np.where(np.array(bm.kinds) == "entry", starts_b - brute, brute - starts_b)
        np.testing.assert_allclose(model.readings(pose), expected, atol=1e-9 * part.radius)


def test_beams_near_a_vertex_or_with_close_crossings_are_invalid():
    part = Part.builtin("rectangle")
    sigma = 0.3
    h = motion_bound(sigma, "2")
    _, a = belt_axes(DEG)
    proj = part.vertices @ a
    assert not beam_readings(part, float(proj[1] + 0.5 * h), DEG, sigma).valid
    # A scan step longer than the part along the belt can miss the part entirely.
    bm = beam_readings(part, float(np.mean(proj)), DEG, sigma, step=10 * part.radius)
    assert not bm.valid and "crossings" in bm.reason


def test_timing_eps_bounds_a_brute_force_scan_and_is_nearly_attained():
    rng = np.random.default_rng(3)
    v, f, J, enc = 200.0, 1000.0, 5e-5, 40.0
    eps = timing_eps(v, f, J, enc)
    assert eps == pytest.approx(v / (2 * f) + v * J + 0.5 / enc)
    worst = raw_worst = 0.0
    for _ in range(3000):
        X = rng.uniform(-5, 5)
        phase = rng.random()
        j = np.arange(-2000, 2000)
        t = (j + phase) / f
        sample = v * (t + rng.uniform(-J, J, len(t)))
        first = np.argmax(sample >= X)  # first scan showing the new state
        stamp = np.floor(v * t[first] * enc) / enc + 0.5 / enc - v / (2 * f)
        worst = max(worst, abs(stamp - X))
        raw = np.floor(v * t[first] * enc) / enc  # the first blocked scan's stamp, uncentred
        raw_worst = max(raw_worst, abs(raw - X))
    assert worst <= eps * (1 + 1e-12)
    assert worst >= 0.9 * eps  # the bound is not loose
    # Uncentred stamps need the full step: v / f + v J + 1 / encoder, not eps.
    assert eps < raw_worst <= v / f + v * J + 1 / enc
    with pytest.raises(PlanError, match="jitter"):
        timing_eps(v, f, jitter=0.6 / f)
    with pytest.raises(PlanError, match="speed"):
        timing_eps(-1.0, f)
    assert scan_step(v, f, J) == pytest.approx(v / f + 2 * v * J)


@pytest.mark.parametrize("name", BUILTINS)
def test_plan_beats_uniform_grids_on_the_builtins(name):
    plan = plan_conveyor(Part.builtin(name), DEG, 0.3, speed=SPEED, scan_rate=RATE)
    assert plan.eps == pytest.approx(0.1)
    assert plan.gamma <= plan.target_gamma * (1 + 1e-9)
    assert plan.gamma == pytest.approx(gamma(plan.gradients, plan.eps, "2"), rel=1e-9)
    assert math.isfinite(plan.gamma_certified) and plan.gamma_certified >= plan.gamma
    rows = {r["method"]: r for r in compare_conveyor(plan, draws=5)}
    assert rows["uniform"]["reaches"] and rows["planner"]["beams"] < rows["uniform"]["beams"]
    assert rows["planner"]["beams"] < rows["uniform-same-pitch"]["beams"]
    assert offsets_gamma(plan, [b["offset"] for b in plan.beams]) == pytest.approx(plan.gamma)


def test_the_cover_is_minimum_against_brute_force_enumeration_with_spacing():
    part = Part.builtin("l-bracket")
    kw = dict(speed=SPEED, scan_rate=RATE, resolution=2.0, tolerance=0.3)
    for spacing in (0.0, 12.0):
        plan = plan_conveyor(part, DEG, 0.3, min_spacing=spacing, **kw)
        offs = sorted(b["offset"] for b in plan.beams)
        assert all(np.diff(offs) >= spacing - 1e-9)
        lc = layout_candidates(part, DEG, 0.3, resolution=2.0, step=scan_step(SPEED, RATE))
        G = lc.gradients
        best = None
        for k in range(1, plan.count + 1):
            for combo in itertools.combinations(range(lc.n_elements), k):
                o = [lc.offsets[e][0] for e in combo]
                if spacing and len(o) > 1 and np.diff(sorted(o)).min() < spacing - 1e-9:
                    continue
                rows = np.concatenate([lc.groups[e] for e in combo])
                if gamma(G[rows], plan.eps) <= plan.target_gamma * (1 + 1e-9):
                    best = k
                    break
            if best:
                break
        assert best == plan.count


def test_conflict_cliques_forbid_exactly_the_close_pairs():
    rng = np.random.default_rng(5)
    o = np.sort(rng.uniform(0, 20, 30))
    spans = np.column_stack([o, o])
    cliques = conflict_cliques(spans, 2.0, grids=False)
    together = np.zeros((30, 30), bool)
    for c in cliques:
        together[np.ix_(c, c)] = True
    close = np.abs(o[:, None] - o[None, :]) < 2.0
    np.fill_diagonal(together, True)
    assert (together == close).all()


def test_zones_costs_and_grids():
    part = Part.builtin("star")
    lo, hi = lateral_extent(part, belt_axes(DEG)[1])
    mid = 0.5 * (lo + hi)
    zones = [(lo, mid - 2.0), (mid + 2.0, hi)]
    plan = plan_conveyor(part, DEG, 0.3, speed=SPEED, scan_rate=RATE, zones=zones)
    for b in plan.beams:
        assert any(z0 - 1e-9 <= b["offset"] <= z1 + 1e-9 for z0, z1 in zones)
    # A zone priced far above the other is avoided when the cheap one suffices.
    cheap = plan_conveyor(
        part, DEG, 0.3, speed=SPEED, scan_rate=RATE, zones=zones, beam_cost=[1.0, 50.0],
        tolerance=1.0,
    )  # fmt: skip
    only_cheap = plan_conveyor(
        part, DEG, 0.3, speed=SPEED, scan_rate=RATE, zones=zones[:1],
        target_gamma=cheap.target_gamma,
    )  # fmt: skip
    assert cheap.cost == pytest.approx(only_cheap.cost) and only_cheap.cost < 50
    assert all(b["offset"] <= mid for b in cheap.beams)
    grid = plan_conveyor(part, DEG, 0.3, speed=SPEED, scan_rate=RATE, array=4, pitch=3.0)
    assert grid.arrays and grid.gamma <= grid.target_gamma * (1 + 1e-9)
    for arr in grid.arrays:
        offs = [grid.beams[i]["offset"] for i in arr["beams"]] + arr["ignored"]
        expected = arr["offset"] + 3.0 * np.arange(4)
        np.testing.assert_allclose(np.sort(offs), expected, atol=1e-9)
    spans = [(a["offset"], a["offset"] + 9.0) for a in grid.arrays]
    for (_a0, a1), (b0, _b1) in itertools.combinations(sorted(spans), 2):
        assert b0 > a1  # grids never overlap


def test_unknown_speed_gamma_is_the_exact_projection_and_never_better():
    part = Part.builtin("l-bracket")
    plan = plan_conveyor(
        part, DEG, 0.3, speed=SPEED, scan_rate=RATE, norm="inf", speed_tolerance=0.02
    )
    assert plan.gamma_certified is None and plan.gamma <= plan.target_gamma * (1 + 1e-9)
    # Speed gradient by finite differences: stamps are X / (1 + delta).
    for p, s in zip(plan.probes, plan.speed_gradients, strict=True):
        b, _ = belt_axes(DEG)
        X = (
            (p.nominal_reading - p.start @ b)
            if p.direction @ b < 0
            else -(p.nominal_reading + p.start @ b)
        )
        sign = 1.0 if p.direction @ b < 0 else -1.0
        d = 1e-7
        fd = sign * (X / (1 + d) - X / (1 - d)) / (2 * d)
        assert fd == pytest.approx(s, abs=1e-6 * part.radius)
    # LP oracle: max |w_i| over {|G w + s delta| <= 2 eps, |delta| <= FRAC} (i < 3).
    G = plan.gradients
    s = plan.speed_gradients
    A = np.vstack([np.column_stack([G, s]), -np.column_stack([G, s])])
    bnd = [(None, None)] * 3 + [(-2 * 0.02, 2 * 0.02)]
    lp = max(
        -linprog(-sign * np.eye(4)[i], A_ub=A, b_ub=np.full(len(A), 2 * plan.eps), bounds=bnd).fun
        for i in range(3)
        for sign in (1, -1)
    )
    assert plan.gamma == pytest.approx(lp, rel=1e-6)
    # An unknown speed can only hurt: the same readings at a known speed do better.
    assert plan.gamma >= layout_gamma(G, plan.eps, "inf") * (1 - 1e-9)
    assert plan.gamma > gamma(G, plan.eps, "inf") * (1 + 1e-6)


def test_entry_only_is_worse_than_entry_and_exit_on_the_same_beams():
    for name in BUILTINS:
        plan = plan_conveyor(Part.builtin(name), DEG, 0.3, speed=SPEED, scan_rate=RATE)
        offs = [b["offset"] for b in plan.beams]
        assert offsets_gamma(plan, offs, readings="entry") > plan.gamma


def test_json_is_strict_and_complete():
    plan = plan_conveyor(Part.builtin("t-slot"), DEG, 0.3, speed=SPEED, scan_rate=RATE)
    d = json.loads(json.dumps(plan.to_dict(), allow_nan=False))
    assert d["conveyor"]["eps_formula"].startswith("speed / (2 scan_rate)")
    assert sorted(i for b in d["beams"] for i in b["readings"]) == list(range(len(d["probes"])))
    for p in d["probes"]:
        assert set(p) >= {"start", "direction", "edge", "contact", "normal", "gradient", "kind"}
    G = np.array([p["gradient"] for p in d["probes"]])
    assert d["gamma"] == pytest.approx(gamma(G, d["eps"]))
    assert norm_values(G[:, :2], "2").min() > 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(direction_deg=0.0, part="rectangle"), "unobservable"),
        (dict(jitter=1e-3), "jitter"),
        (dict(zones=[(5.0, 1.0)]), "zone"),
        (dict(array=3), "pitch"),
        (dict(speed_tolerance=2.0), "speed_tolerance"),
        (dict(min_spacing=-1.0), "min_spacing"),
        (dict(beam_cost=[1.0, 2.0]), "beam_cost"),
        (dict(zones=[(1000.0, 2000.0)]), "no valid beam"),
        (dict(min_spacing=1000.0, tolerance=0.0), "unreachable"),
        (dict(method="magic", min_spacing=1.0), "method"),
        (dict(target_gamma=0.01), "unreachable"),
        (dict(min_spacing="wide"), "min_spacing must be a number"),
        (dict(eps=[0.1]), "eps must be a number"),
    ],
)
def test_bad_input_is_one_line(kwargs, match):
    kwargs = dict(kwargs)
    part = Part.builtin(kwargs.pop("part", "star"))
    deg = kwargs.pop("direction_deg", DEG)
    with pytest.raises(PlanError, match=match) as info:
        plan_conveyor(part, deg, 0.3, speed=SPEED, scan_rate=RATE, **kwargs)
    assert "\n" not in str(info.value)


def test_plans_round_trip_through_json_and_tampering_is_refused():
    from planner.conveyor.io import conveyor_plan_from_json, conveyor_plan_to_json

    kw = dict(speed=SPEED, scan_rate=RATE)
    for plan in (
        plan_conveyor(Part.builtin("star"), DEG, 0.3, **kw),
        plan_conveyor(Part.builtin("star"), DEG, 0.3, array=4, pitch=3.0, **kw),
        plan_conveyor(Part.builtin("l-bracket"), DEG, 0.3, readings="entry", **kw),
        plan_conveyor(Part.builtin("l-bracket"), DEG, 0.3, speed_tolerance=0.02, **kw),
    ):
        check_plan(plan)  # every planner.testing check, on grids and unknown speeds too
        back = conveyor_plan_from_json(conveyor_plan_to_json(plan))
        assert back.count == plan.count and back.kinds == plan.kinds
        assert back.gamma == pytest.approx(plan.gamma, rel=1e-12)
        np.testing.assert_allclose(back.gradients, plan.gradients)
        assert back.gamma_certified == plan.gamma_certified or (
            back.gamma_certified == pytest.approx(plan.gamma_certified, rel=1e-12)
        )
    d = plan.to_dict()
    d["probes"][0]["edge"] = (d["probes"][0]["edge"] + 1) % plan.part.n_edges
    with pytest.raises(PlanError, match="do not match"):
        conveyor_plan_from_json(d)
    d = plan.to_dict()
    _, a = belt_axes(DEG)
    d["beams"][0]["offset"] = float(plan.part.vertices[0] @ a)  # through a vertex
    with pytest.raises(PlanError, match="not valid"):
        conveyor_plan_from_json(d)
    with pytest.raises(PlanError, match="schema"):
        conveyor_plan_from_json({"schema": "probe-plan/1"})
    with pytest.raises(PlanError, match="JSON"):
        conveyor_plan_from_json("{not json")


def test_layout_picture_is_written(tmp_path):
    from planner.conveyor.plot import plot_conveyor

    plan = plan_conveyor(Part.builtin("star"), DEG, 0.3, speed=SPEED, scan_rate=RATE,
                         array=4, pitch=3.0)  # fmt: skip
    fig = plot_conveyor(plan, tmp_path / "layout.png")
    assert (tmp_path / "layout.png").stat().st_size > 1000
    assert len(fig.axes[0].lines) >= plan.count + 2  # beams plus entry and exit dots
