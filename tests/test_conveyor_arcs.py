"""Conveyor layouts read arcs as arcs, and their verdicts mean what the docs say (issue 23).

The oracle here is independent of the planner's model: each record's line is
intersected directly with the moved boundary (segments, and circles clipped to their
arcs), the crossing on the record's own feature taken.
"""

from __future__ import annotations

import math

import ezdxf
import numpy as np
import pytest

from planner.conveyor.beams import beam_readings
from planner.conveyor.plan import ConveyorPlan, plan_conveyor
from planner.core.pose import unweighted
from planner.kinds import CONVEYOR
from planner.planar.part import Part
from planner.raycast import sample_ball

# The review's settings: 30 deg belt, 20 mm/s, 10 kHz scans (eps 0.001 mm), sigma 0.05.
BELT = dict(direction_deg=30.0, sigma=0.05, speed=20.0, scan_rate=10000.0)


@pytest.fixture(scope="module")
def arc_plate(tmp_path_factory) -> Part:
    """A 60 x 100 mm plate whose top side is an R50 arc (a DXF ARC entity)."""
    doc = ezdxf.new(units=4)
    msp = doc.modelspace()
    msp.add_line((60, 100), (60, 0))
    msp.add_line((60, 0), (0, 0))
    msp.add_line((0, 0), (0, 100))
    # From (60, 100) over the top to (0, 100): center (30, 60), sagitta 10.
    msp.add_arc((30, 60), 50, math.degrees(math.atan2(40, 30)), math.degrees(math.atan2(40, -30)))
    path = tmp_path_factory.mktemp("dxf") / "arc_plate.dxf"
    doc.saveas(path)
    return Part.resolve(str(path))


@pytest.fixture(scope="module")
def plate_plan(arc_plate) -> ConveyorPlan:
    return plan_conveyor(arc_plate, **BELT)


def _moved(part: Part, o: np.ndarray):
    """The boundary at displacement o: ("line", a, b) and ("arc", center, r, a0, a1, convex)."""
    c = part.centroid
    cos, sin = math.cos(o[2]), math.sin(o[2])

    def move(p):
        d = np.asarray(p, float) - c
        return c + np.array([cos * d[0] - sin * d[1], sin * d[0] + cos * d[1]]) + o[:2]

    out = []
    for f in part.boundary:
        if f.kind == "arc":
            out.append(("arc", move(f.center), f.radius, f.start_angle + o[2], f.span, f.convex))
    return out, move


def _oracle_reading(part: Part, o: np.ndarray, start, direction, feature: int, edge: int):
    """Where the record's line crosses its own feature at displacement o, by hand."""
    s, d = np.asarray(start, float), np.asarray(direction, float)
    _, move = _moved(part, o)
    k = feature if feature >= 0 else int(part.edge_feature[edge])
    f = part.boundary[k]
    if f.kind == "line":
        a, b = move(part.vertices[edge]), move(part.vertices[(edge + 1) % part.n_edges])
        # s + t d = a + u (b - a)
        M = np.column_stack([d, a - b])
        t, _ = np.linalg.solve(M, a - s)
        return float(t)
    center = move(f.center)
    w = s - center
    bq = float(w @ d)
    disc = bq * bq - (float(w @ w) - f.radius**2)
    assert disc > 0, "the line misses the circle"
    hits = []
    for t in (-bq - math.sqrt(disc), -bq + math.sqrt(disc)):
        x = s + t * d - center
        rel = (math.atan2(x[1], x[0]) - (f.start_angle + o[2])) % (2 * math.pi)
        if rel <= f.span:
            hits.append(t)
    assert len(hits) == 1, f"the line meets the arc {len(hits)} times"
    return hits[0]


def _poses(part, sigma, n, seed=0):
    rng = np.random.default_rng(seed)
    w = np.vstack([np.zeros(3), sample_ball(rng, n, sigma, part.radius, "2")])
    return unweighted(w, part.radius)


