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


def test_bench_table_writes_between_the_markers_of_its_page(tmp_path):
    import json

    bench = tmp_path / "bench"
    bench.mkdir()
    sim = {"part": "star", "probes": 3, "ratio": 0.4, "goal_ratio": 0.25}
    for name, data in (("planner.json", {}), ("thesis_claims.json", {}), ("sim.json", sim)):
        (bench / name).write_text(json.dumps(data))
    doc = tmp_path / "benchmarks.md"
    head = "# Benchmarks\n\nSettings.\n\n<!-- bench_table:begin (generated) -->\n"
    tail = "<!-- bench_table:end -->\n\nNotes kept.\n"
    doc.write_text(head + "old numbers\n" + tail)
    r = _run("scripts/bench_table.py", "--dir", str(bench), "--doc", str(doc))
    assert r.returncode == 0, r.stderr
    text = doc.read_text()
    # The block is replaced, the text around it kept, and again the same on a rerun.
    assert text.startswith(head) and text.endswith(tail) and "old numbers" not in text
    assert "Simulation (`scripts/bench_sim.py`, star, 3 probes):" in text
    assert "| `probe validate` over the bare pybullet cycle | 0.4 | >= 0.25 |" in text
    assert _run("scripts/bench_table.py", "--dir", str(bench), "--doc", str(doc)).returncode == 0
    assert doc.read_text() == text
    # --stdout writes no page; a missing main file or marker leaves the page as it was.
    r = _run("scripts/bench_table.py", "--dir", str(bench), "--doc", str(doc), "--stdout")
    assert r.returncode == 0 and "| 0.4 | >= 0.25 |" in r.stdout and doc.read_text() == text
    (bench / "sim.json").unlink()
    r = _run("scripts/bench_table.py", "--dir", str(bench), "--doc", str(doc))
    assert r.returncode == 2 and "sim.json" in r.stderr and r.stderr.count("\n") == 1
    assert doc.read_text() == text
    (bench / "sim.json").write_text(json.dumps(sim))
    doc.write_text("# no markers\n")
    r = _run("scripts/bench_table.py", "--dir", str(bench), "--doc", str(doc))
    assert r.returncode == 2 and "bench_table:begin" in r.stderr and r.stderr.count("\n") == 1
    assert doc.read_text() == "# no markers\n"


def test_bench_table_page_has_its_markers():
    # The repository's page holds exactly one block for the script to rewrite.
    text = (ROOT / "docs" / "benchmarks.md").read_text()
    assert text.count("<!-- bench_table:begin") == 1 and text.count("<!-- bench_table:end -->") == 1
    assert text.index("<!-- bench_table:begin") < text.index("<!-- bench_table:end -->")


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
    table = _run("scripts/bench_table.py", "--dir", str(tmp_path), "--stdout")
    assert table.returncode == 0 and "| mesh:l-bracket |" in table.stdout
    bad = _run("scripts/plan_meshes.py", "--only", "nosuch", "--out", str(out))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "nosuch" in bad.stderr
    # The check can fail: probes slid 5 mm across their beams leave their facets or miss.
    import dataclasses
    import importlib.util

    import numpy as np

    from planner.spatial.mesh import Mesh
    from planner.spatial.strategy import plan_mesh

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
