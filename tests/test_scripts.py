"""The scripts are thin entry points: they run, write their outputs, and fail cleanly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*args):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT)


def test_figures_script_writes_every_figure(tmp_path):
    # The spatial picture goes to tmp_path too: a test must not rewrite the README's.
    spatial = tmp_path / "spatial.png"
    args = ("--out", str(tmp_path), "--part", "l-bracket", "--spatial-png", str(spatial))
    r = _run("scripts/figures.py", *args)
    assert r.returncode == 0, r.stderr
    for name in ("fig2_candidates", "fig4_edge_regions", "fig6_translation_regions", "S_and_dual"):
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert spatial.read_bytes()[:4] == b"\x89PNG"


def test_figures_script_bad_part_is_one_line_exit_2(tmp_path):
    r = _run("scripts/figures.py", "--out", str(tmp_path), "--part", "nosuch")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def test_monte_carlo_script_runs_a_small_grid(tmp_path):
    cfg = tmp_path / "grid.yaml"
    cfg.write_text(f"out: {tmp_path / 'mc'}\ntrials: 8\nparts: [rectangle]\nsigma: [0.3]\n")
    r = _run("scripts/monte_carlo.py", str(cfg), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "violations 0" in r.stdout and r.stderr == ""
    bad = tmp_path / "bad.yaml"
    bad.write_text("trials: [\n")
    r = _run("scripts/monte_carlo.py", str(bad))
    assert r.returncode == 2 and "not valid YAML" in r.stderr
