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
Usage: python scripts/bench_spatial.py [--method auto] [--quick] [--cut-hull] [--only A,B]
"""

from __future__ import annotations

import argparse
import json
import os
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="auto", help="the cover (default: what probe plan runs)")
    ap.add_argument("--sigma", type=float, default=0.5)
    ap.add_argument("--eps", type=float, default=0.025)
    ap.add_argument("--quick", action="store_true", help="skip the largest meshes")
    ap.add_argument("--cut-hull", action="store_true", help="6-D Gamma_all by cutting planes")
    ap.add_argument("--only", default="", help="comma-separated mesh names (default: all)")
    args = ap.parse_args()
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
    write_json(OUT, {"rows": _merged(rows, only), "args": vars(args)})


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
