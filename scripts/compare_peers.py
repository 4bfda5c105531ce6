"""Compare the planner with 3-2-1, D/E/A-optimal, Joshi-Boyd, max-min and random probes.

Runs planner.peers.compare over the built-in parts and seeded random parts of 20-200 edges,
prints each part's markdown table and an aggregate, checks that the planner's fixed-k
Gamma is no worse than the best peer and within 1% of the exact optimum wherever exact
finished, and writes JSON, a markdown report (``compare.md``) and a plot per part into
``runs/compare/planar``.

With ``--spatial``: the built-in meshes and the pybullet_data parts of issue 13 (the
differential's carrier, shafts, pinion and ring gear; the microtaur brackets, plate and
4-inch channel) at sigma 0.5 mm, eps 0.025 mm, k = 6, 8, 10, 12, the same checks, and
the planner's count to the tolerance against the exact cover's where exact proves its
count; into ``runs/compare/spatial``. Each part's comparison is written as it finishes
(``parts/NAME.json``), so the parts can run in separate processes (``--only``), a killed
run resumes with ``--resume``, and ``--report`` rebuilds the tables from what is there.

Usage: python scripts/compare_peers.py [--random 20] [--k 3,4,6,8] [--out DIR]
       python scripts/compare_peers.py --spatial [--only plate,fr12_h101] [--resume]
       python scripts/compare_peers.py --spatial --report
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pybullet_data

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_json  # noqa: E402

from planner.defaults import DEFAULT_TOLERANCE  # noqa: E402
from planner.peers.compare import compare, markdown, plot_comparison  # noqa: E402
from planner.peers.select import PEERS  # noqa: E402
from planner.planar.part import Part  # noqa: E402
from planner.planar.probes import candidates  # noqa: E402

BUILTINS = ["triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12"]
PYBULLET = Path(pybullet_data.getDataPath())
#: The pybullet_data meshes compared with --spatial, smallest first: (path, units, slivers).
MESHES = [
    ("quadruped/microtaur/fr12_h101.stl", "m", "reject"),
    ("quadruped/microtaur/fr12_h103_lowres.stl", "m", "reject"),
    ("differential/diff_leftshaft.stl", "mm", "reject"),
    ("differential/diff_rightshaft.stl", "mm", "reject"),
    ("differential/diff_carrier.stl", "mm", "keep"),
    ("quadruped/microtaur/channel_4inch.stl", "m", "reject"),
    ("quadruped/microtaur/plate.stl", "m", "reject"),
    ("differential/diff_pinion.stl", "mm", "reject"),
    ("differential/diff_ring.stl", "mm", "reject"),
]
#: Settings a stored part result must share to be reused or reported together.
SETTINGS = ("sigma", "eps", "k", "tolerance", "time_limit")


def _safe(name: str) -> str:
    return name.replace(":", "-").replace("/", "-")


def spatial_meshes(only: list[str] | None, builtins: bool = True):
    """(name, loader) of the built-in meshes and the pybullet_data ones (loaded in mm)."""
    from planner.spatial.mesh import Mesh
    from planner.spatial.shapes import names

    def pybullet(path, units, slivers):
        mesh = Mesh.from_file(PYBULLET / path, units=units, slivers=slivers)
        return mesh.converted("mm") if units != "mm" else mesh

    found = [(n, lambda n=n: Mesh.builtin(n)) for n in (names() if builtins else [])]
    found += [(Path(p).stem, lambda a=(p, u, s): pybullet(*a)) for p, u, s in MESHES]
    return [(n, f) for n, f in found if only is None or any(o in n for o in only)]


def _check(c: dict, failures: list[str]) -> None:
    """The planner's fixed-k Gamma against the best peer and the exact optimum."""
    name = c["part"]
    for k in c["ks"]:
        k = str(k)
        best_peer = min(c["gamma"][m][k] for m in PEERS if c["gamma"][m].get(k) is not None)
        planner = c["gamma"]["planner"][k]
        if planner > best_peer * (1 + 1e-4):
            failures.append(f"{name} k={k}: planner {planner:.6g} > best peer {best_peer:.6g}")
        if c["exact_finished"].get(k) and planner > c["gamma"]["exact"][k] * 1.01:
            failures.append(f"{name} k={k}: planner {planner:.6g} > 1.01 x exact")


