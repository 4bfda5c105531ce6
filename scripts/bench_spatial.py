"""Spatial planning speed (issue 13): meshes of 10^2 .. 10^5 faces, stage by stage.

For each mesh: load, facets, candidates (facet and curved-patch probes), the pool (above
20,000 candidates: the extreme lever arms per beam class, planner.spatial.pool), the
hull (Gamma of all candidates), the cover and the certificate, timed separately (wall
seconds), with the process CPU time of load and plan (the honest number on a shared
machine), the count, Gamma and the certified bound. Goals (issue 13): 10^4 facets in
< 10 s, 10^5 in < 2 min, printed beside the total of every part of 10^4 facets or more.

The issue's three speed parts are ``pins-45x45`` (a pin-fin heat sink,
:func:`planner.spatial.shapes.pin_plate`: 2025 square pins, 10,131 planar facets),
``pins-142x142`` (20,164 pins, 100,826 facets, 484,000 triangles) and the differential's
ring gear (57,640 triangles): ``--only pins-45x45,pins-142x142,diff_ring``.

``--cut-hull`` computes Gamma_all by cutting planes for every 6-D problem above 64
candidates (what planner.cover does only above LARGE_ABOVE = 4000): a full 6-D hull of
a few hundred curved-surface candidates can take a minute, the cutting planes a second.

Each row shows the plan's proven lower bound on the count and the gap count - bound.

The pybullet_data meshes are read from the installed package (slivers kept; microtaur
meshes are in metres and are converted to mm). Writes ``runs/bench/spatial.json``.
Validation (issue 25): ``probe validate PART.stl --plan`` on 12-probe greedy plans of the
microtaur plate (15,108 triangles) and the differential carrier (2,808), timed at two run
lengths and differenced (start-up cancels), beside the bare 6-DOF pybullet cycle on the
same mesh and beams (reset the pose + cast the plan's rays), measured in the same run, by
wall time and by CPU time (the command's children's CPU; the cycle's own process CPU).
Goal: validate at >= 0.3 of the bare cycle. ``--validate-only`` times that part alone,
``--validate-trials 0`` skips it.

Usage: python scripts/bench_spatial.py [--method auto] [--quick] [--cut-hull] [--only A,B]
       [--validate-trials 2000] [--validate-only]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pybullet_data  # noqa: E402
from _common import print_table, write_json  # noqa: E402

from planner.errors import PlanError  # noqa: E402
from planner.spatial.mesh import Mesh  # noqa: E402
from planner.spatial.shapes import pin_plate  # noqa: E402
from planner.spatial.strategy import plan_mesh  # noqa: E402

MESHES = [
    ("builtin", "block-pocket", None),
    ("builtin", "stepped-shaft", None),
    ("file", "differential/diff_motor_cover.stl", "mm"),
    ("file", "differential/diff_leftshaft.stl", "mm"),
    ("file", "differential/diff_spider_shaft.stl", "mm"),
    ("file", "differential/diff_carrier.stl", "mm"),
    ("file", "differential/diff_stand.stl", "mm"),
    ("file", "quadruped/microtaur/fr12_h101.stl", "m"),
    ("file", "quadruped/microtaur/plate.stl", "m"),
    ("file", "quadruped/microtaur/channel_4inch.stl", "m"),
    ("file", "differential/diff_spider.stl", "mm"),
    ("file", "differential/diff_pinion.stl", "mm"),
    ("file", "differential/diff_ring.stl", "mm"),
    ("pins", "pins-45x45", None),
    ("pins", "pins-142x142", None),
]
# --quick leaves these out (minutes each on a loaded machine).
LARGEST = ("diff_spider", "diff_pinion", "diff_ring", "pins-142x142")


def _cut_hull() -> None:
    """Gamma_all by cutting planes for 6-D problems above 64 candidates (see --cut-hull)."""
    from planner.cover import problem
    from planner.cover.large import LARGE_ABOVE

    def large(self) -> bool:
        return len(self.G) > LARGE_ABOVE or (self.G.shape[1] >= 6 and len(self.G) > 64)

    problem.CoverProblem.large = property(large)


def _pool_size(strategy) -> int:
    """Candidates the cover chose among (all of them unless the plan notes a pool)."""
    for note in strategy.notes:
        if note.startswith("pool: the cover chose among "):
            return int(note.split()[5])
    return strategy.n_candidates


def _load_average() -> float | None:
    """The 1-minute load average at the end of a row (timings under load say so)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:  # pragma: no cover - not on every platform
        return None


