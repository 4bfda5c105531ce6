"""``probe plan``: compute a probing strategy, print it, write JSON and a plot.

``probe plan --plan FILE`` reads a stored plan instead (planar or spatial, by its
``"dim"``), checks it against its part (and against PART when given), and prints and
writes it as if it had just been planned.
"""

from __future__ import annotations

import argparse

from planner.planar.part import Part
from planner.planar.strategy import Strategy
from planner.planar.strategy import plan as plan_strategy
from probe_cli import conveyor, options, spatial
from probe_cli.errors import CliError
from probe_cli.output import plan_table, report_stream, write_text
from probe_cli.plans import read_probe_plan

__all__ = [
    "register",
    "add_plan_options",
    "add_stored_plan",
    "stored_plan",
    "plan_from_args",
    "run",
]


def add_plan_options(p: argparse.ArgumentParser, defaults: bool = True) -> None:
    """Every option that shapes a plan (shared with ``validate``).

    Parameters
    ----------
    p : argparse.ArgumentParser
    defaults : bool
        Give the planner's defaults; without them an option left out stays None
        (``validate --plan`` then knows what was given).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_plan_options(p)
    >>> ns = p.parse_args(["star", "--max-probes", "4", "--dofs", "xy"])
    >>> ns.part, ns.max_probes, ns.dofs, ns.method, ns.sigma
    ('star', 4, 'xy', 'auto', Length(0.5, 'mm'))
    """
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
    """Add ``plan`` to the subcommands.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers`` returned.

    Examples
    --------
    >>> parser = argparse.ArgumentParser(prog="probe")
    >>> register(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["plan", "t-slot", "--json", "-"])
    >>> args.part, args.json, args.conveyor, args.plan, args.func is run
    ('t-slot', '-', None, None, True)
    """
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
    """``--plan FILE``, with PART optional beside it (the plan file holds the part).

    Parameters
    ----------
    p : argparse.ArgumentParser
        A parser that already has the plan options (:func:`add_plan_options`).
    help : str
        The help text of ``--plan``.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_plan_options(p)
    >>> add_stored_plan(p, "read this plan")
    >>> ns = p.parse_args(["--plan", "tslot.json"])
    >>> ns.part, ns.plan, ns._plan_defaults["method"]
    (None, 'tslot.json', 'auto')
    """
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

    Parameters
    ----------
    args : argparse.Namespace
        Parsed by a parser with :func:`add_stored_plan`.
    allowed : tuple of str
        Plan-shaping options that may be given beside ``--plan``.

    Returns
    -------
    Strategy, SpatialStrategy or None

    Raises
    ------
    CliError
        An option that shapes a plan was given beside it, or no PART and no plan.
    PlanError
        The plan was made for another part than PART.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from planner import Part, plan
    >>> from probe_cli.main import build_parser
    >>> parse = build_parser().parse_args
    >>> stored_plan(parse(["plan", "star"])) is None  # plan it afresh
    True
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = str(pathlib.Path(tmp, "tri.json"))
    ...     plan(Part.builtin("triangle"), method="greedy").save(path)
    ...     s = stored_plan(parse(["plan", "triangle", "--plan", path]))
    ...     try:
    ...         stored_plan(parse(["plan", "--plan", path, "--sigma", "1"]))
    ...     except CliError as exc:
    ...         print(exc)
    --sigma cannot be combined with --plan: the plan file sets it
    >>> type(s).__name__, s.part.name, s.count
    ('Strategy', 'triangle', 5)
    >>> stored_plan(parse(["plan"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: give a PART to plan, or --plan FILE
    """
    if not getattr(args, "plan", None):
        if args.part is None:
            raise CliError("give a PART to plan, or --plan FILE")
        return None
    for dest, default in args._plan_defaults.items():
        if dest not in allowed and getattr(args, dest, default) != default:
            flag = "--" + dest.replace("_", "-")
            raise CliError(f"{flag} cannot be combined with --plan: the plan file sets it")
    s = read_probe_plan(args.plan)
    if args.part is not None:
        spatial.check_plan_matches(s, args.part)
    return s


def plan_from_args(args: argparse.Namespace, part: Part | None = None) -> Strategy:
    """Resolve the part (unless given) and plan with the parsed options.

    Lengths typed with a unit (and the defaults, in millimetres) are converted into the
    part's units; bare numbers are already in them.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed plan options (:func:`add_plan_options`); its lengths are replaced by
        their values in the part's units.
    part : Part, optional
        The part, if already resolved (else ``args.part`` and ``--units`` are).

    Returns
    -------
    Strategy

    Examples
    --------
    The triangle converted into inches, planned at sigma 20 mil (the eps default,
    0.025 mm, is converted too):

    >>> from probe_cli.main import build_parser
    >>> args = build_parser().parse_args(
    ...     ["plan", "triangle", "--units", "in", "--sigma", "20mil", "--method", "greedy"])
    >>> s = plan_from_args(args)
    >>> s.part.units, round(s.sigma, 6), round(s.eps * 25.4, 6), s.count
    ('in', 0.02, 0.025, 5)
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
    """Plan, print the table, write what was asked for.

    A mesh PART (or a spatial ``--plan``) goes to :func:`probe_cli.spatial.run_plan`,
    ``--conveyor`` to :func:`probe_cli.conveyor.run_plan`.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``plan`` options.

    Returns
    -------
    int
        0.

    Raises
    ------
    CliError
        ``--plan`` with ``--conveyor``, or options beside ``--plan`` that it sets.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from probe_cli.main import build_parser
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = pathlib.Path(tmp, "rect.json")
    ...     args = build_parser().parse_args(
    ...         ["plan", "rectangle", "--method", "greedy", "--json", str(out)])
    ...     rc = run(args)
    ...     data = json.loads(out.read_text())
            part  rectangle (4 edges, R = 23.58 mm)
    ...
    >>> rc, data["schema"], len(data["probes"]), data["certified"]
    (0, 'probe-plan/2', 4, True)
    """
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
        from planner.io.dxf_out import write_plan_dxf

        write_plan_dxf(s, args.dxf)
        print(f"drawing written to {args.dxf}", file=out)
    return 0
