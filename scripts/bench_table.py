"""Render the Measured tables of docs/benchmarks.md from the benchmark JSON (``make bench``).

Reads ``runs/bench/planner.json`` (and ``planner_scaling.json``), ``sim.json``,
``thesis_claims.json`` and, where present, ``spatial.json``, ``planner_spatial.json``,
``meshes.json`` and ``locate.json``, and writes the tables into ``docs/benchmarks.md`` between the
lines ``<!-- bench_table:begin ... -->`` and ``<!-- bench_table:end -->``, so the
numbers there are regenerated, never typed; the page's text outside the markers is
kept as it is. The page is not touched (exit 2, one line) when its markers are
missing or one of the three main JSON files is; ``--stdout`` prints the Markdown
instead (there a missing file is named in one line and skipped). Keys a file lacks
print as "-".

Usage: python scripts/bench_table.py [--dir runs/bench] [--doc docs/benchmarks.md] [--stdout]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = ["render", "replace_block", "main"]

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "benchmarks.md"
BEGIN = "<!-- bench_table:begin"
END = "<!-- bench_table:end -->"
#: The files the tables need; without one of them the page would lose real numbers.
REQUIRED = ("planner.json", "thesis_claims.json", "sim.json")


def _num(v, digits: int = 3) -> str:
    """A number in a table cell: ``digits`` significant figures, '-' when absent."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return f"{v:,}"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "inf" if v > 0 else "-"
        if abs(v) >= 10**digits:
            return f"{v:,.0f}"  # rates and counts: whole numbers, not 3.91e+03
        return f"{v:.{digits}g}"
    return str(v)


