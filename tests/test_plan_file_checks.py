"""A plan file is checked against the real part, curves included, and nothing in it is
printed as the tool's own unless re-derived (issue 23, section 4).

Each test is a forgery found by review that passed before: an arc moved by 1 eps with
its chords kept, a stale or forged note, ``"candidates": -3``, ``"seed": "abc"``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planner import Part, plan
from planner.conveyor.io import conveyor_plan_to_json
from planner.conveyor.plan import ConveyorPlan, plan_conveyor
from planner.errors import PlanError
from planner.kinds import load_plan
from planner.planar.features import Arc
from planner.planar.matching import check_same_part, feature_mismatch, match_tolerance
from planner.spatial.mesh import Mesh
from planner.spatial.strategy import plan_mesh
from probe_cli.main import main

_HERE = Path(__file__).resolve().parents[2] / "shared" / "data" / "cad2d"
# CI lays shared/ beside the clone; a worktree sees it where the machine keeps it.
CAD = _HERE if _HERE.is_dir() else Path("/work/shared/data/cad2d")


def _half_disc() -> Part:
    t = np.linspace(0, np.pi, 17)
    return Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)


@pytest.fixture(scope="module")
def wrench_plan(tmp_path_factory):
    assert CAD.is_dir(), f"the shared CAD drawings are missing: expected them in {CAD}"
    path = tmp_path_factory.mktemp("wrench") / "wrench.json"
    assert main(["plan", str(CAD / "wrench.dxf"), "--json", str(path)]) == 0
    return json.loads(path.read_text())


def _arc_probe(data: dict) -> tuple[int, dict]:
    for p in data["probes"]:
        if data["part"]["boundary"][p["feature"]]["kind"] == "arc":
            return p["feature"], p
    raise AssertionError("the wrench plan has no arc probe")


def test_an_arc_moved_by_one_eps_with_its_chords_kept_is_refused(wrench_plan, tmp_path, capsys):
    # The review's edit: the arc's centre moved 1 eps along its probe's beam, the probe's
    # contact with it (so the file is self-consistent); the polygon untouched.
    data = json.loads(json.dumps(wrench_plan))
    k, probe = _arc_probe(data)
    d = np.array(probe["direction"])
    arc = data["part"]["boundary"][k]
    arc["center"] = (np.array(arc["center"]) + data["eps"] * d).tolist()
    probe["contact"] = (np.array(probe["contact"]) + data["eps"] * d).tolist()
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(data))
    load_plan(edited)  # alone, the file is consistent: its own part is its truth
    capsys.readouterr()
    assert main(["plan", str(CAD / "wrench.dxf"), "--plan", str(edited)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"arc {k} of the plan differs from the part's by 0.000984 in in its centre" in err
    # The untouched file is accepted beside the same drawing.
    honest = tmp_path / "honest.json"
    honest.write_text(json.dumps(wrench_plan))
    assert main(["plan", str(CAD / "wrench.dxf"), "--plan", str(honest)]) == 0


@pytest.mark.parametrize(
    ("edit", "what"),
    [
        (lambda a: Arc(a.center, a.radius + 0.01, a.start_angle, a.end_angle), "radius"),
        (lambda a: Arc(a.center, a.radius, a.start_angle + 1e-3, a.end_angle), "start angle"),
        (lambda a: Arc(a.center, a.radius, a.start_angle, a.end_angle - 1e-3), "end angle"),
        (lambda a: Arc(a.center, a.radius, a.start_angle, a.end_angle, False), "concave"),
    ],
)
def test_each_quantity_of_an_arc_is_compared(edit, what):
    part = _half_disc()
    arc, line = part.boundary
    forged = Part(part.vertices, boundary=[edit(arc), line])
    with pytest.raises(PlanError, match=f"arc 0 of the plan .*{what}"):
        check_same_part(forged, part, 0.025)
    check_same_part(part, part, 0.025)


def test_the_tolerance_is_a_thousandth_of_eps_and_a_line_end_is_compared():
    assert match_tolerance(0.025, 30.0) == pytest.approx(2.5e-5)
    sq = Part([[0, 0], [10, 0], [10, 10], [0, 10]])
    near = Part([[0, 0], [10, 0], [10, 10 + 2e-5], [0, 10]])
    assert feature_mismatch(sq, near, match_tolerance(0.025, sq.radius)) is None
    far = Part([[0, 0], [10, 0], [10, 10 + 3e-5], [0, 10]])
    why = feature_mismatch(sq, far, match_tolerance(0.025, sq.radius))
    assert why == "line 1 of the plan differs from the part's by 3e-05 mm in its end"
    with pytest.raises(PlanError, match="the plan was made for part"):
        check_same_part(sq, far, 0.025)  # its polygon differs too


def _planar_file(tmp_path: Path, **edits) -> Path:
    data = json.loads(plan(Part.builtin("triangle"), method="greedy").to_json())
    data.update(edits)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(data))
    return path


def test_a_stale_certificate_note_is_not_printed_beside_the_rederived_one(tmp_path, capsys):
    stale = "certified: pose error <= 0.078477 mm for the exact model over the sigma-ball"
    path = _planar_file(tmp_path, notes=[stale])
    s = load_plan(path)
    assert stale not in s.notes and s.notes == [s.certificate.note]
    assert main(["plan", "--plan", str(path)]) == 0
    assert "0.078477" not in capsys.readouterr().out


def test_forged_notes_are_printed_as_the_files_not_the_tools(tmp_path, capsys):
    path = _planar_file(tmp_path, notes=["validated: 0 violations in 1,000,000 trials"])
    assert main(["plan", "--plan", str(path)]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "validated" in ln]
    assert lines == ["note  plan file says: validated: 0 violations in 1,000,000 trials"]
    # Beside the part the part's own notes replace the file's.
    assert main(["plan", "triangle", "--plan", str(path)]) == 0
    assert "validated" not in capsys.readouterr().out


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("candidates", -3, "candidates must be a whole number of at least 1, got -3"),
        ("candidates", 2, "candidates 2 is below the plan's 5 probes"),
        ("seed", "abc", "seed must be null or a whole number of at least 0, got 'abc'"),
        ("sigma", "0.5", "sigma must be a number, got '0.5'"),
        ("method", 7, "method must be a non-empty string, got 7"),
        ("elapsed_s", -1, "elapsed_s must be at least 0, got -1"),
        ("target", {"tolerance": "0.1"}, "target.tolerance must be a number"),
        ("notes", "forged", "notes must be a list of strings"),
    ],
)
def test_a_mistyped_planar_field_is_one_line(tmp_path, capsys, field, value, message):
    path = _planar_file(tmp_path, **{field: value})
    assert main(["plan", "--plan", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("candidates", -3, "candidates must be a whole number of at least 1, got -3"),
        ("seed", "abc", "seed must be null or a whole number"),
        ("notes", [3], "notes must be a list of strings"),
    ],
)
def test_a_mistyped_spatial_field_is_refused_by_the_same_check(field, value, message):
    data = json.loads(plan_mesh(Mesh.builtin("tetrahedron"), method="greedy").to_json())
    data[field] = value
    with pytest.raises(PlanError, match=message):
        load_plan(data)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("n_candidates", -3, "n_candidates must be a whole number of at least 0, got -3"),
        ("method", 7, "method must be a non-empty string"),
        ("gamma_all", "0.1", "gamma_all must be a number"),
        ("elapsed_s", -2.0, "elapsed_s must be at least 0"),
        ("notes", {"a": 1}, "notes must be a list of strings"),
    ],
)
def test_a_mistyped_conveyor_field_is_refused_by_the_same_check(field, value, message):
    layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    data = json.loads(conveyor_plan_to_json(layout))
    data[field] = value
    with pytest.raises(PlanError, match=message):
        ConveyorPlan.from_json(data)


def test_a_conveyor_layouts_notes_are_rederived_or_marked():
    layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    data = json.loads(conveyor_plan_to_json(layout))
    data["notes"] = ["certified: pose error <= 0.001 mm", "read from a drawing"]
    back = ConveyorPlan.from_json(data)
    assert back.notes == ["plan file says: read from a drawing"]
