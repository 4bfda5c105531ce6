"""The probe command line: output, JSON, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from planner.cli import main


def test_plan_prints_table_and_writes_json(tmp_path, capsys):
    out = tmp_path / "p.json"
    png = tmp_path / "p.png"
    assert main(["plan", "triangle", "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    for word in ("probes", "Gamma", "Gamma_all", "lower bound", "time"):
        assert word in text
    assert json.loads(out.read_text())["schema"] == "probe-plan/1"
    assert png.exists()


def test_plan_json_to_stdout_is_pure_json(capsys):
    assert main(["plan", "rectangle", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["part"]["name"] == "rectangle"


def test_parts_lists_builtins(capsys):
    assert main(["parts"]) == 0
    out = capsys.readouterr().out
    assert "t-slot" in out and "gear:N" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "nosuch"],
        ["plan", "missing.json"],
        ["plan", "triangle", "--sigma", "-1"],
        ["plan", "triangle", "--eps", "0"],
        ["plan", "triangle", "--tolerance", "-0.5"],
        ["plan", "triangle", "--target-gamma", "0.001"],
        ["plan", "triangle", "--sigma", "40"],
        ["plan", "triangle", "--directions", "sideways"],
        ["plan", "triangle", "--tolerance", "0.1", "--max-probes", "3"],
        ["plan", "triangle", "--sigma", "abc"],
        ["frobnicate"],
    ],
)
def test_bad_input_one_line_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("probe: error: ") and err.count("\n") == 1


def test_unreadable_and_corrupt_files(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["plan", str(bad)]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    d = tmp_path / "dir.json"
    d.mkdir()
    assert main(["plan", str(d)]) == 2


def test_console_script_runs_as_module():
    r = subprocess.run(
        [sys.executable, "-m", "planner.cli", "plan", "nosuch"], capture_output=True, text=True
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