def _table(header: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += [
        "| " + " | ".join(_num(c) if not isinstance(c, str) else c for c in r) + " |" for r in rows
    ]
    return out


def _load(folder: Path, name: str, lines: list[str]) -> dict | None:
    path = folder / name
    if not path.exists():
        lines.append(f"_{path} not found: run its benchmark first._")
        lines.append("")
        return None
    return json.loads(path.read_text())


def _planner(folder: Path, lines: list[str]) -> None:
    data = _load(folder, "planner.json", lines)
    if data is None:
        return
    edges = data.get("edges")
    load = (data.get("machine") or {}).get("load_average")
    busy = f"; load average {load[0]:.1f} on {data['machine'].get('cores')} cores" if load else ""
    lines.append(
        f"`probe plan`'s cover (`auto`, the default method) against one "
        f"`scipy.spatial.ConvexHull` of its candidates, side by side in one run, best of "
        f"repeats, at sigma about 5% of an edge (at most 0.5) and eps = sigma / 20 (the columns "
        f"say them; not the command line's default 0.5 mm, 0.025 mm) "
        f"(`scripts/bench_planner.py`, {_num(edges)} edges{busy}):"
    )
    lines.append("")
    rows = [
        [
            r.get("part"),
            r.get("sigma"),
            r.get("eps"),
            r.get("candidates"),
            r.get("t_hull"),
            r.get("t_auto"),
            r.get("ratio"),
            r.get("count"),
            r.get("lower_bound"),
            r.get("t_plan"),
        ]
        for r in data.get("auto_vs_hull", [])
    ]
    lines += _table(
        [
            "outline",
            "sigma",
            "eps",
            "candidates",
            "hull s",
            "auto s",
            "auto / hull (goal <= 1.5)",
            "probes",
            "lower bound",
            "whole plan s",
        ],
        rows,
    )
    lines.append("")
    ex = data.get("exact")
    if ex:
        lines.append(
            f"`exact` on random:1500:5, sigma 0.01, eps 0.0005 ({_num(ex.get('candidates'))} "
            f"candidates): {_num(ex.get('exact'))} probes, proven lower bound "
            f"{_num(ex.get('lower_bound'))}, certified optimal: {_num(ex.get('optimal'))}, "
            f"in {_num(ex.get('t_exact'))} s (bg: {_num(ex.get('bg'))})."
        )
        lines.append("")
    plans = data.get("plans") or []
    if plans:
        lines.append(
            "Whole `probe plan` runs (method `auto`) at the sigma and eps of each row, not at "
            "the command line's defaults (0.5 mm, 0.025 mm: random:400:2:star leaves too few "
            "probeable edges there):"
        )
        lines.append("")
        lines += _table(
            ["plan", "sigma", "eps", "candidates", "probes", "lower bound", "seconds (goal <= 2)"],
            [
                [
                    p.get("part"),
                    p.get("sigma"),
                    p.get("eps"),
                    p.get("candidates"),
                    p.get("count"),
                    p.get("lower_bound"),
                    p.get("t_plan"),
                ]
                for p in plans
            ],
        )
        lines.append("")
    scale_file = folder / "planner_scaling.json"
    scale = json.loads(scale_file.read_text()).get("scaling") if scale_file.exists() else None
    scale = scale or data.get("scaling")
    if scale and scale.get("candidates"):
        lines.append(
            f"Scaling (`--scaling`): auto's time ~ candidates^{_num(scale.get('exponent'))} over "
            f"{_num(scale['candidates'][0])} .. {_num(scale['candidates'][-1])} candidates; peak "
            f"traced memory of the cover at the largest size {_num(scale.get('peak_mib'))} MiB "
            f"(the gradients alone {_num(scale.get('gradients_mib'))} MiB), process peak RSS "
            f"{_num(scale.get('max_rss_mib'))} MiB."
        )
        big = [(c, t) for c, t in zip(scale["candidates"], scale["seconds"], strict=True)]
        big = [(math.log(c), math.log(t)) for c, t in big if c >= 10_000 and t > 0]
        if len(big) >= 2:
            # Least-squares slope over 10^4 and up, where fixed costs (exact's budget below
            # 1000 elements, start-up of the small path) no longer dominate.
            mx = sum(x for x, _ in big) / len(big)
            my = sum(y for _, y in big) / len(big)
            slope = sum((x - mx) * (y - my) for x, y in big) / sum((x - mx) ** 2 for x, _ in big)
            lines.append(f"Slope over 10^4 candidates and up: {_num(slope)}.")
        lines.append("")
        cpu = scale.get("cpu_seconds") or [None] * len(scale["seconds"])
        if scale.get("cpu_exponent") is not None:
            lines.append(f"In CPU seconds the slope is {_num(scale['cpu_exponent'])} overall.")
        lines.append("")
        lines += _table(
            ["candidates", "auto s", "auto CPU s"],
            [list(r) for r in zip(scale["candidates"], scale["seconds"], cpu, strict=True)],
        )
        lines.append("")


def _sim(folder: Path, lines: list[str]) -> None:
    data = _load(folder, "sim.json", lines)
    if data is None:
        return
    lines.append(
        f"Simulation (`scripts/bench_sim.py`, {data.get('part', '-')}, "
        f"{_num(data.get('probes'))} probes):"
    )
    lines.append("")
    rows = [
        [
            "`probe validate` over the bare pybullet cycle",
            data.get("ratio"),
            f">= {_num(data.get('goal_ratio'))}",
        ],
        ["`probe validate` trials/s", data.get("validate_trials_per_s"), "-"],
        ["bare pybullet cycles/s", data.get("bare_cycles_per_s"), "-"],
        ["in-process model runner trials/s", data.get("model_runner_trials_per_s"), "-"],
    ]
    cc = data.get("constant_cost") or {}
    if cc:
        trials = cc.get("trials") or ["?", "?"]
        rows.append(
            [
                f"trials/s at {_num(trials[-1])} over {_num(trials[0])} trials",
                cc.get("rate_ratio"),
                "within 10%",
            ]
        )
        if cc.get("cpu_rate_ratio") is not None:
            rows.append(["the same in CPU time (trials per CPU second)", cc["cpu_rate_ratio"], "-"])
        rss = cc.get("max_rss_mb") or []
        at = cc.get("rss_trials") or trials
        label = "peak RSS, MB, at " + " / ".join(_num(t) for t in at) + " trials"
        rows.append([label, " / ".join(_num(x, 4) for x in rss), "flat"])
        if cc.get("rss_growth_bytes_per_trial") is not None:
            rows.append(["RSS growth per trial, bytes", cc["rss_growth_bytes_per_trial"], "-"])
    dk = data.get("dask") or {}
    if dk:
        rows.append(
            [
                f"Dask 2 workers over 1 ({_num(dk.get('trials'))} trials)",
                dk.get("speedup"),
                f">= {_num(dk.get('goal_speedup'))}",
            ]
        )
        per_round = dk.get("speedup_per_round")
        if per_round:
            spread = f"{min(per_round):.2f} - {max(per_round):.2f}"
            rows.append([f"the same, range over {len(per_round)} interleaved rounds", spread, "-"])
        steal = dk.get("steal") or {}
        if steal.get("two_workers") is not None:
            pct = " / ".join(f"{100 * steal[k]:.1f}" for k in ("one_worker", "two_workers"))
            rows.append(["hypervisor steal, % of CPU time, 1 / 2 workers", pct, "-"])
        rows.append(["two busy processes over one (capacity)", dk.get("parallel_capacity"), "-"])
        if dk.get("cpu_speedup_bound") is not None:
            # 2 p / (w + c): pool worker CPU per trial against Dask worker plus client CPU.
            bound = dk["cpu_speedup_bound"]
            rows.append(["speedup the CPU costs allow on 2 idle cores", bound, "-"])
    known = {"machine", "part", "probes", "trials", "ratio", "goal_ratio", "constant_cost", "dask"}
    known |= {"validate_trials_per_s", "bare_cycles_per_s", "model_runner_trials_per_s"}
    for k, v in data.items():  # anything bench_sim adds later still shows
        if k not in known and isinstance(v, (int, float)):
            rows.append([k, v, "-"])
    lines += _table(["measure", "value", "goal"], rows)
    lines.append("")


def _thesis(folder: Path, lines: list[str]) -> None:
    data = _load(folder, "thesis_claims.json", lines)
    if data is None:
        return
    s = data.get("summary") or {}
    if not data.get("complete"):
        lines.append("_thesis_claims.json is incomplete (the run was interrupted)._")
        lines.append("")
    lines.append(
        f"Thesis claims (`scripts/thesis_claims.py`, {_num(s.get('parts'))} seeded random parts "
        f"of 20-200 edges, exact optimal on {_num(s.get('exact_optimal'))}):"
    )
    lines.append("")
    lines += _table(
        ["measure", "median", "max", "target"],
        [
            [
                "bg count / exact count",
                s.get("bg_over_exact_median"),
                s.get("bg_over_exact_max"),
                "1.25 / 1.5",
            ],
            [
                "greedy count / exact count",
                s.get("greedy_over_exact_median"),
                s.get("greedy_over_exact_max"),
                "-",
            ],
            [
                "Gamma_all gain from 3 interior candidates per edge",
                "-",
                s.get("interior_gamma_all_gain_max"),
                "0 (thesis)",
            ],
            [
                "parts where interior candidates lower the exact count",
                "-",
                s.get("parts_where_interior_lowers_exact_count"),
                "0 (thesis)",
            ],
        ],
    )
    lines.append("")


def _spatial(folder: Path, lines: list[str]) -> None:
    path = folder / "spatial.json"
    if not path.exists():
        return  # optional
    data = json.loads(path.read_text())
    rows = data.get("rows") or []
    if not rows:
        return
    args = data.get("args") or {}
    lines.append(
        f"Spatial plans (`scripts/bench_spatial.py`, method {args.get('method', '-')}, "
        f"sigma {_num(args.get('sigma'))}, eps {_num(args.get('eps'))}):"
    )
    lines.append("")
    cols = ["mesh", "faces", "facets", "candidates", "pool", "count", "lower_bound", "gap"]
    cols += ["gamma", "certified"]
    lines += _table(
        ["mesh", "faces", "facets", "candidates", "pool", "probes", "lower bound", "gap"]
        + ["Gamma", "certified"],
        [[r.get(c) for c in cols] for r in rows],
    )
    lines.append("")
    lines.append(
        "Stage by stage (wall seconds; CPU is the whole plan's process time, the honest "
        "number when other work shares the cores; goal on the total where the issue sets one):"
    )
    lines.append("")
    stages = ["t_load", "t_facets", "t_candidates", "t_pool", "t_hull", "t_cover"]
    stages += ["t_certificate", "total", "cpu", "goal_s", "load"]
    lines += _table(
        ["mesh", "load", "facets", "candidates", "pool", "hull", "cover", "certificate"]
        + ["total", "CPU", "goal s", "load avg"],
        [[r.get("mesh")] + [r.get(c) for c in stages] for r in rows],
    )
    lines.append("")


def _spatial_cover(folder: Path, lines: list[str]) -> None:
    rows = None
    for name in ("planner_spatial.json", "planner.json"):
        path = folder / name
        if path.exists():
            rows = json.loads(path.read_text()).get("spatial_cover")
            if rows:
                break
    if not rows:
        return  # optional
    lines.append(
        "The 6-D cover alone (`scripts/bench_planner.py --spatial`, sigma 0.5 mm, eps 0.025 mm, "
        "auto to 1.1 Gamma_all; qhull hulls counted):"
    )
    lines.append("")
    cols = ["part", "faces", "candidates", "gamma_all_cpu_s", "cover_cpu_s", "cover_wall_s"]
    cols += ["hulls", "count", "lower_bound"]
    lines += _table(
        ["mesh", "faces", "candidates", "Gamma_all CPU s", "cover CPU s", "cover wall s"]
        + ["hulls", "probes", "lower bound"],
        [[r.get(c) for c in cols] for r in rows],
    )
    lines.append("")


def _meshes(folder: Path, lines: list[str]) -> None:
    path = folder / "meshes.json"
    if not path.exists():
        return  # optional: scripts/plan_meshes.py
    data = json.loads(path.read_text())
    rows = data.get("rows") or []
    if not rows:
        return
    args = data.get("args") or {}
    load = (data.get("machine") or {}).get("load_average") or [None]
    lines.append(
        f"Plans of real meshes (`scripts/plan_meshes.py`, auto, sigma {_num(args.get('sigma'))} "
        f"mm, eps {_num(args.get('eps'))} mm; every probe cast by trimesh at "
        f"{args.get('poses', '-')} sampled SE(3) poses; load average {_num(load[0])}):"
    )
    lines.append("")
    cols = ["faces", "facets", "candidates", "probes", "gamma", "gamma_all"]
    rendered = []
    for r in rows:
        part = r.get("part", "-")
        if "error" in r:  # a part refused: its one-line message across the row
            rendered.append([part, f"error: {r['error']}"] + ["-"] * 10)
            continue
        if r.get("dofs", "all") != "all":
            part += f" (`--dofs {r['dofs']}`)"
        cert = r.get("gamma_certified")
        cells = [part] + [r.get(c) for c in cols]
        cells += ["does not close" if cert is None else cert, r.get("lower_bound")]
        cells += [r.get("cpu_s"), r.get("wall_s"), f"{r.get('off_target')} / {r.get('checks')}"]
        rendered.append(cells)
    lines += _table(
        ["part", "faces", "facets", "candidates", "probes", "Gamma (mm)", "Gamma_all (mm)"]
        + ["certified (mm)", "lower bound", "CPU s", "wall s", "off target / checks"],
        rendered,
    )
    lines.append("")


def _locate(folder: Path, lines: list[str]) -> None:
    path = folder / "locate.json"
    if not path.exists():
        return  # optional: scripts/bench_locate.py
    data = json.loads(path.read_text())
    rows = data.get("results") or []
    if not rows:
        return
    load = (data.get("machine") or {}).get("load_average") or [None]
    goal = data.get("goal_sets_per_s")
    lines.append(
        "`probe locate` through the command line, CSV in and out, start-up included, beside "
        "pybullet simulating the same plan's trials, measured in one run "
        f"(`scripts/bench_locate.py`; load average {_num(load[0])}):"
    )
    lines.append("")
    rendered = [
        [r.get("plan"), r.get("probes"), r.get("rows"), r.get("sets_per_s_cpu"),
         r.get("sets_per_s_wall"), r.get("sets_per_s_marginal"), r.get("sim_sets_per_s"),
         r.get("locate_over_sim")]
        for r in rows
    ]  # fmt: skip
    lines += _table(
        ["plan", "probes", "rows", f"sets/s, CPU (goal >= {_num(goal)})", "sets/s, wall",
         "sets/s past start-up", "pybullet trials/s", "locate / pybullet"],
        rendered,
    )  # fmt: skip
    lines.append("")


def render(folder: str | Path = "runs/bench") -> str:
    """The Markdown of every table, from the JSON files in ``folder``."""
    folder = Path(folder)
    lines: list[str] = []
    for section in (_planner, _thesis, _sim, _spatial, _spatial_cover, _meshes, _locate):
        section(folder, lines)
    return "\n".join(lines).rstrip() + "\n"


def replace_block(text: str, block: str) -> str:
    """``text`` with the lines between its bench_table markers replaced by ``block``.

    The marker lines themselves are kept; a ValueError names what is missing.
    """
    lines = text.splitlines(keepends=True)
    begin = [i for i, line in enumerate(lines) if line.lstrip().startswith(BEGIN)]
    end = [i for i, line in enumerate(lines) if line.strip() == END]
    if len(begin) != 1 or len(end) != 1 or end[0] < begin[0]:
        raise ValueError(f"needs one line starting {BEGIN!r} and, after it, one line {END!r}")
    body = "\n" + block.rstrip() + "\n\n"
    return "".join(lines[: begin[0] + 1]) + body + "".join(lines[end[0] :])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default="runs/bench", help="folder of the benchmark JSON")
    ap.add_argument("--doc", default=str(DOC), help="the page to write the tables into")
    ap.add_argument("--stdout", action="store_true", help="print the tables, write no page")
    args = ap.parse_args(argv)
    if args.stdout:
        sys.stdout.write(render(args.dir))
        return 0
    missing = [n for n in REQUIRED if not (Path(args.dir) / n).exists()]
    if missing:
        print(
            f"bench_table: {', '.join(missing)} not in {args.dir} (run make bench first, "
            f"or --stdout to see what there is); {args.doc} left as it was",
            file=sys.stderr,
        )
        return 2
    doc = Path(args.doc)
    try:
        text = replace_block(doc.read_text(), render(args.dir))
    except (OSError, ValueError) as e:
        print(f"bench_table: {doc}: {e}", file=sys.stderr)
        return 2
    tmp = doc.with_name(doc.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(doc)  # all or nothing: an interrupted write leaves the old page
    print(f"bench_table: tables written into {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
