"""``probe compare``: the planner against the usual alternatives, at fixed probe counts."""

from __future__ import annotations

import argparse
import json

from planner.compare import compare, markdown, plot_comparison
from planner.defaults import DEFAULT_TOLERANCE
from planner.part import Part
from planner.probes import candidates
from probe_cli import conveyor, options
from probe_cli.output import report_stream, write_text

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add ``compare`` to the subcommands (only the options it uses)."""
    p = sub.add_parser("compare", help="compare the planner with the usual alternatives")
    options.add_part(p)
    options.add_uncertainty(p)
    p.add_argument(
        "--tolerance",
        type=options.nonnegative_float,
        default=DEFAULT_TOLERANCE,
        help=f"count the probes each method needs to reach (1+T) Gamma_all "
        f"(default {DEFAULT_TOLERANCE})",
    )
    options.add_candidates(p)
    options.add_solver(p, method=False)
    p.add_argument(
        "--k", type=options.int_list, default=[3, 4, 6, 8], help="probe counts, e.g. 3,4,6,8"
    )
    p.add_argument("--json", metavar="PATH|-", help="write the comparison JSON (- for stdout)")
    p.add_argument("--plot", metavar="PNG", help="plot Gamma against k per method")
    conveyor.add_conveyor_options(p)
    p.set_defaults(func=run, _eps_default=p.get_default("eps"))


def run(args: argparse.Namespace) -> int:
    """Compare on the part's candidates, print the markdown tables, write JSON and plot."""
    if args.conveyor is not None:
        return conveyor.run_compare(args)
    part = Part.resolve(args.part, getattr(args, "units", None))
    options.resolve_lengths(args, part.units)
    cands = candidates(
        part, args.sigma, args.norm, directions=args.directions, interior=args.interior
    )
    c = compare(cands, args.eps, args.k, args.norm, args.tolerance, args.seed, args.time_limit)
    out = report_stream(args.json)
    print(markdown(c), file=out)
    write_text(json.dumps(c.to_dict(), indent=1), args.json)
    if args.plot:
        plot_comparison(c, args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0
