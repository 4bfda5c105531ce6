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
4. The 6-D cover (issue 13) on pybullet_data meshes of 10^3 .. 6 x 10^4 faces at sigma
   0.5 mm, eps 0.025 mm, tolerance 0.1: Gamma_all (cutting planes) and the ``auto``
   cover timed apart from the candidates (built first, not timed here; see
   scripts/bench_spatial.py), each in wall and process CPU seconds (CPU is the honest
   number on a shared machine), with the hulls the cover computed. Goal: the cover in a
   few seconds, so that the whole plan of 10^4 facets fits in 10 s. ``--spatial`` runs
   only this stage; ``--quick`` leaves out the ring gear (57,640 faces).
5. With ``--scaling`` (instead of 1-4): auto's time vs candidates over 10^3 ..
   --max-candidates (log-log slope) and the peak memory at the largest size (traced
   allocations and the process's peak RSS). Takes minutes; written to
   ``runs/bench/planner_scaling.json``.

Writes ``runs/bench/planner.json``. Usage:
python scripts/bench_planner.py [--edges 100000] [--quick] [--spatial]
[--scaling [--max-candidates N]]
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
from planner.planar.part import Part  # noqa: E402
from planner.planar.probes import candidates  # noqa: E402
from planner.spatial.mesh import Mesh  # noqa: E402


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
        "sigma": sigma,
        "eps": eps,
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
                # The settings, for the table: not the CLI's defaults (0.5 mm, 0.025 mm),
                # at which random:400:2:star leaves too few probeable edges.
                "sigma": sigma,
                "eps": sigma / 20,
                "candidates": s.n_candidates,
                "count": s.count,
                "lower_bound": s.lower_bound,
                "t_plan": t,
            }
        )
        print(f"  plan {name}: {s.count} probes (bound {s.lower_bound}) in {t:.3g} s")
    return rows


#: pybullet_data meshes for the 6-D cover stage: (path, units), smallest first.
SPATIAL = [
    ("quadruped/microtaur/fr12_h101.stl", "m"),
    ("differential/diff_carrier.stl", "mm"),
    ("differential/diff_pinion.stl", "mm"),
    ("quadruped/microtaur/plate.stl", "m"),
    ("differential/diff_ring.stl", "mm"),
]


def _cpu_and_wall(fn, *args):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn(*args)
    return out, time.process_time() - c0, time.perf_counter() - t0


def _spatial_row(name: str, units: str) -> dict:
    import pybullet_data

    from planner.spatial.probes import spatial_candidates

    mesh = Mesh.from_file(Path(pybullet_data.getDataPath()) / name, units=units, slivers="keep")
    mesh = mesh.converted("mm") if units == "m" else mesh
    cands, c_cpu, _ = _cpu_and_wall(spatial_candidates, mesh, 0.5, "2")
    problem = CoverProblem(cands.gradients, 0.025)
    hulls = [0]
    original = CoverProblem.violations

    def counted(self, *a, **kw):
        hulls[0] += 1
        return original(self, *a, **kw)

    CoverProblem.violations = counted  # counts every hull the cover computes
    try:
        g_all, g_cpu, g_wall = _cpu_and_wall(lambda: problem.gamma_all)
        r, r_cpu, r_wall = _cpu_and_wall(solve, problem, g_all * 1.1, "auto")
    finally:
        CoverProblem.violations = original
    row = {
        "part": Path(name).stem,
        "faces": len(mesh.faces),
        "candidates": len(cands),
        "candidates_cpu_s": c_cpu,
        "gamma_all_cpu_s": g_cpu,
        "gamma_all_wall_s": g_wall,
        "cover_cpu_s": r_cpu,
        "cover_wall_s": r_wall,
        "hulls": hulls[0],
        "count": r.count,
        "lower_bound": r.lower_bound,
        "gamma_over_all": r.gamma / g_all,
        "method": r.method,
    }
    print(
        f"  6-D {row['part']}: {len(cands)} candidates, Gamma_all {g_cpu:.3g} s CPU, "
        f"cover {r_cpu:.3g} s CPU ({r_wall:.3g} s wall, {hulls[0]} hulls), {r.count} probes",
        flush=True,
    )
    return row


