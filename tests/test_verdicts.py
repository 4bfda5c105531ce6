"""What `probe validate` must show (issue 9): the verdict cannot switch itself off.

Each case runs the command line as a user would and reads summary.json back as strict
JSON (no Infinity or NaN), checking the exit code against the counts it reports.
"""

from __future__ import annotations

import json

import pytest

from planner import Part
from probe_cli import main

BUILTINS = ["triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12"]


def _strict(path) -> dict:
    def refuse(name):
        raise ValueError(f"summary.json holds {name}")

    return json.loads(path.read_text(), parse_constant=refuse)


def test_a_bias_beyond_eps_is_caught_and_exits_1(tmp_path, capsys):
    out = tmp_path / "D"
    assert main(["validate", "t-slot", "--trials", "200", "--bias", "0.1", "--out", str(out)]) == 1
    s = _strict(out / "summary.json")
    assert s["violations"] > 0 and s["outside_noise_model"] == 200
    assert s["violations_outside_noise_model"] == s["violations"]
    assert s["max_certified_ratio"] > 1.0 and s["certified"]


@pytest.mark.parametrize("name", BUILTINS)
def test_the_adversary_reaches_gamma_and_never_the_certificate(name, tmp_path, capsys):
    out = tmp_path / name
    argv = ["validate", name, "--noise", "adversarial", "--trials", "500", "--out", str(out)]
    assert main(argv) == 0
    s = _strict(out / "summary.json")
    assert s["violations"] == 0 and s["inconsistent"] == 0
    assert s["max_ratio"] >= 0.95  # the thesis's bound is tight in pybullet
    assert s["max_certified_ratio"] <= 1.0
    assert (out / "error_in_s.png").exists()


@pytest.mark.parametrize("name", BUILTINS)
def test_every_builtin_validates_certified_at_the_defaults(name, tmp_path, capsys):
    out = tmp_path / name
    assert main(["validate", name, "--trials", "300", "--out", str(out)]) == 0
    s = _strict(out / "summary.json")
    assert s["certified"] and s["gamma_certified"] <= 1.10 * s["gamma"]
    assert s["violations"] == 0 and s["max_certified_ratio"] <= 1.0


def _small_rectangle(tmp_path):
    small = tmp_path / "small.json"
    verts = (Part.builtin("rectangle").vertices * 0.15).tolist()  # R = 3.5 mm
    small.write_text(json.dumps({"name": "small", "units": "mm", "vertices": verts}))
    return small


def test_no_certificate_still_runs_and_exits_3(tmp_path, capsys):
    # Gamma (1.87 mm) nearly fills the ball's diameter (2 mm): nothing closes.
    out = tmp_path / "v"
    argv = ["validate", str(_small_rectangle(tmp_path)), "--sigma", "1.0", "--eps", "0.4"]
    assert main([*argv, "--trials", "50", "--out", str(out)]) == 3
    s = _strict(out / "summary.json")
    assert s["certified"] is False and s["gamma_certified"] is None
    assert s["max_certified_ratio"] is None and s["held_to"] == "gamma (no certificate)"
    assert s["max_bound_ratio"] is not None
    assert "no finite-sigma certificate" in s["certificate_note"]
    assert s["trials"] == 50


def test_the_coupled_bound_certifies_a_small_part_at_large_sigma_and_holds(tmp_path, capsys):
    # R = 3.5 mm at sigma 1 mm: the per-probe bound does not close, the coupled one does
    # (1.39 Gamma), and the adversary in pybullet stays within it.
    out = tmp_path / "v"
    argv = ["validate", str(_small_rectangle(tmp_path)), "--sigma", "1.0", "--trials", "100"]
    assert main([*argv, "--noise", "adversarial", "--out", str(out)]) == 0
    s = _strict(out / "summary.json")
    assert s["certified"] and s["violations"] == 0 and "coupled" in s["certificate_note"]
    assert s["max_certified_ratio"] <= 1.0 and s["trials"] == 100


def test_a_plan_naming_the_wrong_edge_is_refused(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    assert main(["plan", "l-bracket", "--json", str(plan)]) == 0
    data = json.loads(plan.read_text())
    data["probes"][0]["edge"] = (data["probes"][0]["edge"] + 2) % 6
    plan.write_text(json.dumps(data))
    capsys.readouterr()
    argv = ["validate", "l-bracket", "--plan", str(plan), "--out", str(tmp_path / "v")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "probe 0" in err and err.count("\n") == 1