def test_arc_plate_plans_beams_on_its_arc_and_certifies(plate_plan):
    part = plate_plan.part
    arcs = [k for k, f in enumerate(part.boundary) if f.kind == "arc"]
    on_arc = [p for p in plate_plan.probes if part.edge_feature[p.edge] in arcs]
    assert on_arc, "no reading on the arc"
    assert all(p.feature in arcs for p in on_arc)  # each names its arc, not a chord
    assert plate_plan.certified and plate_plan.gamma_certified < 2 * plate_plan.sigma
    assert plate_plan.gamma_certified >= plate_plan.gamma


def test_plan_readings_match_the_exact_crossing_of_the_moving_outline(plate_plan):
    # On the chord polygon four of six readings sat 2-65 eps off the real circle.
    part, eps = plate_plan.part, plate_plan.eps
    model = CONVEYOR.reading_model(plate_plan)
    P = plate_plan.probes
    poses = _poses(part, plate_plan.sigma, 40)
    got = model.readings(poses)
    for b, o in enumerate(poses):
        for i, p in enumerate(P):
            want = _oracle_reading(part, o, p.start, p.direction, p.feature, p.edge)
            assert abs(got[b, i] - want) <= 1e-6 * eps, (b, i, (got[b, i] - want) / eps)
    nominal = [p.nominal_reading for p in P]
    want0 = [_oracle_reading(part, np.zeros(3), p.start, p.direction, p.feature, p.edge) for p in P]
    np.testing.assert_allclose(nominal, want0, atol=1e-6 * eps, rtol=0)


def test_a_stored_layout_keeps_its_arcs(plate_plan):
    back = ConveyorPlan.from_json(plate_plan.to_json())
    assert [f.kind for f in back.part.boundary] == [f.kind for f in plate_plan.part.boundary]
    assert back.gamma_certified == plate_plan.gamma_certified
    o = _poses(plate_plan.part, plate_plan.sigma, 5)
    np.testing.assert_array_equal(
        CONVEYOR.reading_model(back).readings(o), CONVEYOR.reading_model(plate_plan).readings(o)
    )


def _notched_plate() -> Part:
    """A 40 x 20 plate with a concave R5 notch about (20, 20) cut into its top."""
    t = np.linspace(2 * np.pi, np.pi, 65)
    notch = np.column_stack([20 + 5 * np.cos(t), 20 + 5 * np.sin(t)])
    outline = np.vstack([[[0.0, 0.0], [40.0, 0.0], [40.0, 20.0]], notch, [[0.0, 20.0]]])
    return Part(outline, curves=0.001)


@pytest.mark.parametrize("offset", [-22.0, -19.5, -17.0])
def test_a_beam_across_a_concave_arc_reads_its_circle(offset):
    # A belt along -y: the lateral axis is +x... here a = (sin 90, -cos 90) turned: a
    # beam at lateral offset o runs along x = -o; it crosses the bottom and the notch.
    from planner.conveyor.model import BeamModel

    part = _notched_plate()
    k = [f.kind for f in part.boundary].index("arc")
    assert not part.boundary[k].convex
    beam = beam_readings(part, offset, 90.0, sigma=0.05)
    assert beam.valid, beam.reason
    feats = [p.feature for p in beam.probes]
    assert k in feats
    model = BeamModel(
        part,
        [p.start for p in beam.probes],
        [p.direction for p in beam.probes],
        [p.edge for p in beam.probes],
        feats,
    )
    for o in _poses(part, 0.05, 20, seed=3):
        got = model.readings(o)
        for i, p in enumerate(beam.probes):
            want = _oracle_reading(part, o, p.start, p.direction, p.feature, p.edge)
            assert abs(got[i] - want) <= 1e-9, (i, got[i] - want)


# -- the simulation: arcs meshed on their circles, slack from the triangles hit ------
def test_the_arc_plate_validates_with_no_violation_and_no_inconsistent_trial(plate_plan):
    from sim.physics.conveyor import validate_conveyor

    v = validate_conveyor(plate_plan, trials=3, seed=0)
    assert v.certified and v.violations == 0 and v.inconsistent == 0 and v.mismatched == 0
    # The scanned readings are within eps_used of the exact circle's.
    assert v.max_reading_error <= v.eps_used
    assert v.eps_used - plate_plan.eps < 0.1 * plate_plan.eps  # the ray slack: 80 eps before
    assert float(np.nanmax(v.errors)) <= v.bound


