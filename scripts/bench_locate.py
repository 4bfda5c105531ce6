"""``probe locate`` throughput through the command line, CSV in and out, beside the
time pybullet takes to simulate the same reading sets.

For each kind of local plan (a planar part with lines, one with arcs, a conveyor layout
and a mesh), readings at poses uniform in the sigma-ball with uniform eps noise are
written to a CSV (exact model readings: what they are does not change the cost), and
``python -m probe_cli locate PLAN READINGS.csv --out OUT.csv`` is run at two sizes. The
rate is reported three ways: reading sets over the whole command's wall time and over
its CPU time (user + system of the child: one core), both at the large size, start-up
included; and over the difference of the two sizes' CPU times (start-up excluded).
Beside it, the simulation of the same plan's trials in pybullet (``sim`` runners:
pose, beams cast in one ray batch, estimate), as reading sets per second.

Goal (issue 21): at least 20,000 reading sets a second on one core, through the CLI,
for local plans. Writes ``runs/bench/locate.json``.

Usage: python scripts/bench_locate.py [--rows 200000] [--small 20000] [--sim-trials 2000]
       [--spatial-rows 20000]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_json  # noqa: E402

from planner import Mesh, Part, plan, plan_conveyor, plan_mesh  # noqa: E402
from planner.kinds import kind_of  # noqa: E402
from sim.campaigns.executors import trial_rngs  # noqa: E402
from sim.physics.beams import NoiseModel  # noqa: E402
from sim.worlds import world_for  # noqa: E402

GOAL = 20_000
ROOT = Path(__file__).resolve().parent.parent


def rounded_rectangle(w=40.0, h=24.0, r=6.0, sag=1e-7) -> Part:
    """A 40 x 24 rectangle with corners rounded to radius 6: four lines, four arcs."""
    hw, hh = w / 2, h / 2
    pts = []
    corners = [(hw - r, -hh + r, -0.5), (hw - r, hh - r, 0.0), (-hw + r, hh - r, 0.5),
               (-hw + r, -hh + r, 1.0)]  # fmt: skip
    for cx, cy, a0 in corners:
        n = max(4, math.ceil(0.5 * math.pi / (2 * math.acos(1 - sag / r))))
        t = math.pi * (a0 + 0.5 * np.arange(n + 1) / n)
        pts.append(np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)]))
    return Part(np.vstack(pts), name="rounded-rectangle", curves=1e-6)


def plans() -> dict:
    """One local plan of each kind (the conveyor's with a belt speed and scan rate, so
    that pybullet can scan it)."""
    return {
        "l-bracket (lines)": plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025),
        "rounded rectangle (arcs)": plan(rounded_rectangle(), sigma=0.3, eps=0.025, tolerance=1e-6),
        "conveyor rectangle 30 deg": plan_conveyor(
            Part.builtin("rectangle"), 30.0, sigma=0.3, speed=200.0, scan_rate=1000.0
        ),
        "mesh l-bracket": plan_mesh(Mesh.builtin("l-bracket"), sigma=0.5, eps=0.025, method="bg"),
    }


def readings_csv(s, rows: int, path: Path, seed: int = 0) -> None:
    """Noisy exact readings of ``rows`` poses uniform in the sigma-ball, as the CSV."""
    space = kind_of(s).pose
    rng = np.random.default_rng(seed)
    poses = sample_poses(rng, rows, s, space)
    R = kind_of(s).reading_model(s).readings(poses)
    R = R + rng.uniform(-s.eps, s.eps, R.shape)
    cols = [list(map(repr, c.tolist())) for c in R.T]
    head = ",".join(f"r{i}" for i in range(R.shape[1]))
    path.write_text(head + "\n" + "\n".join(map(",".join, zip(*cols, strict=True))) + "\n")


def sample_poses(rng, rows, s, space) -> np.ndarray:
    # Uniform in the weighted ball of radius sigma (2-norm plans: every plan here).
    d = space.dim
    u = rng.normal(size=(rows, d))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = u * (s.sigma * rng.random(rows) ** (1.0 / d))[:, None]
    return w / space.scale(s.part.radius)


def run_cli(plan_path: Path, csv: Path, out: Path) -> tuple[float, float, int]:
    """(wall s, child CPU s, exit code) of one ``probe locate`` run."""
    before = os.times()
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "probe_cli", "locate", str(plan_path), str(csv), "--out", str(out)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    after = os.times()
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    if proc.returncode not in (0, 1):
        raise SystemExit(f"probe locate failed ({proc.returncode}): {proc.stderr.strip()}")
    return wall, cpu, proc.returncode


def sim_rate(s, trials: int) -> float:
    """Reading sets a second of the plan's pybullet trials (pose, ray batch, estimate)."""
    world = world_for(s)
    if world.runner is not None:  # a conveyor layout: its own world and scans
        from sim.physics.conveyor import ConveyorWorld

        w = ConveyorWorld(s)
        runner = w.runner(w.noise())
    else:
        from sim.campaigns.trial import TrialRunner

        runner = TrialRunner(s, NoiseModel(s.eps))
    try:
        rngs = trial_rngs(0, range(trials))
        t0 = time.perf_counter()
        runner.run_block(list(range(trials)), rngs)
        return trials / (time.perf_counter() - t0)
    finally:
        runner.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=200_000)
    ap.add_argument("--small", type=int, default=20_000)
    ap.add_argument("--spatial-rows", type=int, default=20_000)
    ap.add_argument("--sim-trials", type=int, default=2000)
    ap.add_argument("--out", default=str(ROOT / "runs" / "bench" / "locate.json"))
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for i, (name, s) in enumerate(plans().items()):
            spatial = kind_of(s).pose.dim > 3
            big = args.spatial_rows if spatial else args.rows
            small = max(1, min(args.small, big // 10))
            plan_path = tmp / f"plan{i}.json"
            s.save(plan_path)
            times = {}
            for rows in (small, big):
                csv = tmp / f"r{i}_{rows}.csv"
                readings_csv(s, rows, csv, seed=i)
                times[rows] = run_cli(plan_path, csv, tmp / f"out{i}_{rows}.csv")
            wall, cpu, code = times[big]
            marginal = (big - small) / max(times[big][1] - times[small][1], 1e-9)
            row = {
                "plan": name,
                "probes": len(s.probes),
                "rows": big,
                "wall_s": wall,
                "cpu_s": cpu,
                "sets_per_s_wall": big / wall,
                "sets_per_s_cpu": big / cpu,
                "sets_per_s_marginal": marginal,
                "sim_sets_per_s": sim_rate(s, args.sim_trials),
                "exit": code,
            }
            row["goal_met"] = row["sets_per_s_cpu"] >= GOAL
            row["locate_over_sim"] = row["sets_per_s_cpu"] / row["sim_sets_per_s"]
            results.append(row)
            rate, sim = row["sets_per_s_cpu"], row["sim_sets_per_s"]
            print(f"{name}: {rate:,.0f} reading sets/s (CPU), pybullet trials {sim:,.0f}/s")
    print_table(
        results,
        ["plan", "probes", "rows", "wall_s", "cpu_s", "sets_per_s_wall", "sets_per_s_cpu",
         "sets_per_s_marginal", "sim_sets_per_s", "locate_over_sim", "goal_met"],
    )  # fmt: skip
    write_json(args.out, {"goal_sets_per_s": GOAL, "results": results})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
