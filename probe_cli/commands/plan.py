"""``probe plan``: compute a probing strategy, print it, write JSON and a plot.

``probe plan --plan FILE`` reads a stored plan instead (planar or spatial, by its
``"dim"``), checks it against its part (and against PART when given), and prints and
writes it as if it had just been planned.
"""

from __future__ import annotations

import argparse

from planner.part import Part
from planner.strategy import Strategy, load_plan
from planner.strategy import plan as plan_strategy
from probe_cli import conveyor, options, spatial
from probe_cli.errors import CliError
from probe_cli.output import plan_table, report_stream, write_text

__all__ = [
    "register",
    "add_plan_options",
    "add_stored_plan",
    "stored_plan",
    "plan_from_args",
    "run",
]


def add_plan_options(p: argparse.ArgumentParser, defaults: bool = True) -> None:
    """Every option that shapes a plan (shared with ``validate``)."""
    options.add_part(p)
    options.add_units(p)
    options.add_uncertainty(p, defaults)
    options.add_target(p)
    options.add_candidates(p, defaults)
    options.add_solver(p, method=True, defaults=defaults)
    p.add_argument(
        "--dofs",
        help="plan for these pose coordinates only: xy, x,theta, ... for planar parts, "
        "x,y,z,rx,ry, ... for meshes (default all); for parts whose boundary leaves a motion "
        "unobservable, such as a disc's rotation",
    )


def register(sub) -> None:
    """Add ``plan`` to the subcommands."""
    p = sub.add_parser("plan", help="compute a probing strategy")
    add_plan_options(p)
    p.add_argument("--json", metavar="PATH|-", help="write the plan JSON (- for stdout)")
    p.add_argument("--plot", metavar="PNG", help="draw the strategy")
    p.add_argument(
        "--dxf",
        metavar="OUT.dxf",
        help="write the plan as a drawing: outline, a layer per beam, contacts as points",
    )
    p.add_argument(
        "--slivers",
        default="reject",
        choices=["reject", "keep"],
        help="meshes: keep zero-area faces that close the surface (never probed)",
    )
    conveyor.add_conveyor_options(p)
    add_stored_plan(p, "report this plan file (planar or spatial) instead of planning")
    p.set_defaults(func=run, _eps_default=p.get_default("eps"))


def add_stored_plan(p: argparse.ArgumentParser, help: str) -> None:
    """``--plan FILE``, with PART optional beside it (the plan file holds the part)."""
    p.add_argument("--plan", metavar="PLAN.json", help=help)
    for action in p._actions:  # argparse has no public way to relax a shared positional
        if action.dest == "part":
            action.nargs = "?"
            action.default = None
            action.help += "; optional with --plan (the plan holds it)"
    # What "not given" means for each plan-shaping option of this command.
    p.set_defaults(_plan_defaults={d: p.get_default(d) for d in options.PLAN_DESTS})


def stored_plan(args: argparse.Namespace, allowed: tuple[str, ...] = ()):
    """The plan ``--plan`` names (a Strategy or a SpatialStrategy), checked against PART
    when given; None without ``--plan``. Options in ``allowed`` may be given beside it.

    Raises
    ------
    CliError
        An option that shapes a plan was given beside it, or no PART and no plan.
    """
    if not getattr(args, "plan", None):
        if args.part is None:
            raise CliError("give a PART to plan, or --plan FILE")
        return None
    for dest, default in args._plan_defaults.items():
        if dest not in allowed and getattr(args, dest, default) != default:
            flag = "--" + dest.replace("_", "-")
            raise CliError(f"{flag} cannot be combined with --plan: the plan file sets it")
    s = load_plan(args.plan)
    if args.part is not None:
        spatial.check_plan_matches(s, args.part)
    return s


def plan_from_args(args: argparse.Namespace, part: Part | None = None) -> Strategy:
    """Resolve the part (unless given) and plan with the parsed options.

    Lengths typed with a unit (and the defaults, in millimetres) are converted into the
    part's units; bare numbers are already in them.
    """
    if part is None:
        part = Part.resolve(args.part, getattr(args, "units", None))
    options.resolve_lengths(args, part.units)
    return plan_strategy(
        part,
        sigma=args.sigma,
        eps=args.eps,
        norm=args.norm,
        tolerance=args.tolerance,
        target_gamma=args.target_gamma,
        max_probes=args.max_probes,
        method=args.method,
        directions=args.directions,
        interior=args.interior,
        seed=args.seed,
        time_limit=args.time_limit,
        dofs=getattr(args, "dofs", None),
    )


def run(args: argparse.Namespace) -> int:
    """Plan, print the table, write what was asked for."""
    if args.conveyor is not None:
        if args.plan:
            raise CliError("--plan reads probe plans; a conveyor layout is planned again")
        return conveyor.run_plan(args)
    s = stored_plan(args)
    if getattr(s, "dim", 2) == 3 or (s is None and spatial.is_mesh(args.part)):
        return spatial.run_plan(args, s)
    if s is None:
        s = plan_from_args(args)
    out = report_stream(args.json)
    print(plan_table(s), file=out)
    write_text(s.to_json(), args.json)
    if args.plot:
        s.plot(args.plot)
        print(f"plot written to {args.plot}", file=out)
    if args.dxf:
        from planner.dxf_out import write_plan_dxf

        write_plan_dxf(s, args.dxf)
        print(f"drawing written to {args.dxf}", file=out)
    return 0
