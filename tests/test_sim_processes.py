"""Campaigns as processes: a killed run resumes to the same file; workers die with it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from sim.campaigns.records import read_trials

pytestmark = pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table")


def _children(pid: int) -> set[int]:
    """Live descendants of ``pid`` (zombies excluded: they are gone, just not reaped)."""
    parent = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2 :].split()
        if fields[0] != "Z":
            parent[int(d.name)] = int(fields[1])
    out, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parent.items() if pp in frontier} - out
        out |= frontier
    return out


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text()
        except OSError:
            continue
        if state[state.rfind(")") + 2] != "Z":
            alive.add(p)
    return alive


def _wait_for_rows(csv_path: Path, proc: subprocess.Popen, rows: int, timeout: float) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if csv_path.exists() and csv_path.read_bytes().count(b"\n") > rows:
            return
        assert proc.poll() is None, "the campaign ended before it was killed"
        time.sleep(0.02)
    raise AssertionError(f"no {rows} rows within {timeout} s")


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_workers_end_when_the_campaign_is_killed(tmp_path, executor):
    if executor == "dask":
        import distributed  # noqa: F401  (declared in [test])
    script = textwrap.dedent(
        f"""
        from planner import Part, plan
        from sim.campaigns.campaign import run_campaign
        s = plan(Part.builtin("rectangle"), 0.3, 0.025)
        run_campaign(s, 10**6, {str(tmp_path)!r}, workers=2, chunk=20, progress=False,
                     executor={executor!r})
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.DEVNULL)
    try:
        _wait_for_rows(tmp_path / "trials.csv", proc, 100, timeout=120)
        workers = _children(proc.pid)
        assert len(workers) >= 2
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    deadline = time.time() + 5.0
    while _alive(workers) and time.time() < deadline:
        time.sleep(0.05)
    left = _alive(workers)
    for p in left:  # leave nothing behind for the next test, then fail
        os.kill(p, signal.SIGKILL)
    assert not left, f"{len(left)} worker processes outlived their campaign"


def test_a_killed_validate_resumes_to_the_uninterrupted_results(tmp_path):
    from planner.kinds import load_plan
    from sim.campaigns.campaign import run_campaign

    trials = 10_000  # four chunks of the star's 5 probes: the kill lands between them
    argv = [sys.executable, "-m", "probe_cli", "validate", "star", "--trials", str(trials)]
    argv += ["--seed", "4"]
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [*argv, "--out", str(cut)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    csv_path = cut / "trials.csv"
    try:
        _wait_for_rows(csv_path, proc, 1, timeout=120)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    done_before = len(read_trials(csv_path))
    assert 0 < done_before < trials, "the run was not interrupted mid-way"
    subprocess.run([*argv, "--out", str(cut)], check=True, capture_output=True)
    # The uninterrupted run, in process (a command's start-up saved): the plan the command
    # made and its default settings.
    full = tmp_path / "full"
    run_campaign(load_plan(cut / "plan.json"), trials, full, seed=4, progress=False)
    assert csv_path.read_bytes() == (full / "trials.csv").read_bytes()
