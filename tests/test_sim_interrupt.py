"""Slow modes: chunks of about a second, and an interrupted campaign keeps its rows."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planner import Part, plan
from planner.kinds import load_plan
from sim.campaigns.campaign import CHUNK_SECONDS, chunk_size, run_campaign, trial_cost

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    "mode, pose", [("binary", "uniform"), ("swept", "settle"), ("binary", "settle")]
)
@pytest.mark.parametrize("probes, workers", [(5, 1), (5, 2), (12, 2), (40, 1)])
def test_slow_modes_cut_chunks_to_about_a_second(mode, pose, probes, workers):
    # Review F7: chunks were sized by ray batches (512 trials and up) whatever the mode;
    # a 500-trial chunk of settled poses ran for a minute before writing a row.
    cost = trial_cost(mode, pose, probes)
    for todo in (1, 7, 1000, 10**6):
        size = chunk_size(probes, todo, workers, seconds_per_trial=cost)
        assert 1 <= size <= todo and size * cost <= CHUNK_SECONDS
        dask = chunk_size(probes, todo, workers, batches=8, seconds_per_trial=cost)
        assert dask * cost <= CHUNK_SECONDS
    # Not cut finer than it needs: a chunk holds most of a second's trials.
    assert (chunk_size(probes, 10**6, workers, seconds_per_trial=cost) + 1) * cost > CHUNK_SECONDS


def test_swept_uniform_chunks_keep_their_ray_batch_size():
    assert trial_cost("swept", "uniform", 10) is None
    for args in [(10, 30_000, 1), (10, 20_000, 2), (10, 10**6, 2, 8)]:
        assert chunk_size(*args, seconds_per_trial=None) == chunk_size(*args)


def _rows(path: Path) -> int:
    return max(0, path.read_bytes().count(b"\n") - 1) if path.exists() else 0


@pytest.mark.slow
def test_an_interrupted_slow_campaign_keeps_its_rows_and_resumes_identically(tmp_path):
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(plan(Part.resolve("triangle"), 0.3, 0.025).to_json())
    trials, out = 240, tmp_path / "cut"
    args = ["--plan", str(plan_file), "--pose", "settle", "--trials", str(trials)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "probe_cli", "validate", *args, "--workers", "2"]
    proc = subprocess.Popen(
        [*cmd, "--out", str(out)],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # Interrupt as soon as rows are on disk: they come a chunk (a second) at a time,
        # where they came 120 at once (half the campaign, a worker's one chunk) before.
        while not _rows(out / "trials.csv") and proc.poll() is None:
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=60)[1]
    finally:
        proc.kill()
    assert proc.returncode == 130 and err.strip().endswith("probe: interrupted"), err
    kept = _rows(out / "trials.csv")
    assert 0 < kept <= trials // 4  # rows kept, in chunks far below a worker's share
    s = load_plan(plan_file)
    resumed = run_campaign(s, trials, out, pose="settle", progress=False)
    whole = run_campaign(s, trials, tmp_path / "whole", pose="settle", progress=False)
    assert (out / "trials.csv").read_bytes() == (tmp_path / "whole" / "trials.csv").read_bytes()
    drop = ("trials_per_s",)
    assert {k: v for k, v in resumed.items() if k not in drop} == {
        k: v for k, v in whole.items() if k not in drop
    }
