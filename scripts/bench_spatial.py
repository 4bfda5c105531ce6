"""Spatial planning speed (issue 13): meshes of 10^2 .. 10^5 faces, stage by stage.

For each mesh: facets, candidates (facet and curved-patch probes), the hull (Gamma of
all candidates), the cover and the certificate, timed separately (wall seconds), with
the process CPU time of the whole plan (the honest number on a shared machine), the
count, Gamma and the certified bound. Goals: 10^4 facets in < 10 s, 10^5 in < 2 min.

``--cut-hull`` computes Gamma_all by cutting planes for every 6-D problem above 64
candidates (what planner.cover does only above LARGE_ABOVE = 4000): a full 6-D hull of
a few hundred curved-surface candidates can take a minute, the cutting planes a second.

The pybullet_data meshes are read from the installed package (slivers kept; microtaur
meshes are in metres and are converted to mm). Writes ``runs/bench/spatial.json``.
Usage: python scripts/bench_spatial.py [--method greedy] [--quick] [--cut-hull]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pybullet_data  # noqa: E402
from _common import print_table, write_json  # noqa: E402

from planner.errors import PlanError  # noqa: E402
from planner.mesh import Mesh  # noqa: E402
from planner.spatial_plan import plan_mesh  # noqa: E402

MESHES = [
    ("builtin", "block-pocket", None),
    ("builtin", "stepped-shaft", None),
    ("file", "differential/diff_motor_cover.stl", "mm"),
    ("file", "differential/diff_leftshaft.stl", "mm"),
    ("file", "differential/diff_spider_shaft.stl", "mm"),
    ("file", "differential/diff_carrier.stl", "mm"),
    ("file", "differential/diff_stand.stl", "mm"),
    ("file", "quadruped/microtaur/fr12_h101.stl", "m"),
    ("file", "quadruped/microtaur/channel_4inch.stl", "m"),
    ("file", "differential/diff_spider.stl", "mm"),
    ("file", "differential/diff_pinion.stl", "mm"),
    ("file", "differential/diff_ring.stl", "mm"),
]


def _cut_hull() -> None:
    """Gamma_all by cutting planes for 6-D problems above 64 candidates (see --cut-hull)."""
    from planner.cover import problem
    from planner.cover.large import LARGE_ABOVE

    def large(self) -> bool:
        return len(self.G) > LARGE_ABOVE or (self.G.shape[1] >= 6 and len(self.G) > 64)

    problem.CoverProblem.large = property(large)


def load(kind: str, name: str, units: str | None) -> Mesh:
    if kind == "builtin":
        return Mesh.builtin(name)
    mesh = Mesh.from_file(Path(pybullet_data.getDataPath()) / name, units=units, slivers="keep")
    return mesh.converted("mm") if units == "m" else mesh


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="greedy")
    ap.add_argument("--sigma", type=float, default=0.5)
    ap.add_argument("--eps", type=float, default=0.025)
    ap.add_argument("--quick", action="store_true", help="skip the largest meshes")
    ap.add_argument("--cut-hull", action="store_true", help="6-D Gamma_all by cutting planes")
    args = ap.parse_args()
    if args.cut_hull:
        _cut_hull()
    rows = []
    for kind, name, units in MESHES[:-3] if args.quick else MESHES:
        mesh = load(kind, name, units)
        t0 = time.perf_counter()
        n_facets = len(mesh.facets)
        t_facets = time.perf_counter() - t0
        row = {"mesh": Path(name).stem, "faces": mesh.n_faces, "facets": n_facets}
        cpu = time.process_time()
        try:
            s = plan_mesh(mesh, args.sigma, args.eps, method=args.method)
        except PlanError as exc:
            rows.append({**row, "note": str(exc)[:60]})
            continue
        row.update(
            candidates=s.n_candidates,
            count=s.count,
            gamma=s.gamma,
            gamma_all=s.gamma_all,
            certified=s.gamma_certified,
            t_facets=t_facets,
            **{f"t_{k}": v for k, v in s.timings.items()},
            total=t_facets + s.elapsed_s,
            cpu=time.process_time() - cpu,
            patch_probes=int((s.candidates.patches >= 0).sum()),
        )
        rows.append(row)
    cols = [
        "mesh",
        "faces",
        "facets",
        "candidates",
        "patch_probes",
        "count",
        "gamma",
        "gamma_all",
        "certified",
        "t_facets",
        "t_candidates",
        "t_hull",
        "t_cover",
        "t_certificate",
        "total",
        "cpu",
        "note",
    ]
    print_table(rows, cols)
    big = [r for r in rows if r["facets"] >= 10_000 and "total" in r]
    for r in big:
        goal = 10 if r["facets"] < 100_000 else 120
        print(
            f"{r['mesh']}: {r['facets']} facets planned in {r['total']:.1f} s wall, "
            f"{r['cpu']:.1f} s CPU (goal < {goal} s)"
        )
    write_json("runs/bench/spatial.json", {"rows": rows, "args": vars(args)})


if __name__ == "__main__":
    main()
