"""`probe plan/validate/compare --conveyor`: the conveyor layouts from the command line."""

from __future__ import annotations

import json

import pytest

from planner.conveyor.beams import timing_eps
from probe_cli import main

BELT = ["--conveyor", "20", "--speed", "200", "--scan-rate", "1000", "--sigma", "0.3"]


def test_plan_takes_eps_from_the_timing_and_writes_the_layout(tmp_path, capsys):
    out = tmp_path / "c.json"
    assert main(["plan", "star", *BELT, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["conveyor"]["direction_deg"] == 20 and data["beams"]
    assert data["eps"] == pytest.approx(timing_eps(200.0, 1000.0, 0.0, None))
    every = sorted(i for b in data["beams"] for i in b["readings"])
    assert every == list(range(len(data["probes"])))
    assert main(["plan", "star", *BELT, "--eps", "0.05"]) == 0
    assert "eps  0.05 mm" in capsys.readouterr().out


def test_validate_holds_quantised_readings_to_the_bound(tmp_path, capsys):
    argv = ["validate", "l-bracket", *BELT, "--trials", "400", "--out", str(tmp_path / "v")]
    assert main([*argv, "--json", str(tmp_path / "s.json")]) == 0
    s = json.loads(tmp_path.joinpath("s.json").read_text())
    assert s["trials"] == 400 and s["violations"] == 0 and s["certified"]


def test_validate_a_saved_conveyor_plan(tmp_path, capsys):
    plan = tmp_path / "c.json"
    assert main(["plan", "t-slot", *BELT, "--json", str(plan)]) == 0
    argv = ["validate", "t-slot", "--conveyor", "20", "--plan", str(plan), "--trials", "200"]
    assert main([*argv, "--out", str(tmp_path / "v")]) == 0
    # The campaign ran the saved layout, not a fresh plan, and checked every trial.
    saved, used = (json.loads(f.read_text()) for f in (plan, tmp_path / "v" / "plan.json"))
    assert used["beams"] == saved["beams"] and used["probes"] == saved["probes"]
    summary = json.loads((tmp_path / "v" / "summary.json").read_text())
    assert summary["schema"] == "probe-validate/1" and summary["trials"] == 200
    assert summary["violations"] == 0 and summary["certified"]
    rows = (tmp_path / "v" / "trials.csv").read_text().splitlines()
    assert len(rows) == 201 and rows[0].startswith("trial,")


def test_compare_puts_the_plan_beside_uniform_skew_and_random(capsys):
    assert main(["compare", "l-bracket", *BELT]) == 0
    out = capsys.readouterr().out
    for layout in ("planner", "uniform", "skew", "random"):
        assert f"| {layout}" in out


@pytest.mark.parametrize(
    "extra",
    [["--array", "3"], ["--zone", "5:1"], ["--zone", "x"], ["--speed", "-1"], ["--jitter", "nan"]],
)
def test_bad_conveyor_options_are_one_line_exit_2(extra, capsys):
    assert main(["plan", "star", *BELT, *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("probe: error: ") and err.count("\n") == 1


@pytest.mark.parametrize("command", ["plan", "validate", "compare"])
def test_a_mesh_on_a_conveyor_is_refused_by_name(command, capsys):
    assert main([command, "mesh:tetrahedron", *BELT]) == 2
    err = capsys.readouterr().err
    assert err == "probe: error: --conveyor plans planar parts; mesh:tetrahedron is a mesh\n"


def test_interior_candidates_are_refused_for_a_mesh(capsys):
    assert main(["plan", "mesh:tetrahedron", "--interior", "2"]) == 2
    assert "--interior" in capsys.readouterr().err


def test_a_zone_left_of_the_centre_line_is_a_value_not_an_option(tmp_path, capsys):
    # argparse took "-10:10" for an option ("expected one argument").
    plan = tmp_path / "z.json"
    argv = ["plan", "rectangle", "--conveyor", "20", "--sigma", "0.3", "--zone", "-10:10"]
    assert main([*argv, "--json", str(plan)]) == 0
    offsets = [b["offset"] for b in json.loads(plan.read_text())["beams"]]
    assert offsets and all(-10 <= o <= 10 for o in offsets)


def test_the_table_counts_readings_not_beams(capsys):
    argv = ["plan", "rectangle", "--conveyor", "20", "--sigma", "0.3", "--speed", "200"]
    assert main([*argv, "--scan-rate", "1000"]) == 0
    assert "beams  2 (4 readings)" in capsys.readouterr().out
