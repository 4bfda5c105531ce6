"""Planner speed and strength (issue 12): each measured ratio printed beside its goal.

1. ``auto`` (the default ``probe plan`` cover) at --edges edges (default 10^5) against
   one ``scipy.spatial.ConvexHull`` of its candidates' +-gradients, timed side by side
   in the same run (alternating, best of --repeat, so a busy machine slows both alike),
   on random, gear and wavy outlines (wavy: r = 50 + 5 sin 7phi + sin 31phi, generated
   here). Goal: auto / hull <= 1.5. Beside it, the whole ``planner.plan`` call (what
   ``probe plan`` runs minus start-up and printing: candidates, cover, certificate).
2. ``exact`` on random:1500:5 at sigma 0.01, eps 0.0005: never worse than bg, and
   certified (count == proven lower bound) within 30 s. Goal: count / lower bound = 1.
3. The default plan (``planner.plan``, auto) of 200-1000 edge parts: wall time and a
   lower bound on every plan. Goal: <= 2 s, bound present.
4. With ``--scaling`` (instead of 1-3): auto's time vs candidates over 10^3 ..
   --max-candidates (log-log slope) and the peak memory at the largest size (traced
   allocations and the process's peak RSS). Takes minutes; written to
   ``runs/bench/planner_scaling.json``.

Writes ``runs/bench/planner.json``. Usage:
python scripts/bench_planner.py [--edges 100000] [--quick] [--scaling [--max-candidates N]]
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, timed, write_json  # noqa: E402

from planner import plan  # noqa: E402
from planner.cover import CoverProblem, bronnimann_goodrich, exact, solve  # noqa: E402
from planner.part import Part  # noqa: E402
from planner.probes import candidates  # noqa: E402


def wavy(n: int) -> Part:
    """The wavy outline r = 50 + 5 sin 7phi + sin 31phi with n vertices."""
    phi = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    r = 50.0 + 5.0 * np.sin(7 * phi) + np.sin(31 * phi)
    return Part(np.column_stack([r * np.cos(phi), r * np.sin(phi)]), name=f"wavy:{n}")


def outline(kind: str, n: int) -> Part:
    if kind == "wavy":
        return wavy(n)
    return Part.builtin(f"random:{n}:1:star" if kind == "random" else f"gear:{max(3, n // 4)}")


def scales(part: Part) -> tuple[float, float]:
    """sigma and eps that keep most edges probeable at any n (sigma ~ 5% of an edge)."""
    sigma = min(0.5, 0.05 * float(part.edge_lengths.mean()))
    return sigma, sigma / 20


def auto_vs_hull(kind: str, n: int, repeat: int) -> dict:
    part = outline(kind, n)
    sigma, eps = scales(part)
    cands = candidates(part, sigma)
    G = cands.gradients
    t_hull, t_auto = math.inf, math.inf
    for _ in range(repeat):
        _, t = timed(ConvexHull, np.vstack([G, -G]))
        t_hull = min(t_hull, t)
        problem = CoverProblem(G, eps)  # fresh: auto pays for Gamma_all itself
        t0 = time.perf_counter()
        r = solve(problem, problem.gamma_all * 1.1, "auto")
        t_auto = min(t_auto, time.perf_counter() - t0)
    s, t_plan = timed(plan, part, sigma=sigma, eps=eps)
    print(
        f"  {part.name}: {len(G)} candidates, auto {t_auto:.3g} s, hull {t_hull:.3g} s, "
        f"whole plan {t_plan:.3g} s",
        flush=True,
    )
    return {
        "part": part.name,
        "candidates": len(G),
        "t_hull": t_hull,
        "t_auto": t_auto,
        "count": r.count,
        "lower_bound": r.lower_bound,
        "method": r.method,
        "ratio": t_auto / t_hull,
        "t_plan": t_plan,
        "plan_ratio": t_plan / t_hull,
        "plan_count": s.count,
    }


def exact_case(time_limit: float) -> dict:
    part = Part.builtin("random:1500:5")
    problem = CoverProblem(candidates(part, 0.01).gradients, 0.0005)
    target = problem.gamma_all * 1.1
    bg = bronnimann_goodrich(problem, target, 0)
    ex, t = timed(exact, problem, target, time_limit)
    print(f"  exact: {ex.count} (bound {ex.lower_bound}) in {t:.3g} s; bg {bg.count}")
    return {
        "candidates": problem.n_elements,
        "bg": bg.count,
        "exact": ex.count,
        "lower_bound": ex.lower_bound,
        "optimal": ex.optimal,
        "t_exact": t,
    }


def default_plans() -> list[dict]:
    rows = []
    for name, sigma in (
        ("random:200:1", 0.05),
        ("random:400:2:star", 0.05),
        ("random:600:3", 0.05),
        ("random:1000:4", 0.05),
    ):
        s, t = timed(plan, Part.builtin(name), sigma=sigma, eps=sigma / 20)
        rows.append(
            {
                "part": name,
                "candidates": s.n_candidates,
                "count": s.count,
                "lower_bound": s.lower_bound,
                "t_plan": t,
            }
        )
        print(f"  plan {name}: {s.count} probes (bound {s.lower_bound}) in {t:.3g} s")
    return rows


def scaling(max_candidates: int) -> dict:
    """auto's time vs candidates (random star outlines), slope, and peak memory."""
    sizes, times = [], []
    n = 500
    while 2 * n <= max_candidates:
        part = outline("random", n)
        sigma, eps = scales(part)
        G = candidates(part, sigma).gradients
        problem = CoverProblem(G, eps)
        t0 = time.perf_counter()
        solve(problem, problem.gamma_all * 1.1, "auto")
        sizes.append(len(G))
        times.append(time.perf_counter() - t0)
        print(f"  scaling: {len(G)} candidates in {times[-1]:.3g} s", flush=True)
        n = int(n * math.sqrt(10))  # two sizes per decade
    peak = None
    if sizes:
        # Peak traced memory of the cover alone at the largest size, on a fresh problem
        # (the gradients themselves are allocated before tracing starts).
        problem = CoverProblem(G, eps)
        tracemalloc.start()
        solve(problem, problem.gamma_all * 1.1, "auto")
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    exponent = float(np.polyfit(np.log(sizes), np.log(times), 1)[0]) if len(sizes) >= 2 else None
    return {
        "candidates": sizes,
        "seconds": times,
        "exponent": exponent,
        "peak_mib": peak,
        "gradients_mib": sizes[-1] * 3 * 8 / 2**20 if sizes else None,
        "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edges", type=int, default=100_000, help="edges for auto vs hull")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many, side by side")
    ap.add_argument("--exact-limit", type=float, default=30.0)
    ap.add_argument("--quick", action="store_true", help="10^4 edges")
    ap.add_argument("--scaling", action="store_true", help="only the 10^3..10^6 fit (minutes)")
    ap.add_argument("--max-candidates", type=int, default=1_000_000)
    ap.add_argument("--out", default="runs/bench/planner.json")
    args = ap.parse_args(argv)
    if args.quick:
        args.edges = 10_000
    if args.scaling:
        scale = scaling(args.max_candidates)
        write_json(Path(args.out).with_name("planner_scaling.json"), {"scaling": scale})
        print_table(
            [
                {"candidates": c, "seconds": t}
                for c, t in zip(scale["candidates"], scale["seconds"], strict=True)
            ],
            ["candidates", "seconds"],
        )
        print(f"slope {scale['exponent']:.3g}, peak traced {scale['peak_mib']:.4g} MiB")
        return 0
    hull_rows = [auto_vs_hull(kind, args.edges, args.repeat) for kind in ("random", "gear", "wavy")]
    ex = exact_case(args.exact_limit)
    plans = default_plans()
    print_table(
        hull_rows,
        ["part", "candidates", "t_hull", "t_auto", "ratio", "count", "t_plan", "plan_ratio"],
    )
    goals = [
        *(
            (f"auto / hull, {r['part']}", r["ratio"], "<= 1.5", r["ratio"] <= 1.5)
            for r in hull_rows
        ),
        ("exact count / bg count", ex["exact"] / ex["bg"], "<= 1", ex["exact"] <= ex["bg"]),
        (
            "exact count / lower bound",
            ex["exact"] / ex["lower_bound"],
            "= 1 (certified)",
            bool(ex["optimal"]),
        ),
        *(
            (f"plan s, {p['part']}", p["t_plan"], "<= 2 s, bound", p["t_plan"] <= 2.0)
            for p in plans
        ),
        ("plans without a lower bound", sum(p["lower_bound"] is None for p in plans), "0", None),
    ]
    rows = [
        {"measure": m, "value": v, "goal": g, "met": "-" if ok is None else ("yes" if ok else "NO")}
        for m, v, g, ok in goals
    ]
    print()
    print_table(rows, ["measure", "value", "goal", "met"])
    write_json(
        args.out,
        {
            "edges": args.edges,
            "auto_vs_hull": hull_rows,
            "exact": ex,
            "plans": plans,
            "goals": rows,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
