"""``probe validate`` and ``probe demo``: plan, then prove the plan in pybullet."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from planner.cli import CliError, add_plan_options, plan_from_args
from planner.part import Part
from planner.strategy import Strategy
from sim.beams import MODES, NOISE_KINDS, NoiseModel

__all__ = ["register"]


def register(sub) -> None:
    """Add ``validate`` and ``demo`` to the ``probe`` parser."""
    p = sub.add_parser("validate", help="plan, then run Monte Carlo trials in pybullet")
    add_plan_options(p)
    p.add_argument("--plan", help="use this probe-plan/1 file instead of planning")
    p.add_argument("--trials", type=int, default=2000)
    p.add_argument("--noise", default="uniform", choices=list(NOISE_KINDS))
    p.add_argument("--bias", type=float, default=0.0, help="constant reading offset")
    p.add_argument("--dropout", type=float, default=0.0, help="probability of a lost reading")
    p.add_argument(
        "--pose",
        default="uniform",
        choices=["uniform", "settle"],
        help="true poses uniform in the sigma-ball, or dropped by a feeder and settled",
    )
    p.add_argument("--mode", default="swept", choices=list(MODES))
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--executor", default="local", choices=["local", "dask"])
    p.add_argument("--dask-address", help="Dask scheduler address (default: a LocalCluster)")
    p.add_argument("--out", default="runs/validate", help="output directory")
    p.add_argument("--json", metavar="PATH|-", help="also write summary.json here")
    p.set_defaults(func=cmd_validate)
    p = sub.add_parser("demo", help="plan and validate a built-in part (what make demo runs)")
    p.add_argument("--part", default="l-bracket")
    p.add_argument("--trials", type=int, default=1000)
    p.add_argument("--out", default="runs/demo")
    p.set_defaults(func=cmd_demo)


def _strategy(args) -> Strategy:
    if args.plan:
        s = Strategy.load(args.plan)
        s.check_matches(Part.resolve(args.part))
        return s
    return plan_from_args(args)


def _run(s: Strategy, args, out: Path) -> dict:
    from sim.campaign import plot_campaign, read_trials, run_campaign

    if args.trials < 1:
        raise CliError(f"--trials must be at least 1, got {args.trials}")
    noise = NoiseModel(s.eps, args.noise, args.bias, args.dropout)
    summary = run_campaign(
        s,
        args.trials,
        out,
        args.seed,
        noise,
        args.mode,
        workers=args.workers,
        progress=sys.stderr.isatty(),
        executor=getattr(args, "executor", "local"),
        address=getattr(args, "dask_address", None),
        pose=getattr(args, "pose", "uniform"),
    )
    s.plot(out / "plan.png")
    plot_campaign(read_trials(out / "trials.csv"), summary, out)
    return summary


def _table(summary: dict) -> str:
    keys = [
        "part",
        "probes",
        "gamma",
        "trials",
        "violations",
        "inconsistent",
        "max_ratio",
        "median_ratio",
        "p99_ratio",
        "max_bound_factor",
        "trials_per_s",
    ]
    lines = []
    for k in keys:
        v = summary.get(k)
        lines.append(f"{k:>16}  {v:.4g}" if isinstance(v, float) else f"{k:>16}  {v}")
    return "\n".join(lines)


def cmd_validate(args: argparse.Namespace) -> int:
    s = _strategy(args)
    out = Path(args.out)
    summary = _run(s, args, out)
    dest = sys.stderr if args.json == "-" else sys.stdout
    print(_table(summary), file=dest)
    print(f"wrote {out}/plan.json, trials.csv, summary.json and plots", file=dest)
    if args.json == "-":
        print(json.dumps(summary, indent=1))
    elif args.json:
        Path(args.json).write_text(json.dumps(summary, indent=1) + "\n")
    return 0 if summary["violations"] == 0 else 1


def cmd_demo(args: argparse.Namespace) -> int:
    from planner.strategy import plan

    part = Part.resolve(args.part)
    s = plan(part)
    out = Path(args.out)
    ns = argparse.Namespace(
        trials=args.trials, noise="uniform", bias=0.0, dropout=0.0, seed=0, mode="swept", workers=1
    )
    summary = _run(s, ns, out)
    print(
        f"{part.name}: {s.count} of {s.n_candidates} probes, Gamma = {s.gamma:.4g} {part.units} "
        f"(all candidates {s.gamma_all:.4g}), method {s.method}"
    )
    print(_table(summary))
    print(f"plots: {out}/plan.png, {out}/ratio_hist.png, {out}/error_vs_gamma.png")
    return 0 if summary["violations"] == 0 else 1