def _fmt(v, digits: int = 4) -> str:
    return "-" if v is None else f"{v:.{digits}g}"


def planar_report(results: list[dict], ks: list[int], tolerance: float) -> tuple[str, dict]:
    """The README's planar table: Gamma over the exact optimum, median and max over parts."""
    methods = [*PEERS, "planner-bg", "planner"]
    finished = [sum(bool(p["exact_finished"].get(str(k))) for p in results) for k in ks]
    lines = [
        f"Gamma relative to the exact fixed-k optimum, median and max over {len(results)} "
        f"parts (exact finished on {', '.join(map(str, finished))} for k = "
        f"{', '.join(map(str, ks))}):",
        "",
        "| method | " + " | ".join(f"k = {k}" for k in ks) + " |",
        "|---|" + "---|" * len(ks),
    ]
    aggregate: dict = {}
    for m in methods:
        cells = []
        for k in ks:
            r = [
                p["gamma"][m][str(k)] / p["gamma"]["exact"][str(k)]
                for p in results
                if p["gamma"][m].get(str(k)) is not None and p["exact_finished"].get(str(k))
            ]
            aggregate.setdefault(m, {})[str(k)] = (
                (float(np.median(r)), float(np.max(r))) if r else None
            )
            cells.append(f"{np.median(r):.3g}, {np.max(r):.3g}" if r else "-")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    counts = {m: [p["counts"][m] for p in results] for m in results[0]["counts"]}
    lines += [
        "",
        f"Probes needed to reach tolerance {tolerance:g} (median over parts): "
        + ", ".join(
            f"{m} {np.median([c for c in v if c is not None]):g}"
            for m, v in counts.items()
            if any(c is not None for c in v)
        )
        + ".",
    ]
    return "\n".join(lines), aggregate


