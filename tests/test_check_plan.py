"""planner.testing.check_plan: every kind of plan passes, and a probe moved off its
feature is refused by the check that names it.

Each kind is planned once per module (planar, arc, mesh, conveyor); the refusals edit
the plan dict as a hand-edited plan file would be, so the part comes from the file.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from planner import Part, plan
from planner.certificate.bound import Drift
from planner.conveyor.plan import plan_conveyor
from planner.spatial.mesh import Mesh
from planner.spatial.strategy import plan_mesh
from planner.testing import (
    check_contacts_and_gradients,
    check_drift_bound,
    check_gamma_primal_dual,
    check_json_round_trip,
    check_plan,
    check_probes_valid,
    dual_gamma,
    feature_hits,
    gamma_oracle,
)
from planner.testing.plans import plan_view

CAD = Path(__file__).resolve().parents[2] / "shared" / "data" / "cad2d"


@pytest.fixture(scope="module")
def planar():
    return plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025)


@pytest.fixture(scope="module")
def arc():
    # CI lays shared/ beside the clone: a missing drawing fails, as in test_cad.
    assert CAD.is_dir(), f"the shared CAD drawings are missing: expected them in {CAD}"
    return plan(Part.from_file(CAD / "wrench.dxf", units="mm"), sigma=0.5, eps=0.025)


@pytest.fixture(scope="module")
def mesh():
    return plan_mesh(Mesh.builtin("l-bracket"), sigma=0.5, eps=0.025)


@pytest.fixture(scope="module")
def conveyor():
    return plan_conveyor(Part.builtin("l-bracket"), 30.0, sigma=0.3, speed=200.0, scan_rate=1000.0)


KINDS = ["planar", "arc", "mesh", "conveyor"]


def _targets(kind: str, d: dict) -> list:
    key = "facet" if kind == "mesh" else "edge" if kind == "conveyor" else "feature"
    return [p[key] for p in d["probes"]]


@pytest.mark.parametrize("kind", KINDS)
def test_check_plan_accepts_the_plan_object_and_its_dict(kind, request):
    s = request.getfixturevalue(kind)
    check_plan(s)
    check_plan(copy.deepcopy(s.to_dict()))


def test_the_arc_plan_has_an_arc_probe(arc):
    # Otherwise the arc branch of the oracle would go unchecked.
    assert any(arc.part.boundary[p.feature].kind == "arc" for p in arc.probes)


@pytest.mark.parametrize("kind", ["planar", "arc", "mesh"])
def test_a_probe_moved_onto_another_features_beam_is_refused(kind, request):
    d = copy.deepcopy(request.getfixturevalue(kind).to_dict())
    targets = _targets(kind, d)
    P = d["probes"]
    # The probe to move: the arc probe of the arc plan, else the first one.
    if kind == "arc":
        boundary = d["part"]["boundary"]
        i = next(k for k, p in enumerate(P) if boundary[p["feature"]]["kind"] == "arc")
    else:
        i = 0
    j = next(k for k, t in enumerate(targets) if t != targets[i])
    P[i]["start"], P[i]["direction"] = P[j]["start"], P[j]["direction"]
    with pytest.raises(AssertionError) as info:
        check_plan(d)
    msg = str(info.value)
    assert msg.startswith("check_probes_valid: ") and f"probe {i} " in msg, msg
    assert f"first hits {'facet' if kind == 'mesh' else 'feature'} {targets[j]}" in msg, msg


def test_a_conveyor_beam_moved_off_the_part_is_refused(conveyor):
    d = copy.deepcopy(conveyor.to_dict())
    i = len(d["probes"]) - 1
    p = d["probes"][i]
    across = np.array([-p["direction"][1], p["direction"][0]])
    p["start"] = (np.array(p["start"]) + 3 * conveyor.part.radius * across).tolist()
    with pytest.raises(AssertionError) as info:
        check_plan(d)
    msg = str(info.value)
    assert msg.startswith("check_probes_valid: ") and f"probe {i} " in msg, msg
    assert "misses the part" in msg, msg


def test_a_conveyor_record_on_another_beams_line_is_refused(conveyor):
    # Reading 0 of beam 0 given beam 1's line: the first crossing is another edge, or the
    # same edge at another reading; either way the record is not what the part gives.
    d = copy.deepcopy(conveyor.to_dict())
    a, b = d["beams"][0]["readings"][0], d["beams"][1]["readings"][0]
    P = d["probes"]
    P[a]["start"], P[a]["direction"] = P[b]["start"], P[b]["direction"]
    with pytest.raises(AssertionError) as info:
        check_plan(d)
    msg = str(info.value)
    assert f"probe {a} " in msg and msg.split(":")[0] in (
        "check_probes_valid",
        "check_contacts_and_gradients",
    ), msg


def test_a_probe_that_slips_off_its_edge_inside_the_ball_is_refused(planar):
    # A contact 0.2 h from its edge's end still hits at the nominal pose, but the ball's
    # worst poses move the part by up to h = sqrt(2) sigma: only those poses see it, and
    # they are cast even without random samples.
    d = copy.deepcopy(planar.to_dict())
    p = d["probes"][0]
    part = planar.part
    a, b = part.vertices[p["edge"]], part.vertices[(p["edge"] + 1) % part.n_edges]
    contact = b + 0.2 * math.sqrt(2) * planar.sigma * (a - b) / np.linalg.norm(a - b)
    p["start"] = (np.array(p["start"]) + contact - np.array(p["contact"])).tolist()
    p["contact"] = contact.tolist()
    _, hit = feature_hits(part, np.zeros(3), [p["start"]], [p["direction"]])
    assert hit[0] == p["feature"]
    with pytest.raises(AssertionError, match=r"^check_probes_valid: probe 0 .*weighted pose"):
        check_probes_valid(d, samples=0)


def test_a_drift_bound_below_the_sampled_drift_is_refused(planar):
    drift = planar.certificate.drift
    halved = replace(planar, certificate=replace(planar.certificate, drift=Drift(
        drift.components / 2, drift.norm / 2)))  # fmt: skip
    check_drift_bound(planar)
    with pytest.raises(AssertionError, match=r"^check_drift_bound: probe \d+ "):
        check_drift_bound(halved)


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
@pytest.mark.parametrize("kind", ["planar", "mesh"])
def test_dual_gamma_agrees_with_the_qhull_oracle_and_the_vertices(kind, norm, request):
    s = request.getfixturevalue(kind)
    G = plan_view(s).vectors("gradient")
    from planner.core.displacement import gamma

    assert dual_gamma(G, s.eps, norm) == pytest.approx(gamma(G, s.eps, norm), rel=1e-7)
    if norm == "2":
        assert dual_gamma(G, s.eps) == pytest.approx(gamma_oracle(G, s.eps), rel=1e-9)


@pytest.fixture(scope="module")
def curved():
    import pybullet_data

    path = Path(pybullet_data.getDataPath()) / "differential" / "diff_leftshaft.stl"
    return plan_mesh(Mesh.from_file(path, slivers="keep"), sigma=0.5, eps=0.025, method="greedy")


def test_a_curved_mesh_plans_patch_probes_that_pass_every_check_but_the_round_trip(curved):
    assert any(p.patch >= 0 for p in curved.probes)
    check_probes_valid(curved)  # a patch probe may hit any triangle of its patch
    check_contacts_and_gradients(curved)
    check_gamma_primal_dual(curved)
    check_drift_bound(curved)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="SpatialStrategy.from_json rebuilds every probe with patch -1 (planner/spatial/"
    "strategy.py _checked_probe), so a curved mesh's patch probes come back as facet probes",
)
def test_a_curved_mesh_plan_keeps_its_patch_probes_through_json(curved):
    check_json_round_trip(curved)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    ("field", "value", "says"),
    [
        ("gamma_certified", 0.001, "claims gamma_certified 0.001"),
        ("gamma_certified", -1.0, "claims gamma_certified -1.0"),
        ("certified", False, "claims certified False"),
        ("lower_bound", 200, "lower.bound 200 is not"),
    ],
)
def test_a_forged_claim_in_the_file_is_refused(kind, field, value, says, request):
    # Found by review: the loaders re-derive these, so nothing showed a forged file.
    d = copy.deepcopy(request.getfixturevalue(kind).to_dict())
    d[field] = value
    # A loader that refuses the claim itself (the planar lower bound) fails the round trip.
    check = "(check_stored_claims|check_json_round_trip)"
    with pytest.raises(AssertionError, match=f"{check}: .*{says}"):
        check_plan(d, samples=4)


@pytest.mark.parametrize("kind", ["planar", "mesh", "conveyor"])
@pytest.mark.parametrize(("field", "value"), [("sigma", math.inf), ("norm", "7")])
def test_fields_no_check_can_read_fail_as_check_plan(kind, field, value, request):
    d = copy.deepcopy(request.getfixturevalue(kind).to_dict())
    d[field] = value
    with pytest.raises(AssertionError, match="^check_plan: the plan's fields cannot be checked"):
        check_plan(d, samples=4)
