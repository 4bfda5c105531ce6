"""Compare the planner with 3-2-1, D/E/A-optimal, Joshi-Boyd, max-min and random probes.

Runs planner.compare over the built-in parts and seeded random parts of 20-200 edges,
prints each part's markdown table and an aggregate, checks that the planner's fixed-k
Gamma is no worse than the best peer and within 1% of the exact optimum wherever exact
finished, and writes JSON plus a plot per part.

With ``--spatial``: the built-in meshes and two pybullet_data parts (diff_carrier and
the microtaur plate) at sigma 0.5 mm, eps 0.025 mm, k = 6, 8, 10, 12, the same checks,
and the planner's count to the tolerance against the exact cover's.

Usage: python scripts/compare_peers.py [--random 20] [--k 3,4,6,8] [--out DIR] [--spatial]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_json  # noqa: E402

from planner.compare import compare, markdown, plot_comparison  # noqa: E402
from planner.defaults import DEFAULT_TOLERANCE  # noqa: E402
from planner.part import Part  # noqa: E402
from planner.peers import PEERS  # noqa: E402
from planner.probes import candidates  # noqa: E402

BUILTINS = ["triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12"]
PYBULLET = Path(__file__).resolve().parents[1] / ".venv/lib/python3.11/site-packages/pybullet_data"
#: The pybullet_data meshes compared with --spatial: (path, units, slivers).
MESHES = [
    ("differential/diff_carrier.stl", "mm", "keep"),
    ("quadruped/microtaur/plate.stl", "m", "reject"),
]


def spatial_parts(sigma: float):
    """(name, candidates) of the built-in meshes and the pybullet_data ones, in mm."""
    from planner.mesh import Mesh
    from planner.mesh_shapes import names
    from planner.spatial_probes import spatial_candidates

    meshes = [Mesh.builtin(n) for n in names()]
    for path, units, slivers in MESHES:
        mesh = Mesh.from_file(PYBULLET / path, units=units, slivers=slivers)
        meshes.append(mesh.converted("mm") if units != "mm" else mesh)
    for mesh in meshes:
        yield mesh.name, spatial_candidates(mesh, sigma)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=20, help="seeded random parts (20-200 edges)")
    ap.add_argument("--k", default="3,4,6,8")
    ap.add_argument("--sigma", type=float, default=0.3)
    ap.add_argument("--eps", type=float, default=0.025)
    ap.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--out", default="bench-results/compare")
    ap.add_argument("--spatial", action="store_true", help="meshes instead of polygons")
    ap.add_argument("--only", help="with --spatial: the meshes whose name contains this")
    args = ap.parse_args(argv)
    if args.spatial and args.k == "3,4,6,8":
        args.k = "6,8,10,12"
    ks = [int(k) for k in args.k.split(",")]
    rng = np.random.default_rng(7)
    names = BUILTINS + [
        f"random:{int(n)}:{i}" for i, n in enumerate(rng.integers(20, 201, args.random))
    ]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, failures = [], []
    if args.spatial:
        sigma = 0.5 if args.sigma == 0.3 else args.sigma
        parts = (p for p in spatial_parts(sigma) if args.only is None or args.only in p[0])
    else:
        parts = ((name, candidates(Part.builtin(name), args.sigma)) for name in names)
    for name, cands in parts:
        c = compare(
            cands,
            args.eps,
            ks,
            tolerance=args.tolerance,
            exact_limit=args.time_limit,
        )
        results.append(c.to_dict())
        print(markdown(c), "\n", flush=True)
        plot_comparison(c, out / f"{name.replace(':', '-')}.png")
        for k in c.ks:
            best_peer = min(c.gamma[m][k] for m in PEERS if k in c.gamma[m])
            planner = c.gamma["planner"][k]
            if planner > best_peer * (1 + 1e-4):
                failures.append(f"{name} k={k}: planner {planner:.6g} > best peer {best_peer:.6g}")
            if c.exact_finished[k] and planner > c.gamma["exact"][k] * 1.01:
                failures.append(f"{name} k={k}: planner {planner:.6g} > 1.01 x exact")
        write_json(
            out / "compare.json", {"parts": results, "failures": failures, "complete": False}
        )
    # Aggregate: Gamma relative to the exact optimum, by method and k.
    methods = [*PEERS, "planner-bg", "planner"]
    print("| method | " + " | ".join(f"Gamma / exact, k={k} (median, max)" for k in ks) + " |")
    print("|---|" + "---|" * len(ks))
    aggregate = {}
    for m in methods:
        cells = []
        for k in ks:
            r = [
                p["gamma"][m][str(k)] / p["gamma"]["exact"][str(k)]
                for p in results
                if str(k) in p["gamma"][m] and p["exact_finished"].get(str(k))
            ]
            aggregate.setdefault(m, {})[k] = (float(np.median(r)), float(np.max(r))) if r else None
            cells.append(f"{np.median(r):.3f}, {np.max(r):.3f}" if r else "-")
        print(f"| {m} | " + " | ".join(cells) + " |")
    counts = {m: [p["counts"][m] for p in results] for m in results[0]["counts"]}
    print(
        f"\nprobes to reach tolerance {args.tolerance:g}, median over parts: "
        + ", ".join(
            f"{m} {np.median([c for c in v if c is not None]):g}" for m, v in counts.items()
        )
    )
    ratios = [
        p["counts"]["bg"] / p["counts"]["exact"]
        for p in results
        if p["counts"].get("bg") and p["counts"].get("exact")
    ]
    if ratios:
        print(
            f"planner (bg) count / exact count: median {np.median(ratios):.3f}, max "
            f"{np.max(ratios):.3f} over {len(ratios)} parts"
        )
        if np.median(ratios) > 1.25:
            failures.append(f"median count ratio {np.median(ratios):.3f} > 1.25")
    print(f"\n{len(results)} parts; checks failed: {len(failures)}")
    for f in failures:
        print("  " + f)
    write_json(
        out / "compare.json",
        {
            "parts": results,
            "aggregate": {m: {str(k): v for k, v in d.items()} for m, d in aggregate.items()},
            "failures": failures,
            "complete": True,
        },
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
