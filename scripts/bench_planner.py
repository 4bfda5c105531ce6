"""Planning time of bg, greedy and exact against one scipy ConvexHull, n = 10^2 .. 10^5.

Each row: a part (random polygon or gear) with n edges, its candidate count, the time
to build candidates, each method's time and count, and one ConvexHull of the +-candidate
gradients timed in the same run. The last lines fit time ~ n^k for bg and check the
targets: at 10^5 edges bg within 3x one hull; bg's count vs exact's where exact finishes.

Usage: python scripts/bench_planner.py [--max-edges 100000] [--exact-limit 60] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, timed, write_json  # noqa: E402

from planner.cover import CoverProblem, bronnimann_goodrich, exact, greedy  # noqa: E402
from planner.part import Part  # noqa: E402
from planner.probes import candidates  # noqa: E402


def part_for(kind: str, n: int) -> Part:
    return Part.builtin(f"random:{n}:1:star" if kind == "random" else f"gear:{n // 4}")


def bench_one(kind: str, n: int, exact_limit: float, exact_max: int) -> dict:
    part = part_for(kind, n)
    mean_edge = float(part.edge_lengths.mean())
    sigma = min(0.5, 0.05 * mean_edge)
    eps = sigma / 20
    cands, t_cand = timed(candidates, part, sigma)
    G = cands.gradients
    _, t_hull = timed(ConvexHull, np.vstack([G, -G]))
    problem = CoverProblem(G, eps)
    _ = problem.gamma_all
    target = problem.gamma_all * 1.1
    bg, t_bg = timed(bronnimann_goodrich, problem, target, 0)
    gr, t_gr = timed(greedy, problem, target)
    row = {
        "part": part.name,
        "edges": part.n_edges,
        "candidates": len(cands),
        "t_candidates": t_cand,
        "t_hull": t_hull,
        "t_bg": t_bg,
        "bg": bg.count,
        "bg_rounds": bg.rounds,
        "t_greedy": t_gr,
        "greedy": gr.count,
        "t_exact": None,
        "exact": None,
        "exact_optimal": None,
        "lower_bound": None,
    }
    if len(cands) <= exact_max:
        inc = min((bg, gr), key=lambda r: r.count)
        inc.directions = gr.directions
        ex, t_ex = timed(exact, problem, target, exact_limit, inc)
        row.update(
            t_exact=t_ex, exact=ex.count, exact_optimal=ex.optimal, lower_bound=ex.lower_bound
        )
    row["bg_over_hull"] = t_bg / t_hull
    print(
        f"  {part.name}: {len(cands)} candidates, bg {t_bg:.3g} s, hull {t_hull:.3g} s", flush=True
    )
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-edges", type=int, default=100_000)
    ap.add_argument("--exact-limit", type=float, default=60.0, help="seconds per exact run")
    ap.add_argument("--exact-max", type=int, default=5000, help="largest candidate count for exact")
    ap.add_argument("--out", default="bench-results/bench_planner.json")
    args = ap.parse_args(argv)
    sizes = [n for n in (100, 1000, 10_000, 100_000) if n <= args.max_edges]
    rows = [
        bench_one(kind, n, args.exact_limit, args.exact_max)
        for kind in ("random", "gear")
        for n in sizes
    ]
    cols = [
        "part",
        "edges",
        "candidates",
        "t_candidates",
        "t_hull",
        "t_bg",
        "bg",
        "t_greedy",
        "greedy",
        "t_exact",
        "exact",
        "exact_optimal",
        "bg_over_hull",
    ]
    print_table(rows, cols)
    fits = {}
    for kind in ("random", "gear"):
        rs = [r for r in rows if r["part"].startswith(kind)]
        if len(rs) >= 2:
            x = np.log([r["candidates"] for r in rs])
            fits[kind] = {
                m: float(np.polyfit(x, np.log([r[f"t_{m}"] for r in rs]), 1)[0])
                for m in ("bg", "greedy", "hull")
            }
    for kind, f in fits.items():
        print(
            f"fitted exponent of time vs candidates ({kind}): "
            + ", ".join(f"{m} {k:.2f}" for m, k in f.items())
        )
    ratios = [r["bg"] / r["exact"] for r in rows if r["exact"] and r["exact_optimal"]]
    largest = [r for r in rows if r["edges"] == max(sizes)]
    summary = {
        "bg_over_hull_at_largest": [r["bg_over_hull"] for r in largest],
        "bg_over_exact_median": float(np.median(ratios)) if ratios else None,
        "bg_over_exact_max": float(max(ratios)) if ratios else None,
    }
    print(f"bg / hull at {max(sizes)} edges: {summary['bg_over_hull_at_largest']} (target <= 3)")
    print(
        f"bg count / exact count: median {summary['bg_over_exact_median']}, "
        f"max {summary['bg_over_exact_max']}"
    )
    write_json(args.out, {"rows": rows, "fits": fits, "summary": summary})
    return 0


if __name__ == "__main__":
    sys.exit(main())