def test_the_belt_mesh_holds_the_arcs_and_its_slack_stays_below_a_tenth_of_eps(plate_plan):
    from sim.physics.conveyor import belt_mesh

    m = belt_mesh(plate_plan)
    assert m.note.startswith("arcs on their circles")
    assert m.sagitta <= 1e-3 * plate_plan.eps
    assert 0 < m.reading_slack < 0.1 * plate_plan.eps
    # Every vertex of the top face lies in the part (on its outline at most).
    arc = next(f for f in plate_plan.part.boundary if f.kind == "arc")
    pts = np.vstack([verts[:, :2] for verts, _ in m.bodies]) + plate_plan.part.centroid
    on_circle = np.abs(np.hypot(*(pts - arc.center).T) - arc.radius) < 1e-9
    assert on_circle.sum() > 1000  # the arc is sampled on its circle, densely


def test_a_run_whose_ray_slack_is_too_large_says_it_cannot_check(plate_plan, monkeypatch):
    import sim.physics.conveyor as conveyor
    from sim.errors import SimError

    monkeypatch.setattr(conveyor, "MAX_SLACK_EPS", 1e-9)
    with pytest.raises(SimError, match="^cannot check this layout: Bullet's ray slack") as e:
        conveyor.ConveyorWorld(plate_plan)
    assert "\n" not in str(e.value)


# -- verdicts: an inconsistent trial is not a violation --------------------------------
LBRACKET = dict(direction_deg=20.0, sigma=0.3, speed=200.0, scan_rate=1000.0)


def test_a_bias_makes_trials_inconsistent_not_violations_below_the_bound():
    # The review: --bias 0.25 gave 300 "violations" and exit 1, largest error 0.091 mm
    # against a bound of 0.235 mm.
    from sim.physics.conveyor import validate_conveyor

    plan = plan_conveyor(Part.builtin("l-bracket"), **LBRACKET)
    v = validate_conveyor(plan, trials=20, seed=0, bias=0.25)
    assert v.inconsistent > 0
    assert v.violations == int((v.errors > v.bound * (1 + 1e-9)).sum())
    assert float(np.nanmax(v.errors)) < v.bound and v.violations == 0


def test_validate_with_a_bias_below_the_bound_exits_0(tmp_path, capsys):
    from probe_cli import main

    belt = ["--conveyor", "20", "--speed", "200", "--scan-rate", "1000", "--sigma", "0.3"]
    argv = ["validate", "l-bracket", *belt, "--trials", "20", "--bias", "0.25"]
    assert main([*argv, "--out", str(tmp_path / "v"), "--json", str(tmp_path / "s.json")]) == 0
    import json

    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["violations"] == 0 and summary["inconsistent"] == 20
    assert summary["max_error"] < summary["bound"]


def test_the_review_checks_accept_an_arc_layout(plate_plan):
    # planner.testing's conveyor oracle crosses arcs on their circles too.
    from planner.testing import check_plan

    check_plan(plate_plan.to_dict())


def test_a_layout_reading_a_concave_arc_validates():
    # Beams in a zone over the notch: its readings are the circle's far roots, in the
    # plan, the certificate and the simulation's mesh alike.
    from sim.physics.conveyor import validate_conveyor

    part = _notched_plate()
    plan = plan_conveyor(part, 80.0, 0.05, speed=20.0, scan_rate=10000.0, zones=[(-26.0, -14.0)])
    concave = [q for q in plan.probes if q.feature >= 0 and not part.boundary[q.feature].convex]
    assert concave and plan.certified
    v = validate_conveyor(plan, trials=3, seed=0)
    assert v.violations == 0 and v.inconsistent == 0 and v.mismatched == 0
    assert v.max_reading_error <= v.eps_used
