"""Reproduce the thesis's figures 2, 4 and 6, and draw S and its dual for a strategy.

Usage: python scripts/figures.py [--out DIR] [--part PART | --plan plan.json]
Writes fig2_candidates.png, fig4_edge_regions.png, fig6_translation_regions.png and
S_and_dual.png (for the given plan, or a plan of PART, default the triangle).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planner.errors import PartError, PlanError
from planner.part import Part
from planner.plot_polytope import plot_polytope
from planner.plot_regions import plot_edge_regions, plot_translation_regions
from planner.plotting import plot_candidates
from planner.probes import candidates
from planner.strategy import Strategy, plan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/figures")
    ap.add_argument("--part", default="triangle")
    ap.add_argument("--plan", help="a probe-plan/1 file for the S and dual figure")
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
        s = (
            Strategy.load(args.plan)
            if args.plan
            else plan(Part.resolve(args.part), args.sigma, args.eps)
        )
        plot_polytope(s, out / "S_and_dual.png")
    except (PartError, PlanError, ValueError, OSError) as exc:
        print(f"figures: error: {exc}", file=sys.stderr)
        return 2
    print(f"figures written to {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
