"""Check two of the thesis's claims on seeded random parts, and print the numbers.

1. Endpoint candidates dominate interior ones (section 4.2): adding interior candidates
   changes neither Gamma_all nor the exact minimum count at the same target.
2. Bronnimann-Goodrich is within O(1) of optimal (section 7): bg's count over the exact
   minimum on >= 50 random parts of 20-200 edges (median and max).

Usage: python scripts/thesis_claims.py [--parts 50] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_json  # noqa: E402

from planner.cover import CoverProblem, bronnimann_goodrich, exact, greedy  # noqa: E402
from planner.planar.part import Part  # noqa: E402
from planner.planar.probes import candidates  # noqa: E402


def run_part(n: int, seed: int, time_limit: float) -> dict:
    part = Part.builtin(f"random:{n}:{seed}")
    ends = candidates(part, 0.5)
    both = candidates(part, 0.5, interior=3)
    pe = CoverProblem(ends.gradients, 0.025)
    pb = CoverProblem(both.gradients, 0.025)
    target = pe.gamma_all * 1.1
    bg = bronnimann_goodrich(pe, target, seed=0)
    gr = greedy(pe, target)
    inc = min((bg, gr), key=lambda r: r.count)
    inc.directions = gr.directions  # greedy's rows seed the MILP and its LP bound
    ex = exact(pe, target, time_limit, incumbent=inc)
    ex_both = exact(pb, target, time_limit / 4)
    return {
        "part": part.name,
        "edges": n,
        "candidates": len(ends),
        "bg": bg.count,
        "greedy": gr.count,
        "exact": ex.count,
        "optimal": ex.optimal,
        "lower_bound": ex.lower_bound,
        "bg_over_exact": bg.count / ex.count,
        "gamma_all_ends": pe.gamma_all,
        "gamma_all_with_interior": pb.gamma_all,
        "exact_with_interior": ex_both.count,
        "interior_optimal": ex_both.optimal,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=int, default=50)
    ap.add_argument("--time-limit", type=float, default=40.0)
    ap.add_argument("--out", default="runs/bench/thesis_claims.json")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(2026)
    sizes = rng.integers(20, 201, args.parts)
    rows = []
    for i, n in enumerate(sizes):
        rows.append(run_part(int(n), i, args.time_limit))
        r = rows[-1]
        print(f"  {r['part']}: bg {r['bg']} greedy {r['greedy']} exact {r['exact']}", flush=True)
        write_json(args.out, {"rows": rows, "summary": None, "complete": False})
    print_table(
        rows,
        [
            "part",
            "candidates",
            "bg",
            "greedy",
            "exact",
            "optimal",
            "bg_over_exact",
            "gamma_all_ends",
            "gamma_all_with_interior",
            "exact_with_interior",
        ],
    )
    ratio = np.array([r["bg_over_exact"] for r in rows if r["optimal"]])
    gr_ratio = np.array([r["greedy"] / r["exact"] for r in rows if r["optimal"]])
    gain = np.array([1 - r["gamma_all_with_interior"] / r["gamma_all_ends"] for r in rows])
    fewer = sum(r["exact_with_interior"] < r["exact"] for r in rows if r["interior_optimal"])
    summary = {
        "parts": len(rows),
        "exact_optimal": int(sum(r["optimal"] for r in rows)),
        "bg_over_exact_median": float(np.median(ratio)),
        "bg_over_exact_max": float(ratio.max()),
        "greedy_over_exact_median": float(np.median(gr_ratio)),
        "greedy_over_exact_max": float(gr_ratio.max()),
        "interior_gamma_all_gain_max": float(gain.max()),
        "parts_where_interior_lowers_exact_count": int(fewer),
    }
    for k, v in summary.items():
        print(f"{k}: {v}")
    write_json(args.out, {"rows": rows, "summary": summary, "complete": True})
    return 0


if __name__ == "__main__":
    sys.exit(main())
