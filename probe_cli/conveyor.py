"""Conveyor layouts on the command line: ``--conveyor DEG`` for ``plan``, ``validate``, ``compare``.

The part rides a belt at DEG degrees (in the part's nominal frame) past beams fixed
across it; each beam is one element of the cover with its entry, exit and inner
crossings as readings (:mod:`planner.conveyor`). Timing options set eps for every
reading (:data:`planner.conveyor_beams.EPS_FORMULA`); a bare ``--eps`` still works.
"""

from __future__ import annotations

import argparse
import json

from planner.conveyor import ConveyorPlan, plan_conveyor
from planner.conveyor_beams import EPS_FORMULA
from planner.conveyor_compare import compare_conveyor, comparison_markdown
from planner.conveyor_io import conveyor_plan_to_json, load_conveyor_plan
from planner.conveyor_plot import plot_conveyor
from planner.part import Part
from probe_cli import options
from probe_cli.errors import CliError
from probe_cli.output import report_stream, write_text
from probe_cli.spatial import is_mesh

__all__ = [
    "add_conveyor_options",
    "plan_from_args",
    "table",
    "run_plan",
    "run_validate",
    "run_compare",
]


def _zone(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO:HI, got {text!r}") from None
    if not (lo < hi) or not all(abs(v) < 1e12 for v in (lo, hi)):
        raise argparse.ArgumentTypeError(f"expected finite LO < HI, got {text!r}")
    return lo, hi


def add_conveyor_options(p: argparse.ArgumentParser) -> None:
    """The conveyor options (inactive unless ``--conveyor`` is given)."""
    g = p.add_argument_group("conveyor layouts (with --conveyor DEG)")
    g.add_argument(
        "--conveyor",
        type=options.finite_float,
        metavar="DEG",
        help="plan fixed beams across a belt running at DEG degrees in the part's frame",
    )
    g.add_argument("--speed", type=options.positive_float, help="belt speed, part units per s")
    g.add_argument("--scan-rate", type=options.positive_float, help="beam scans per second (Hz)")
    g.add_argument("--jitter", type=options.nonnegative_float, default=0.0, help="stamp jitter, s")
    g.add_argument("--encoder", type=options.positive_float, help="encoder counts per part unit")
    g.add_argument(
        "--zone", type=_zone, action="append", metavar="LO:HI", help="mounting range (repeatable)"
    )
    g.add_argument("--min-spacing", type=options.nonnegative_float, default=0.0)
    g.add_argument("--beam-cost", type=options.positive_float, default=1.0)
    g.add_argument("--array", type=options.positive_int, metavar="N", help="light grids of N beams")
    g.add_argument("--pitch", type=options.positive_float, help="beam pitch of a light grid")
    g.add_argument(
        "--speed-tolerance",
        type=options.positive_float,
        metavar="FRAC",
        help="the belt speed is known within FRAC: it becomes a fourth unknown",
    )
    g.add_argument(
        "--readings", default="all", choices=["all", "entry"], help="crossings used per beam"
    )


def plan_from_args(args: argparse.Namespace, part: Part | None = None) -> ConveyorPlan:
    """Plan the layout the parsed options describe.

    With ``--speed`` and ``--scan-rate`` eps comes from the timing unless ``--eps`` is
    given; without them ``--eps`` (or its default) is used.
    """
    if (args.array is None) != (args.pitch is None):
        raise CliError("--array and --pitch go together")
    if part is None:
        if args.part is not None and is_mesh(args.part):
            # A belt carries a planar section past planar beams (it said "unknown part").
            raise CliError(f"--conveyor plans planar parts; {args.part} is a mesh")
        part = Part.resolve(args.part, getattr(args, "units", None))
    eps_default = getattr(args, "_eps_default", None)
    timed = args.speed is not None and args.scan_rate is not None
    eps = None if timed and (args.eps is None or args.eps is eps_default) else args.eps
    args.eps = eps
    options.resolve_lengths(args, part.units)
    return plan_conveyor(
        part,
        args.conveyor,
        args.sigma,
        eps=args.eps,
        speed=args.speed,
        scan_rate=args.scan_rate,
        jitter=args.jitter,
        encoder=args.encoder,
        zones=args.zone,
        min_spacing=args.min_spacing,
        beam_cost=args.beam_cost,
        array=args.array,
        pitch=args.pitch,
        speed_tolerance=args.speed_tolerance,
        tolerance=args.tolerance if args.tolerance is not None else 0.1,
        method=getattr(args, "method", None) or "auto",
        norm=args.norm,
        readings=args.readings,
        target_gamma=getattr(args, "target_gamma", None),
        time_limit=args.time_limit,
    )


def table(plan: ConveyorPlan) -> str:
    """The summary table of a conveyor plan."""
    u = plan.part.units
    t = plan.timing
    certified = plan.gamma_certified
    cert = "none" if certified is None or certified == float("inf") else f"{certified:.6g} {u}"
    rows = [
        ("part", f"{plan.part.name} (R = {plan.part.radius:.4g} {u})"),
        (
            "belt",
            f"{plan.direction_deg:g} deg, {_timing_text(t, u)}",
        ),
        ("eps", f"{plan.eps:.6g} {u}  ({EPS_FORMULA})"),
        ("beams", f"{len(plan.beams)} ({plan.count} readings), cost {plan.cost:g}"),
        ("Gamma", f"{plan.gamma:.6g} {u}"),
        ("Gamma_all", f"{plan.gamma_all:.6g} {u}"),
        ("certified", cert),
        ("method", plan.method),
    ]
    lines = [f"{k:>12}  {v}" for k, v in rows]
    lines += ["", f"{'beam':>5} {'offset':>12} {'readings':>9}"]
    for i, b in enumerate(plan.beams):
        lines.append(f"{i:>5} {b['offset']:>12.4f} {len(b['readings']):>9}")
    return "\n".join(lines)


def _timing_text(t: dict, units: str) -> str:
    if t.get("speed") is None:
        return "no timing (eps given)"
    return f"speed {t['speed']:g} {units}/s, scan {t['scan_rate']:g} Hz, jitter {t['jitter']:g} s"


def run_plan(args: argparse.Namespace) -> int:
    """``probe plan PART --conveyor DEG``."""
    plan = plan_from_args(args)
    out = report_stream(args.json)
    print(table(plan), file=out)
    write_text(conveyor_plan_to_json(plan), args.json)
    if args.plot:
        plot_conveyor(plan, args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0


def run_validate(args: argparse.Namespace) -> int:
    """``probe validate PART --conveyor DEG``: quantised pybullet passes, held to the bound."""
    from sim.conveyor import validate_conveyor

    plan = load_conveyor_plan(args.plan) if args.plan else plan_from_args(args)
    result = validate_conveyor(plan, args.trials, args.seed)
    summary = result.to_dict()
    out = report_stream(args.json)
    print(table(plan), file=out)
    for k, v in summary.items():
        print(f"{k:>20}  {'none' if v is None else v}", file=out)
    write_text(json.dumps(summary, indent=1, allow_nan=False), args.json)
    if result.violations:
        return 1
    return 0 if result.certified else 3


def run_compare(args: argparse.Namespace) -> int:
    """``probe compare PART --conveyor DEG``: the layout against uniform, skew and random."""
    plan = plan_from_args(args)
    rows = compare_conveyor(plan, seed=args.seed)
    out = report_stream(args.json)
    print(comparison_markdown(rows), file=out)
    write_text(json.dumps(rows, indent=1, allow_nan=False), args.json)
    return 0