def spatial_cover(quick: bool) -> list[dict]:
    """Gamma_all and the auto cover in 6-D on pybullet_data meshes (see the docstring)."""
    return [_spatial_row(name, units) for name, units in (SPATIAL[:-1] if quick else SPATIAL)]


#: Random outlines timed at each size of the scaling fit (their median is fitted): one
#: outline's cover can take several times another's of the same size.
SCALING_OUTLINES = 3


def scaling(max_candidates: int) -> dict:
    """auto's time vs candidates (random star outlines), slope, and peak memory.

    At each size, :data:`SCALING_OUTLINES` outlines (seeds 1, 2, ...) are planned and the
    median of their times is fitted."""
    sizes, times, cpu = [], [], []
    n = 500
    while 2 * n <= max_candidates:
        runs = []
        for seed in range(1, SCALING_OUTLINES + 1):
            part = Part.builtin(f"random:{n}:{seed}:star")
            sigma, eps = scales(part)
            G = candidates(part, sigma).gradients
            problem = CoverProblem(G, eps)
            c0, t0 = time.process_time(), time.perf_counter()
            solve(problem, problem.gamma_all * 1.1, "auto")
            runs.append((len(G), time.perf_counter() - t0, time.process_time() - c0))
        m, t, c = (float(np.median([r[i] for r in runs])) for i in range(3))
        sizes.append(int(m))
        times.append(t)
        cpu.append(c)
        print(
            f"  scaling: {sizes[-1]} candidates (median of {len(runs)} outlines) in "
            f"{t:.3g} s ({c:.3g} s CPU)",
            flush=True,
        )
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
    fit = len(sizes) >= 2
    exponent = float(np.polyfit(np.log(sizes), np.log(times), 1)[0]) if fit else None
    # CPU seconds include BLAS threads; on a shared machine they move less than wall.
    cpu_exponent = float(np.polyfit(np.log(sizes), np.log(cpu), 1)[0]) if fit else None
    return {
        "candidates": sizes,
        "seconds": times,
        "cpu_seconds": cpu,
        "exponent": exponent,
        "cpu_exponent": cpu_exponent,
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
    ap.add_argument("--spatial", action="store_true", help="only the 6-D cover stage")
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
        print(
            f"slope {scale['exponent']:.3g} (CPU {scale['cpu_exponent']:.3g}), "
            f"peak traced {scale['peak_mib']:.4g} MiB"
        )
        return 0
    spatial_columns = [
        "part",
        "faces",
        "candidates",
        "gamma_all_cpu_s",
        "cover_cpu_s",
        "cover_wall_s",
        "hulls",
        "count",
    ]
    if args.spatial:
        spatial = spatial_cover(args.quick)
        write_json(Path(args.out).with_name("planner_spatial.json"), {"spatial_cover": spatial})
        print_table(spatial, spatial_columns)
        return 0
    hull_rows = [auto_vs_hull(kind, args.edges, args.repeat) for kind in ("random", "gear", "wavy")]
    ex = exact_case(args.exact_limit)
    plans = default_plans()
    spatial = spatial_cover(args.quick)
    print_table(
        hull_rows,
        ["part", "candidates", "t_hull", "t_auto", "ratio", "count", "t_plan", "plan_ratio"],
    )
    print()
    print_table(spatial, spatial_columns)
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
        *(
            (
                f"6-D cover CPU s, {r['part']} ({r['faces']} faces)",
                r["cover_cpu_s"] + r["gamma_all_cpu_s"],
                "<= 5 s",
                r["cover_cpu_s"] + r["gamma_all_cpu_s"] <= 5.0,
            )
            for r in spatial
        ),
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
            "spatial_cover": spatial,
            "goals": rows,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
