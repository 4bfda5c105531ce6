"""Ctrl-C at any moment of a ``probe`` command: one line "probe: interrupted", exit 130.

Review F-I1: a Ctrl-C while the subcommands' imports loaded (numpy, scipy, shapely,
pybullet: the first ~2 s of every command) printed a KeyboardInterrupt traceback and
died by the signal. Review F-D1: one while ``--executor dask`` started its LocalCluster
printed distributed's AssertionError traceback after "probe: interrupted".
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from probe_cli.main import EXIT_INTERRUPTED, EXIT_UNCHECKED

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
#: Longest wait for a state of the child process (start-up is ~2 s unloaded).
PATIENCE_S = 60.0

needs_proc = pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc")


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "probe_cli", *args],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(condition, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + PATIENCE_S
    while not condition():
        assert proc.poll() is None, "the command ended before it could be interrupted"
        assert time.monotonic() < deadline, "the command never reached the state awaited"
        time.sleep(0.005)


def _mapped(pid: int, name: str) -> bool:
    try:
        return name in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _interrupt(proc: subprocess.Popen) -> str:
    assert proc.poll() is None, "the command ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=PATIENCE_S)[1]
    finally:
        proc.kill()


def test_the_exit_codes_of_main_are_those_the_commands_return():
    from probe_cli.commands.validate import exit_code

    unbounded = {"violations": 0, "certified": True, "trials": 5, "unbounded": 5}
    assert exit_code(unbounded) == EXIT_UNCHECKED == 4
    assert EXIT_INTERRUPTED == 130


def test_importing_the_command_line_loads_none_of_the_heavy_libraries():
    # The imports main does not run under its handling of Ctrl-C must be light: numpy and
    # the rest load inside main (they took the first ~2 s of every command).
    code = "import sys, probe_cli.main; print(sorted({'numpy', 'pybullet'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True)
    assert out.stdout.strip() == "[]", out.stderr


@needs_proc
@pytest.mark.parametrize("delay", [0.0, 0.3, 0.8, 1.4])
def test_ctrl_c_while_the_command_starts_is_one_line_and_exit_130(delay, tmp_path):
    # A campaign far too long to end first. The interrupt comes once numpy's library is
    # mapped (the imports are under way; before that the interpreter itself starts,
    # which no code of the package can cover), then ``delay`` later.
    proc = _start(["validate", "triangle", "--trials", "1000000", "--out", "run"], tmp_path)
    _wait_for(lambda: _mapped(proc.pid, "numpy"), proc)
    time.sleep(delay)
    err = _interrupt(proc)
    assert (proc.returncode, err.splitlines()) == (130, ["probe: interrupted"]), err


def _spawned_workers(pid: int) -> set[int]:
    """Pids of the multiprocessing workers ``pid`` spawned (Dask's nanny starts them so)."""
    found = set()
    for children in Path(f"/proc/{pid}/task").glob("*/children"):
        try:
            pids = children.read_text().split()
        except OSError:
            continue
        for child in pids:
            try:
                cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
            except OSError:
                continue
            if b"spawn_main" in cmdline:
                found.add(int(child))
    return found


@needs_proc
@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.4, 0.8, 1.2])
def test_ctrl_c_while_a_dask_cluster_starts_is_one_line_and_leaves_no_worker(delay, tmp_path):
    pytest.importorskip("distributed")
    args = ["validate", "triangle", "--trials", "1000000", "--out", "run"]
    proc = _start([*args, "--executor", "dask", "--workers", "2"], tmp_path)
    workers: set[int] = set()

    def starting() -> bool:
        workers.update(_spawned_workers(proc.pid))
        return bool(workers)

    # From the first worker process on, the cluster is starting: 3.5-6 s after launch,
    # where 5 of 11 interrupts printed a traceback.
    _wait_for(starting, proc)
    deadline = time.monotonic() + delay
    while time.monotonic() < deadline:
        starting()
        time.sleep(0.01)
    err = _interrupt(proc)
    assert (proc.returncode, err.splitlines()) == (130, ["probe: interrupted"]), err
    # Reaped, not merely dead: none is left behind, not even as a zombie.
    assert not [pid for pid in workers if Path(f"/proc/{pid}").exists()], workers
