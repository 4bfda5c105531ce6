"""Reproduce the thesis's figures 2, 4 and 6, draw S and its dual, and a spatial plan.

Usage: python scripts/figures.py [--out DIR] [--part PART | --plan plan.json]
                                 [--mesh MESH] [--spatial-png PNG]
Writes fig2_candidates.png, fig4_edge_regions.png, fig6_translation_regions.png and
S_and_dual.png (for the given planar plan, or a plan of PART, default the triangle),
and the README's 3-D picture of a spatial plan (``docs/img/spatial-plan.png``: the
pybullet_data differential carrier at sigma 0.5 mm, eps 0.025 mm, with its beams and
contacts; a spatial ``--plan`` file is drawn instead).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pybullet_data

from planner.errors import PartError, PlanError
from planner.kinds import load_plan
from planner.planar.part import Part
from planner.planar.plot import plot_candidates
from planner.planar.plot_polytope import plot_polytope
from planner.planar.plot_regions import plot_edge_regions, plot_translation_regions
from planner.planar.probes import candidates
from planner.planar.strategy import plan

ROOT = Path(__file__).resolve().parents[1]
CARRIER = Path(pybullet_data.getDataPath()) / "differential" / "diff_carrier.stl"


def spatial_plan_figure(mesh_path: Path, png: Path, sigma: float, eps: float, s=None) -> None:
    """Plan the mesh (millimetres, slivers kept) unless a plan is given, and draw it."""
    from planner.spatial.mesh import Mesh
    from planner.spatial.strategy import plan_mesh

    if s is None:
        s = plan_mesh(Mesh.from_file(mesh_path, slivers="keep"), sigma, eps, method="greedy")
    png.parent.mkdir(parents=True, exist_ok=True)
    s.plot(png)
    print(f"{png}: {s.part.name}, {s.count} probes, Gamma {s.gamma:.4g} {s.part.units}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/figures")
    ap.add_argument("--part", default="triangle")
    ap.add_argument("--plan", help="a plan file: planar for the S and dual figure, or spatial")
    ap.add_argument("--mesh", default=str(CARRIER), help="the mesh of the spatial figure (mm)")
    ap.add_argument("--spatial-png", default=str(ROOT / "docs/img/spatial-plan.png"))
    ap.add_argument("--sigma", type=float, default=0.5)
    ap.add_argument("--eps", type=float, default=0.025)
    args = ap.parse_args(argv)
    try:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        triangle = Part.builtin("triangle")
        cands = candidates(triangle, args.sigma)
        plot_candidates(cands, out / "fig2_candidates.png")
        plot_edge_regions(
            Part.builtin("rectangle"), 0, args.sigma, args.eps, out / "fig4_edge_regions.png"
        )
        # Figure 6: one probe per edge of the triangle (its first end candidate), drop p2.
        first = [next(i for i in range(len(cands)) if cands.edges[i] == e) for e in range(3)]
        plot_translation_regions(
            triangle, cands.probes(first), 1, args.eps, out / "fig6_translation_regions.png"
        )
        s = load_plan(args.plan) if args.plan else None
        spatial = s if getattr(s, "dim", 2) == 3 else None
        if s is None or spatial is not None:
            s = plan(Part.resolve(args.part), args.sigma, args.eps)
        plot_polytope(s, out / "S_and_dual.png")
        spatial_plan_figure(Path(args.mesh), Path(args.spatial_png), args.sigma, args.eps, spatial)
    except (PartError, PlanError, ValueError, OSError) as exc:
        print(f"figures: error: {exc}", file=sys.stderr)
        return 2
    print(f"figures written to {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
