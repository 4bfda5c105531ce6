"""Beams a global plan needs against a uniform light grid and random layouts that reach
the same proof (planner.identify), per part.

    python scripts/compare_layouts.py [--rotation any|DEG] [--window MM] [--parts ...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from planner import Part
from planner.identify.compare import beams_needed, light_grid, random_layout
from planner.identify.plan import plan_global
from planner.identify.prior import PosePrior, parse_rotation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rotation", default="any")
    ap.add_argument("--window", type=float, default=10.0)
    ap.add_argument("--sigma-local", type=float, default=None, help="mm (default R / 4)")
    ap.add_argument("--parts", nargs="+", default=["l-bracket", "t-slot", "star", "gear:12"])
    ap.add_argument("--random", type=int, default=3, help="random layouts per part")
    ap.add_argument("--most", type=int, default=30)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    print("part        symmetry  planned  grid  random(median)  identifies  plan_s")
    for name in a.parts:
        part = Part.builtin(name)
        prior = PosePrior(parse_rotation(a.rotation), a.window)
        sl = a.sigma_local if a.sigma_local else 0.25 * part.radius
        t = time.perf_counter()
        g = plan_global(part, prior, sigma_local=sl)
        dt = time.perf_counter() - t

        def grid_of(k, part=part):
            return light_grid(part, a.window, k)

        grid = beams_needed(part, prior, g.eps, sl, grid_of, most=a.most)
        rand = [
            beams_needed(part, prior, g.eps, sl,
                         lambda k, part=part: random_layout(part, a.window, k, rng), most=a.most)
            for _ in range(a.random)
        ]  # fmt: skip
        found = [r for r in rand if r is not None]
        med = f"{int(np.median(found))}" if found else f">{a.most}"
        print(f"{name:<11} {g.symmetry:>8}  {g.count:>7}  {grid or '>' + str(a.most):>4}  "
              f"{med:>14}  {str(g.identifies):>10}  {dt:6.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