def load(kind: str, name: str, units: str | None) -> Mesh:
    if kind == "builtin":
        return Mesh.builtin(name)
    if kind == "pins":
        nx, ny = (int(v) for v in name.split("-")[1].split("x"))
        return pin_plate(nx, ny)
    mesh = Mesh.from_file(Path(pybullet_data.getDataPath()) / name, units=units, slivers="keep")
    return mesh.converted("mm") if units == "m" else mesh


VALIDATE_PARTS = (
    ("quadruped/microtaur/plate.stl", "m", 0.5e-3, 0.025e-3),
    ("differential/diff_carrier.stl", "mm", 0.5, 0.025),
)
VALIDATE_PROBES = 12
GOAL_VALIDATE = 0.3


def _child_cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _validate_seconds(path: Path, plan_path: Path, n: int, work: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of one fresh ``probe validate PART --plan`` run of n trials."""
    from bench_sim import _cli

    out = work / f"{path.stem}-{n}"
    argv = [*_cli(), "validate", str(path), "--plan", str(plan_path), "--trials", str(n)]
    argv += ["--out", str(out)]
    c0, t0 = _child_cpu(), time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _child_cpu() - c0
    if proc.returncode not in (0, 1, 3):
        raise SystemExit(f"bench_spatial: probe validate failed:\n{proc.stderr}")
    return wall, cpu


def _bare_cycle(s, cycles: int) -> tuple[float, float]:
    """6-DOF pose resets + one ray batch of the plan's beams: cycles per wall and CPU second
    (as bench_sim's spatial cycle, with the CPU time beside it)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from sim.physics.mesh_scene import MeshScene
    from sim.physics.spatial_beams import SpatialBeams

    beams = SpatialBeams.of(s)
    froms = np.ascontiguousarray(beams.starts)
    tos = np.ascontiguousarray(beams.starts + beams.dirs * beams.travel[:, None])
    rng = np.random.default_rng(0)
    pos = s.part.centroid + rng.uniform(-1e-3, 1e-3, (cycles, 3))
    quats = Rotation.from_rotvec(rng.uniform(-1e-4, 1e-4, (cycles, 3))).as_quat()
    with MeshScene(s.part) as scene:
        client, body = scene.client, scene.part_id
        c0, t0 = time.process_time(), time.perf_counter()
        for p, q in zip(pos.tolist(), quats.tolist(), strict=True):
            client.resetBasePositionAndOrientation(body, p, q)
            client.rayTestBatch(froms, tos)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return cycles / wall, cycles / max(cpu, 1e-9)


def validate_rows(trials: int) -> list[dict]:
    """``probe validate`` trials/s beside the bare 6-DOF cycle, wall and CPU, per part."""
    import tempfile

    rows = []
    work = Path(tempfile.mkdtemp(prefix="bench_spatial-"))
    for name, units, sigma, eps in VALIDATE_PARTS:
        path = Path(pybullet_data.getDataPath()) / name
        mesh = Mesh.from_file(path, units=units, slivers="keep")
        s = plan_mesh(mesh, sigma, eps, max_probes=VALIDATE_PROBES, method="greedy")
        plan_path = work / f"{path.stem}-plan.json"
        s.save(plan_path)

        short = max(1, trials // 10)
        (w0, c0), (w1, c1) = (_validate_seconds(path, plan_path, n, work) for n in (short, trials))
        bare, bare_cpu = _bare_cycle(s, 20_000)
        wall = (trials - short) / max(w1 - w0, 1e-9)
        cpu = (trials - short) / max(c1 - c0, 1e-9)
        rows.append(
            {
                "part": path.stem,
                "triangles": mesh.n_faces,
                "probes": s.count,
                "trials": f"{short}/{trials}",
                "validate_per_s": wall,
                "bare_per_s": bare,
                "ratio": wall / bare,
                "validate_per_cpu_s": cpu,
                "bare_per_cpu_s": bare_cpu,
                "cpu_ratio": cpu / bare_cpu,
                "goal": GOAL_VALIDATE,
                "load": _load_average(),
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="auto", help="the cover (default: what probe plan runs)")
    ap.add_argument("--sigma", type=float, default=0.5)
    ap.add_argument("--eps", type=float, default=0.025)
    ap.add_argument("--quick", action="store_true", help="skip the largest meshes")
    ap.add_argument("--cut-hull", action="store_true", help="6-D Gamma_all by cutting planes")
    ap.add_argument("--only", default="", help="comma-separated mesh names (default: all)")
    ap.add_argument("--validate-trials", type=int, default=2000, help="0 skips validation")
    ap.add_argument("--validate-only", action="store_true", help="time validation alone")
    args = ap.parse_args()
    validation = validate_rows(args.validate_trials) if args.validate_trials else []
    if validation:
        print("probe validate beside the bare 6-DOF pybullet cycle (one worker, same run):")
        print_table(validation, list(validation[0]))
    if args.validate_only:
        old = json.loads(OUT.read_text()) if OUT.exists() else {}
        write_json(OUT, {**old, "validate": validation})
        return
    if args.cut_hull:
        _cut_hull()
    only = {v.strip() for v in args.only.split(",") if v.strip()}
    rows = []
    for kind, name, units in MESHES:
        stem = Path(name).stem
        if (only and stem not in only) or (args.quick and not only and stem in LARGEST):
            continue
        cpu = time.process_time()
        t0 = time.perf_counter()
        mesh = load(kind, name, units)
        t_load = time.perf_counter() - t0
        t0 = time.perf_counter()
        n_facets = len(mesh.facets)
        t_facets = time.perf_counter() - t0
        row = {"mesh": stem, "faces": mesh.n_faces, "facets": n_facets, "t_load": t_load}
        try:
            s = plan_mesh(mesh, args.sigma, args.eps, method=args.method)
        except PlanError as exc:
            rows.append({**row, "note": str(exc)[:60]})
            continue
        row.update(
            candidates=s.n_candidates,
            count=s.count,
            # The proven lower bound on the count and the gap to it (issue 25: above the
            # trivial 6 where the lazy MILP gets that far within auto's node budget).
            lower_bound=s.lower_bound,
            gap=None if s.lower_bound is None else s.count - s.lower_bound,
            gamma=s.gamma,
            gamma_all=s.gamma_all,
            certified=s.gamma_certified,
            t_facets=t_facets,
            **{f"t_{k}": v for k, v in s.timings.items()},
            total=t_load + t_facets + s.elapsed_s,
            cpu=time.process_time() - cpu,
            patch_probes=int((s.candidates.patches >= 0).sum()),
            pool=_pool_size(s),
            load=_load_average(),
        )
        if n_facets >= 10_000:
            # The goals by the nearer decade (log scale): 10 s at 10^4, 120 at 10^5.
            row["goal_s"] = 10 if n_facets < 10**4.5 else 120
        rows.append(row)
    cols = [
        "mesh",
        "faces",
        "facets",
        "candidates",
        "patch_probes",
        "pool",
        "count",
        "lower_bound",
        "gap",
        "gamma",
        "gamma_all",
        "certified",
        "t_load",
        "t_facets",
        "t_candidates",
        "t_pool",
        "t_hull",
        "t_cover",
        "t_certificate",
        "total",
        "goal_s",
        "cpu",
        "load",
        "note",
    ]
    print_table(rows, cols)
    for r in rows:
        if "goal_s" not in r:
            continue
        stages = ", ".join(
            f"{k} {r[f't_{k}']:.1f}"
            for k in ("load", "facets", "candidates", "pool", "hull", "cover", "certificate")
        )
        print(
            f"{r['mesh']}: {r['facets']} facets planned in {r['total']:.1f} s wall "
            f"(goal < {r['goal_s']} s), {r['cpu']:.1f} s CPU; {stages} s; load average "
            f"{r['load']}"
        )
    payload = {"rows": _merged(rows, only), "args": vars(args)}
    write_json(OUT, {**payload, "validate": validation} if validation else payload)


OUT = Path("runs/bench/spatial.json")


def _merged(rows: list[dict], only: set[str]) -> list[dict]:
    """With ``--only``, the file's other rows are kept (in the order of MESHES)."""
    if not only or not OUT.exists():
        return rows
    old = {r.get("mesh"): r for r in json.loads(OUT.read_text()).get("rows", [])}
    old.update({r["mesh"]: r for r in rows})
    order = [Path(name).stem for _, name, _ in MESHES]
    return sorted(old.values(), key=lambda r: order.index(r["mesh"]) if r["mesh"] in order else 99)


if __name__ == "__main__":
    main()
