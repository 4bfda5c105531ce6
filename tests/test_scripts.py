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


def test_plan_meshes_script_checks_every_probe_and_renders(tmp_path):
    import json

    out = tmp_path / "meshes.json"
    r = _run("scripts/plan_meshes.py", "--builtin", "l-bracket", "--poses", "6", "--out", str(out))
    assert r.returncode == 0, r.stderr
    (row,) = json.loads(out.read_text())["rows"]
    # Every probe is cast at every pose, and the plan's probes stay on target (the
    # planner's validity proof, so 0 of them off target); Gamma_all <= Gamma since the
    # chosen probes are a subset of all candidates.
    assert row["checks"] == row["probes"] * 6 and row["off_target"] == 0
    assert row["gamma_all"] <= row["gamma"]
    assert row["faces"] > 0 and row["candidates"] >= row["probes"] >= 6
    assert f"| mesh:l-bracket | {row['faces']:,} |" in r.stdout
    table = _run("scripts/bench_table.py", "--dir", str(tmp_path))
    assert table.returncode == 0 and "| mesh:l-bracket |" in table.stdout
    bad = _run("scripts/plan_meshes.py", "--only", "nosuch", "--out", str(out))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "nosuch" in bad.stderr
    # The check can fail: probes slid 5 mm across their beams leave their facets or miss.
    import dataclasses
    import importlib.util

    import numpy as np

    from planner.mesh import Mesh
    from planner.spatial_plan import plan_mesh

    spec = importlib.util.spec_from_file_location("plan_meshes", ROOT / "scripts/plan_meshes.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    s = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")
    assert script.check_probes(s, 4)["off_target"] == 0
    side = np.array([0.3, 0.5, 0.8])
    moved = [
        dataclasses.replace(p, start=p.start + 5 * np.cross(p.direction, side)) for p in s.probes
    ]
    c = script.check_probes(dataclasses.replace(s, probes=moved, certificate=s.certificate), 4)
    assert c["off_target"] > 0 and c["off_target"] == c["misses"] + c["left_target"]
