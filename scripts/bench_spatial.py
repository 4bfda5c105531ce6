"""Spatial planning speed (issue 13): meshes of 10^2 .. 10^4+ facets, stage by stage.

For each mesh: facets, candidates, the hull (Gamma of all candidates, lazily from a few
of them: planner.spatial_hull), the cover and the certificate, timed separately, with
the count, Gamma and the certified bound. Goal: a part of 10^4 facets plans in < 10 s.

The pybullet_data meshes are read from the installed package (slivers kept; microtaur
meshes are in metres and are converted to mm). Writes ``runs/bench/spatial.json``.
Usage: python scripts/bench_spatial.py [--method greedy] [--quick]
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
    ("file", "differential/diff_carrier.stl", "mm"),
    ("file", "differential/diff_stand.stl", "mm"),
    ("file", "quadruped/microtaur/fr12_h101.stl", "m"),
    ("file", "differential/diff_spider.stl", "mm"),
    ("file", "differential/diff_pinion.stl", "mm"),
    ("file", "differential/diff_ring.stl", "mm"),
]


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
    args = ap.parse_args()
    rows = []
    for kind, name, units in MESHES[:-2] if args.quick else MESHES:
        mesh = load(kind, name, units)
        t0 = time.perf_counter()
        n_facets = len(mesh.facets)
        t_facets = time.perf_counter() - t0
        row = {"mesh": Path(name).stem, "faces": mesh.n_faces, "facets": n_facets}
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
        )
        rows.append(row)
    cols = [
        "mesh",
        "faces",
        "facets",
        "candidates",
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
        "note",
    ]
    print_table(rows, cols)
    big = [r for r in rows if r["facets"] >= 10_000 and "total" in r]
    for r in big:
        print(f"{r['mesh']}: {r['facets']} facets planned in {r['total']:.1f} s (goal < 10 s)")
    write_json("runs/bench/spatial.json", {"rows": rows, "args": vars(args)})


if __name__ == "__main__":
    main()
