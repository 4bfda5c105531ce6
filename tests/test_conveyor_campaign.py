"""Conveyor validation through the shared campaign: trials.csv, resume, workers, Dask.

``probe validate PART --conveyor DEG`` ran in memory with a summary of its own (no
rows, no resume, one process). It now runs :func:`sim.campaigns.campaign.run_campaign` on a
:class:`sim.physics.conveyor.ConveyorWorld`: these tests hold its rows to what the campaign
promises every world (rows independent of workers, executor and chunks; a run killed
and started again ends with the rows of an uninterrupted one) and its verdict to the
conveyor's own (an inconsistent trial is a violation, on disk as in memory).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planner import Part
from planner.conveyor.plan import plan_conveyor
from planner.kinds import CONVEYOR
from probe_cli import main
from sim.campaigns.campaign import run_campaign
from sim.campaigns.integrity import simulate_kill
from sim.campaigns.records import read_block
from sim.campaigns.trial import CSV_FIELDS
from sim.errors import SimError
from sim.physics.conveyor import ConveyorWorld, validate_conveyor

ROOT = Path(__file__).resolve().parent.parent
BELT = ["--conveyor", "20", "--speed", "200", "--scan-rate", "1000", "--sigma", "0.3"]


@pytest.fixture(scope="module")
def world():
    plan = plan_conveyor(Part.builtin("l-bracket"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    return ConveyorWorld(plan)


def _rows(path: Path) -> int:
    return max(0, path.read_bytes().count(b"\n") - 1) if path.exists() else 0


def test_the_cli_writes_the_campaign_files_with_the_pose_columns(tmp_path, capsys):
    out = tmp_path / "v"
    argv = ["validate", "l-bracket", *BELT, "--trials", "30", "--seed", "2", "--out", str(out)]
    assert main(argv) == 0
    names = {p.name for p in out.iterdir()}
    assert {"plan.json", "campaign.json", "trials.csv", "summary.json", "ratio_hist.png"} <= names
    assert {"plan.png", "error_in_s.png"} <= names
    header = (out / "trials.csv").read_text().splitlines()[0].split(",")
    assert header == CSV_FIELDS
    assert [f"{c}_true" for c in CONVEYOR.pose.coordinates] == header[1:4]
    summary = json.loads((out / "summary.json").read_text())
    settings = json.loads((out / "campaign.json").read_text())
    assert summary["schema"] == "probe-validate/1" and summary["world"] == "conveyor"
    assert settings["world"] == "conveyor" and settings["mode"] == "scan"
    rows = read_block(out / "trials.csv")
    assert rows["trial"].tolist() == list(range(30))
    # The rows are the summary's: its counts and maxima are theirs.
    assert summary["violations"] == int(rows["violation"].sum()) == 0
    assert summary["max_error"] == pytest.approx(float(rows["error"].max()), rel=0, abs=0)
    assert (rows["gamma_certified"] == summary["bound"]).all()
    assert (rows["model_gap"] <= summary["eps_used"]).all()


def test_rows_do_not_depend_on_workers_chunks_or_where_the_run_stopped(world, tmp_path):
    whole = tmp_path / "whole"
    run_campaign(world, 120, whole, seed=5, progress=False)
    two = tmp_path / "two"
    run_campaign(world, 120, two, seed=5, workers=2, chunk=7, progress=False)
    assert (two / "trials.csv").read_bytes() == (whole / "trials.csv").read_bytes()
    # A run stopped after 50 trials, with its last row torn, then asked for all 120.
    cut = tmp_path / "cut"
    run_campaign(world, 50, cut, seed=5, progress=False)
    simulate_kill(cut, (cut / "trials.csv").stat().st_size - 9)
    assert _rows(cut / "trials.csv") == 49  # the torn row is not counted, and runs again
    resumed = run_campaign(world, 120, cut, seed=5, progress=False)
    assert (cut / "trials.csv").read_bytes() == (whole / "trials.csv").read_bytes()
    assert resumed["trials"] == 120


def test_the_campaign_and_the_in_memory_validation_are_one_trial_function(world, tmp_path):
    summary = run_campaign(world, 60, tmp_path, seed=3, progress=False)
    v = validate_conveyor(world.plan, trials=60, seed=3)
    rows = read_block(tmp_path / "trials.csv")
    assert np.array_equal(rows["error"], v.errors, equal_nan=True)
    assert summary["violations"] == v.violations and summary["mismatched"] == v.mismatched
    assert summary["max_bound_ratio"] == pytest.approx(v.max_ratio, rel=1e-12)


def test_a_bias_makes_trials_inconsistent_and_violations_are_errors_over_the_bound(world, tmp_path):
    # No pose explains a 2 mm bias: every trial inconsistent, counted apart; a violation
    # is an error above the bound (issue 23: inconsistent trials were all "violations").
    summary = run_campaign(world, 10, tmp_path, seed=1, noise=world.noise(bias=2.0), progress=False)
    rows = read_block(tmp_path / "trials.csv")
    assert summary["inconsistent"] == 10 and rows["outside_noise"].all() and summary["bias"] == 2.0
    over = rows["error"] > rows["gamma_certified"] * (1 + 1e-9)
    assert (rows["violation"] == over).all() and summary["violations"] == int(over.sum())


def test_a_resumed_row_is_held_to_the_conveyors_verdict(world, tmp_path):
    # A row on disk whose error is within the bound but says violated was edited, and
    # is refused.
    run_campaign(world, 5, tmp_path, seed=0, progress=False)
    path = tmp_path / "trials.csv"
    lines = path.read_bytes().decode().split("\r\n")
    cells = lines[2].split(",")
    col = CSV_FIELDS.index("violation")
    assert cells[col] == "False"
    cells[col] = "True"
    lines[2] = ",".join(cells)
    path.write_bytes("\r\n".join(lines).encode())
    with pytest.raises(SimError, match="line 3 .trial 1.: violation flag disagrees"):
        run_campaign(world, 5, tmp_path, seed=0, progress=False)


def test_adversarial_noise_pushes_errors_out_and_stays_within_the_bound(tmp_path, capsys):
    out = tmp_path / "a"
    argv = ["validate", "l-bracket", *BELT, "--trials", "40", "--noise", "adversarial"]
    assert main([*argv, "--out", str(out)]) == 0
    adv = json.loads((out / "summary.json").read_text())
    argv = ["validate", "l-bracket", *BELT, "--trials", "40", "--out", str(tmp_path / "u")]
    assert main(argv) == 0
    scans = json.loads((tmp_path / "u" / "summary.json").read_text())
    assert adv["noise"] == "adversarial" and adv["violations"] == 0 and adv["inconsistent"] == 0
    # The adversary's errors reach most of Gamma; the scans' stay well inside it.
    assert adv["median_ratio"] > 0.8 > scans["max_ratio"]
    assert adv["max_bound_ratio"] <= 1.0


def test_a_changed_setting_is_refused_on_resume(tmp_path, capsys):
    out = tmp_path / "v"
    argv = ["validate", "l-bracket", *BELT, "--trials", "5", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    assert main([*argv, "--seed", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds trials with other seed" in err


def test_dask_gives_the_local_rows(tmp_path, capsys):
    pytest.importorskip("distributed")
    argv = ["validate", "l-bracket", *BELT, "--trials", "40", "--seed", "4"]
    assert main([*argv, "--out", str(tmp_path / "local")]) == 0
    assert main([*argv, "--executor", "dask", "--workers", "1", "--out", str(tmp_path / "d")]) == 0
    local = (tmp_path / "local" / "trials.csv").read_bytes()
    assert (tmp_path / "d" / "trials.csv").read_bytes() == local


def _kill_and_resume(tmp_path: Path, trials: int, kill_after: int) -> dict:
    """Run ``probe validate --conveyor`` with 2 workers, SIGKILL it once ``kill_after``
    rows are on disk, start the same command again; then run it uninterrupted. Returns
    what was measured (rows kept, seconds)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    base = [sys.executable, "-m", "probe_cli", "validate", "l-bracket", *BELT]
    cmd = [*base, "--trials", str(trials), "--seed", "7", "--workers", "2"]
    cut, whole = tmp_path / "cut", tmp_path / "whole"
    run = dict(cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    t0 = time.perf_counter()
    proc = subprocess.Popen([*cmd, "--out", str(cut)], **run)
    try:
        while _rows(cut / "trials.csv") < kill_after and proc.poll() is None:
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        proc.kill()
    killed_at = time.perf_counter() - t0
    kept = _rows(cut / "trials.csv")
    assert proc.returncode == -signal.SIGKILL, "the run ended before it was killed"
    assert kill_after <= kept < trials
    t1 = time.perf_counter()
    again = subprocess.run([*cmd, "--out", str(cut)], timeout=600, **run)
    resume_s = time.perf_counter() - t1
    assert again.returncode == 0, again.stderr
    t2 = time.perf_counter()
    ref = subprocess.run([*cmd, "--out", str(whole)], timeout=600, **run)
    whole_s = time.perf_counter() - t2
    assert ref.returncode == 0, ref.stderr
    assert (cut / "trials.csv").read_bytes() == (whole / "trials.csv").read_bytes()
    assert _rows(whole / "trials.csv") == trials
    a = json.loads((cut / "summary.json").read_text())
    b = json.loads((whole / "summary.json").read_text())
    assert {k: v for k, v in a.items() if k != "trials_per_s"} == {
        k: v for k, v in b.items() if k != "trials_per_s"
    }
    return {"kept": kept, "killed_s": killed_at, "resume_s": resume_s, "whole_s": whole_s}


def test_a_killed_conveyor_campaign_resumes_to_the_same_rows_small(tmp_path):
    m = _kill_and_resume(tmp_path, trials=400, kill_after=60)
    print(m)


@pytest.mark.slow
def test_3000_conveyor_trials_on_2_workers_killed_and_resumed_match_a_whole_run(tmp_path):
    m = _kill_and_resume(tmp_path, trials=3000, kill_after=300)
    print(m)
