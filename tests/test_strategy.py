"""plan(): invariances, targets, JSON contract, plots, determinism."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planner import Part, PlanError, Strategy, plan
from planner.core.displacement import gamma
from planner.testing import check_plan


def _moved(part: Part, angle: float, shift, scale: float = 1.0) -> Part:
    c, s = np.cos(angle), np.sin(angle)
    v = part.vertices @ np.array([[c, s], [-s, c]]) * scale + np.asarray(shift)
    return Part(v, name=part.name)


@pytest.mark.parametrize("name", ["triangle", "l-bracket", "star", "random:40:3"])
def test_rigid_motion_and_scale_invariance(name):
    part = Part.builtin(name)
    base = plan(part, 0.5, 0.025, method="exact")
    moved = plan(_moved(part, 0.7, [100.0, -40.0]), 0.5, 0.025, method="exact")
    assert moved.count == base.count
    assert_allclose(moved.gamma_all, base.gamma_all, rtol=1e-9)
    # Several covers can be optimal; which one HiGHS returns may differ, so Gamma is only
    # invariant through the target both must meet.
    assert moved.gamma <= 1.1 * moved.gamma_all * (1 + 1e-9)
    assert_allclose(gamma(moved.gradients, 0.025), moved.gamma, rtol=1e-12)
    # Scaling lengths, sigma and eps by k scales Gamma by k and keeps the count.
    k = 3.0
    scaled = plan(_moved(part, 0.0, [0, 0], k), 0.5 * k, 0.025 * k, method="exact")
    assert scaled.count == base.count
    assert_allclose(scaled.gamma_all, k * base.gamma_all, rtol=1e-9)


def test_every_target_kind_is_met():
    part = Part.builtin("gear:10")
    s = plan(part, tolerance=0.2)
    assert s.gamma <= 1.2 * s.gamma_all * (1 + 1e-9)
    s = plan(part, target_gamma=s.gamma_all * 1.5)
    assert s.gamma <= s.gamma_all * 1.5 * (1 + 1e-9)
    s = plan(part, max_probes=4, method="bg")
    assert s.count <= 4


def test_gamma_is_recomputable_from_the_json():
    s = plan(Part.builtin("star"))
    data = json.loads(s.to_json())
    G = np.array([p["gradient"] for p in data["probes"]])
    assert_allclose(gamma(G, data["eps"], data["norm"]), data["gamma"], rtol=1e-12)


def test_json_contract_and_round_trip(tmp_path):
    s = plan(Part.builtin("l-bracket"), seed=3)
    check_plan(s.to_dict())  # every planner.testing check, on the plan as a file has it
    data = s.to_dict()
    for key in [
        "schema",
        "part",
        "sigma",
        "eps",
        "norm",
        "target",
        "method",
        "seed",
        "candidates",
        "probes",
        "gamma",
        "gamma_all",
        "lower_bound",
        "elapsed_s",
    ]:
        assert key in data
    assert data["schema"] == "probe-plan/2"
    assert set(data["part"]) >= {"name", "units", "vertices", "boundary", "centroid", "radius"}
    assert set(data["probes"][0]) == {
        "start",
        "direction",
        "edge",
        "feature",
        "contact",
        "normal",
        "gradient",
        "eps",  # the reading bound it was certified with (issue 23)
    }
    assert all(f["kind"] == "line" for f in data["part"]["boundary"])
    path = tmp_path / "plan.json"
    s.save(path)
    back = Strategy.load(path)
    # Every field round-trips but the notes: those are re-derived (the certificate's),
    # never copied from the file; the solver's per-method runs are not re-derivable.
    assert back.to_dict() == {**data, "notes": [s.certificate.note]}
    assert back.count == s.count


def test_from_json_rejects_garbage():
    with pytest.raises(PlanError, match="not valid JSON"):
        Strategy.from_json("{")
    with pytest.raises(PlanError, match="schema"):
        Strategy.from_json({"schema": "other"})
    s = plan(Part.builtin("triangle")).to_dict()
    s["probes"][0]["edge"] = 99
    with pytest.raises(PlanError, match="edge 99"):
        Strategy.from_json(s)


def test_same_inputs_and_seed_same_strategy():
    part = Part.builtin("random:120:9")
    a = plan(part, method="bg", seed=5).to_dict()
    b = plan(part, method="bg", seed=5).to_dict()
    a.pop("elapsed_s"), b.pop("elapsed_s")
    assert a == b


def test_plot_writes_a_png(tmp_path):
    path = tmp_path / "s.png"
    plan(Part.builtin("t-slot"), 0.3).plot(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"sigma": 0}, "sigma must be positive"),
        ({"eps": -1}, "eps must be positive"),
        ({"tolerance": -0.1}, "tolerance must be >= 0"),
        ({"target_gamma": 1e-9}, "unreachable"),
        ({"max_probes": 2}, "at least 3"),
        ({"tolerance": 0.1, "max_probes": 4}, "at most one"),
        ({"method": "magic"}, "method must be"),
        ({"norm": "3"}, "norm must be"),
    ],
)
def test_bad_plan_inputs(kwargs, message):
    with pytest.raises(ValueError, match=message):
        plan(Part.builtin("triangle"), **kwargs)


def test_witness_of_a_strategy():
    s = plan(Part.builtin("triangle"))
    w = s.witness()
    assert_allclose(w.gamma, s.gamma, rtol=1e-9)


def test_reads_probe_plan_1(tmp_path):
    # A version-1 file: no boundary, no probe features; it reads as all-line features.
    s = plan(Part.builtin("t-slot"))
    old = s.to_dict()
    old["schema"] = "probe-plan/1"
    del old["part"]["boundary"]
    for p in old["probes"]:
        del p["feature"]
    back = Strategy.from_json(old)
    # Gradients are re-derived from the part when read: equal up to rounding.
    assert back.count == s.count and back.gamma == pytest.approx(s.gamma, rel=1e-12)
    assert [p.feature for p in back.probes] == [int(s.part.edge_feature[p.edge]) for p in s.probes]


def test_load_plan_reads_planar_files_and_the_witness_follows_the_dofs(tmp_path):
    from planner.kinds import load_plan

    s = plan(Part.builtin("l-bracket"), sigma=0.3, eps=0.025, dofs="xy", method="exact")
    path = tmp_path / "p.json"
    s.save(path)
    back = load_plan(path)
    assert isinstance(back, Strategy) and back.dofs == (0, 1)
    assert back.gamma == pytest.approx(s.gamma, rel=1e-12)
    # Over x, y only nothing is a rotation: the witness is not rescaled by R.
    w = back.witness()
    assert w.displacement.shape == (2,) and np.array_equal(w.displacement, w.weighted)
    assert float(np.abs(back.dof_gradients @ w.weighted).max()) <= 2 * s.eps * (1 + 1e-9)
    full = load_plan(plan(Part.builtin("l-bracket"), sigma=0.3, eps=0.025).to_json()).witness()
    assert full.displacement[2] == pytest.approx(full.weighted[2] / s.part.radius)


def test_a_plan_file_with_a_raised_sigma_is_refused_not_certified():
    """Found by review: the l-bracket's plan with its sigma edited from 0.5 to 5 read
    "certified 0.0839 mm"; in pybullet 152 of 300 trials then broke that bound."""
    s = plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025)
    data = json.loads(s.to_json())
    for sigma in (5.0, 8.0, 1e308):
        expected = re.escape(f"not valid at the file's sigma {sigma:g} mm")
        with pytest.raises(PlanError, match=expected):
            Strategy.from_json({**data, "sigma": sigma})
    # A smaller ball keeps every probe valid: the file still reads.
    assert Strategy.from_json({**data, "sigma": 0.25}).count == s.count


@pytest.mark.parametrize("name", ["rectangle", "l-bracket", "t-slot", "star", "gear:12"])
@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_planned_probes_pass_the_reading_check_at_their_sigma_and_below(name, norm):
    from planner.planar.validity import invalid_probes

    s = plan(Part.resolve(name), sigma=0.5, eps=0.025, norm=norm, directions="axis")
    for sigma in (0.5, 0.2, 1e-6):
        assert invalid_probes(s.part, s.probes, sigma, norm) == [], sigma
    assert Strategy.from_json(s.to_json()).count == s.count


def test_stored_claims_the_probes_contradict_are_refused():
    """Found by review: lower_bound 99 on a 4-probe plan loaded and was copied into
    validate's plan.json. Gamma_all can never exceed the probes' Gamma (more halfspaces)."""
    s = plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025)
    data = json.loads(s.to_json())
    for field, value, words in [
        ("lower_bound", 99, "lower_bound 99 is not between 0 and the plan's 4 probes"),
        ("lower_bound", 2.5, "lower_bound must be a whole number"),
        ("lower_bound", True, "lower_bound must be a whole number"),
        ("gamma_all", 10 * s.gamma, "is above the probes' Gamma"),
    ]:
        with pytest.raises(PlanError, match=re.escape(words)):
            Strategy.from_json({**data, field: value})
    back = Strategy.from_json({**data, "lower_bound": 3.0})
    assert back.lower_bound == 3 and isinstance(back.lower_bound, int)


def test_a_conveyor_layout_given_as_a_plan_says_what_it_is():
    # Found by review: "expected schema 'probe-plan/1' or 'probe-plan/2'" for the tool's
    # own conveyor output. The library says what the file is in fields; the CLI phrases
    # the advice with its flag (probe_cli.plans).
    from planner.conveyor.io import conveyor_plan_to_json
    from planner.conveyor.plan import ConveyorPlan, plan_conveyor
    from planner.errors import PlanKindError
    from planner.kinds import PLANAR, SPATIAL, load_plan

    layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    with pytest.raises(PlanKindError, match="a conveyor plan .* not planar or spatial") as e:
        load_plan(conveyor_plan_to_json(layout), kinds=(PLANAR, SPATIAL))
    assert e.value.kind == "conveyor" and e.value.details == {"direction_deg": 30.0}
    assert "--" not in str(e.value)
    back = load_plan(conveyor_plan_to_json(layout))  # every kind by default
    assert isinstance(back, ConveyorPlan) and back.count == layout.count


@pytest.mark.parametrize("kind", ["planar", "mesh", "conveyor"])
def test_eps_not_below_sigma_is_refused_by_every_planner(kind):
    # Readings known only within the prior's own spread cannot narrow the pose.
    from planner import Mesh, plan_conveyor, plan_mesh

    run = {
        "planar": lambda: plan(Part.builtin("l-bracket"), sigma=0.2, eps=0.2),
        "mesh": lambda: plan_mesh(Mesh.builtin("l-bracket"), sigma=0.2, eps=0.3),
        "conveyor": lambda: plan_conveyor(Part.builtin("l-bracket"), 20.0, 0.2, eps=0.2),
    }[kind]
    with pytest.raises(PlanError, match=r"eps=0\.[23] mm is not below sigma=0\.2 mm"):
        run()