def spatial_report(results: list[dict], ks: list[int], tolerance: float) -> tuple[str, dict]:
    """Per mesh: the planner and planner-bg over the best peer at each k, and the counts."""
    lines = [
        "Gamma at equal probe count over the best peer's (3-2-1, D/E/A-optimal, Joshi-Boyd "
        "where it runs, max-min, random; below 1 the planner is better), as `planner` / "
        "`planner-bg`. `planner` (what `probe plan --max-probes k` returns) swaps on Gamma "
        "from the auto cover's k probes and also from the max-min, A- and D-optimal picks, "
        "so it is no worse than those three by construction; `planner-bg` swaps from the bg "
        "cover's k probes only:",
        "",
        "| part | candidates | Gamma_all (mm) | "
        + " | ".join(f"k = {k}: best peer (mm), planner / bg" for k in ks)
        + " |",
        "|---|---|---|" + "---|" * len(ks),
    ]
    aggregate: dict = {"planner": {}, "planner-bg": {}}
    for p in results:
        cells = []
        for k in map(str, ks):
            values = {m: p["gamma"][m].get(k) for m in PEERS if p["gamma"][m].get(k) is not None}
            if not values:
                cells.append("-")
                continue
            peer = min(values, key=values.get)
            q = values[peer]
            pl, bg = p["gamma"]["planner"][k], p["gamma"]["planner-bg"][k]
            for m, v in (("planner", pl), ("planner-bg", bg)):
                aggregate[m].setdefault(k, []).append(v / q)
            cells.append(f"{q:.4g} ({peer}), {pl / q:.3f} / {bg / q:.3f}")
        head = f"| {p['part']} | {p['candidates']} | {p['gamma_all']:.4g} | "
        lines.append(head + " | ".join(cells) + " |")
    lines += [
        "",
        f"Probes to reach Gamma <= (1 + {tolerance:g}) Gamma_all: the cover's (bg, greedy) "
        "against the exact cover's (proven optimal where marked, else the best it found "
        "within its time, with the proven lower bound) and the best peer's:",
        "",
        "| part | bg | greedy | exact | bg / exact | best peer (count) | 3-2-1 | random |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ratios = []
    for p in results:
        cnt = p["counts"]
        proven = p.get("count_optimal", False)
        lower = p.get("count_lower")
        exact = _fmt(cnt.get("exact"))
        exact += " (optimal)" if proven else (f" (>= {lower:g})" if lower else " (unproven)")
        ratio = "-"
        if proven and cnt.get("bg") and cnt.get("exact"):
            ratios.append(cnt["bg"] / cnt["exact"])
            ratio = f"{ratios[-1]:.3g}"
        peers = {m: cnt.get(m) for m in PEERS if cnt.get(m) is not None}
        best = min(peers, key=peers.get) if peers else None
        lines.append(
            f"| {p['part']} | {_fmt(cnt.get('bg'))} | {_fmt(cnt.get('greedy'))} | {exact} | "
            f"{ratio} | {'-' if best is None else f'{best} ({peers[best]})'} | "
            f"{_fmt(cnt.get('3-2-1'))} | {_fmt(cnt.get('random'))} |"
        )
    agg = {
        m: {k: (float(np.median(v)), float(np.max(v))) for k, v in d.items()}
        for m, d in aggregate.items()
    }
    if ratios:
        agg["count_ratio"] = {"median": float(np.median(ratios)), "max": float(np.max(ratios))}
        lines += [
            "",
            f"bg count / exact count where exact proved its count: median "
            f"{np.median(ratios):.3g}, max {np.max(ratios):.3g} over {len(ratios)} parts.",
        ]
    return "\n".join(lines), agg


def _load_parts(parts_dir: Path, settings: dict) -> dict[str, dict]:
    """The stored part results made with these settings, by part name; the exact
    search's time limit may differ (each part's is reported beside it)."""
    found = {}
    for f in sorted(parts_dir.glob("*.json")):
        data = json.loads(f.read_text())
        have = {k: v for k, v in data.get("settings", {}).items() if k != "time_limit"}
        if have == {k: v for k, v in settings.items() if k != "time_limit"}:
            found[data["job"]] = data
    return found


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=20, help="seeded random parts (20-200 edges)")
    ap.add_argument("--k", default=None, help="default 3,4,6,8; 6,8,10,12 with --spatial")
    ap.add_argument("--sigma", type=float, default=None, help="default 0.3; 0.5 with --spatial")
    ap.add_argument("--eps", type=float, default=0.025)
    ap.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--out", default=None, help="default runs/compare/planar or .../spatial")
    ap.add_argument("--spatial", action="store_true", help="meshes instead of polygons")
    ap.add_argument("--only", help="comma-separated: the parts whose name contains one of these")
    ap.add_argument("--no-builtins", action="store_true", help="with --spatial: pybullet only")
    ap.add_argument("--resume", action="store_true", help="skip parts already stored")
    ap.add_argument("--report", action="store_true", help="only rebuild the tables")
    args = ap.parse_args(argv)
    ks = [int(k) for k in (args.k or ("6,8,10,12" if args.spatial else "3,4,6,8")).split(",")]
    sigma = args.sigma if args.sigma is not None else (0.5 if args.spatial else 0.3)
    settings = {
        "sigma": sigma,
        "eps": args.eps,
        "k": ks,
        "tolerance": args.tolerance,
        "time_limit": args.time_limit,
    }
    out = Path(args.out or f"runs/compare/{'spatial' if args.spatial else 'planar'}")
    parts_dir = out / "parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    only = None if args.only is None else [s for s in args.only.split(",") if s]
    if args.spatial:
        jobs = spatial_meshes(only, builtins=not args.no_builtins)
    else:
        rng = np.random.default_rng(7)
        names = BUILTINS + [
            f"random:{int(n)}:{i}" for i, n in enumerate(rng.integers(20, 201, args.random))
        ]
        jobs = [(n, lambda n=n: Part.builtin(n)) for n in names]
        jobs = [(n, f) for n, f in jobs if only is None or any(o in n for o in only)]
    stored = _load_parts(parts_dir, settings)
    for name, load in [] if args.report else jobs:
        if args.resume and name in stored:
            continue
        t0, c0 = time.perf_counter(), time.process_time()
        part = load()
        if args.spatial:
            from planner.spatial.probes import spatial_candidates

            cands = spatial_candidates(part, sigma)
        else:
            cands = candidates(part, sigma)
        cand_s = time.perf_counter() - t0
        c = compare(cands, args.eps, ks, tolerance=args.tolerance, exact_limit=args.time_limit)
        print(markdown(c), "\n", flush=True)
        plot_comparison(c, out / f"{_safe(name)}.png")
        entry = {
            "job": name,
            "settings": settings,
            "faces": int(part.n_faces) if args.spatial else None,
            "candidates_s": cand_s,
            "compare_s": time.perf_counter() - t0 - cand_s,
            "cpu_s": time.process_time() - c0,  # candidates and compare: load-independent
            "comparison": c.to_dict(),
            "markdown": markdown(c),
        }
        write_json(parts_dir / f"{_safe(name)}.json", entry)
        stored[name] = entry
    # The report covers the requested parts that are stored (all stored with --report).
    wanted = {n for n, _ in jobs}
    chosen = [e for n, e in stored.items() if args.report or n in wanted]
    if not chosen:
        print("no stored results for these settings")
        return 1
    results = [e["comparison"] for e in chosen]
    failures: list[str] = []
    for c in results:
        _check(c, failures)
    report = spatial_report if args.spatial else planar_report
    table, aggregate = report(results, ks, args.tolerance)
    ratios = aggregate.get("count_ratio") if args.spatial else None
    if ratios and ratios["median"] > 1.25:
        failures.append(f"median count ratio {ratios['median']:.3f} > 1.25")
    load = [round(x, 2) for x in __import__("os").getloadavg()]
    header = (
        f"# Peers at equal probe count ({'meshes' if args.spatial else 'polygons'})\n\n"
        f"sigma {sigma:g}, eps {args.eps:g}, k = {', '.join(map(str, ks))}, tolerance "
        f"{args.tolerance:g}; "
        f"`python scripts/compare_peers.py{' --spatial' if args.spatial else ''}`, "
        f"load average at the report {load}.\n"
    )
    times = "\n".join(
        f"- {e['comparison']['part']}: candidates {e['candidates_s']:.1f} s, compare "
        f"{e['compare_s']:.1f} s (CPU, both: {e.get('cpu_s', float('nan')):.0f} s), exact "
        f"limited to {e['settings']['time_limit']:g} s per run"
        + (f" ({e['faces']} faces)" if e.get("faces") else "")
        for e in chosen
    )
    checks = f"Checks failed: {len(failures)}" + "".join(f"\n- {f}" for f in failures)
    per_part = "\n\n".join(e["markdown"] for e in chosen)
    text = f"{header}\n{table}\n\n{checks}\n\nWall times (shared machine):\n\n{times}\n\n"
    text += f"## Per part\n\n{per_part}\n"
    (out / "compare.md").write_text(text)
    print(table)
    print(f"\n{len(results)} parts; checks failed: {len(failures)}")
    for f in failures:
        print("  " + f)
    write_json(
        out / "compare.json",
        {
            "settings": settings,
            "parts": results,
            "aggregate": aggregate,
            "failures": failures,
            "complete": len(results) == len(jobs),
        },
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
