"""``probe plan``: compute a probing strategy, print it, write JSON and a plot.

``probe plan --plan FILE`` reads a stored plan instead (planar or spatial, by its
``"dim"``), checks it against its part (and against PART when given), and prints and
writes it as if it had just been planned. Each kind of part has its parser
(:func:`build`): ``--dxf`` and ``--interior`` are a planar part's, ``--slivers`` a
mesh's, the belt and its timing a conveyor layout's.
"""

from __future__ import annotations

import argparse

import probe_cli.conveyor as conveyor
import probe_cli.identify as identify
import probe_cli.options as options
import probe_cli.spatial as spatial
from planner.kinds import CONVEYOR, KINDS, PLANAR, SPATIAL, Kind, kind_of
from planner.planar.part import Part
from planner.planar.strategy import Strategy
from planner.planar.strategy import plan as plan_strategy
from planner.progress import PLAN_STAGES
from probe_cli.errors import CliError
from probe_cli.output import plan_table, report_stream, write_text
from probe_cli.parsing import new_parser, refuse_beside_plan
from probe_cli.plans import read_probe_plan
from probe_cli.progress import add_quiet, bar

__all__ = [
    "NAME",
    "HELP",
    "DESCRIPTION",
    "KINDS",
    "build",
    "add_plan_options",
    "stored_plan",
    "plan_from_args",
    "run",
]

NAME = "plan"
HELP = "compute a probing strategy"
DESCRIPTION = "Compute a probing strategy (or report a stored one, --plan)."


def add_plan_options(p: argparse.ArgumentParser, kind: Kind, stored: bool = False) -> None:
    """Every option that shapes a plan of a planar part or a mesh (shared with ``validate``).

    Parameters
    ----------
    p : argparse.ArgumentParser
    kind : Kind
        :data:`planner.kinds.PLANAR` (with ``--interior``) or
        :data:`planner.kinds.SPATIAL` (with ``--slivers``).
    stored : bool
        The command has ``--plan`` too: PART is optional.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_plan_options(p, PLANAR)
    >>> ns = p.parse_args(["star", "--max-probes", "4", "--dofs", "xy"])
    >>> ns.part, ns.max_probes, ns.dofs, ns.method, ns.sigma, ns.interior
    ('star', 4, 'xy', 'auto', Length(0.5, 'mm'), 0)
    >>> q = argparse.ArgumentParser()
    >>> add_plan_options(q, SPATIAL)
    >>> q.parse_args(["mesh:tetrahedron", "--slivers", "keep"]).slivers
    'keep'
    """
    options.add_part(p, stored)
    options.add_units(p)
    if kind is PLANAR:
        options.add_drawing(p)
    options.add_uncertainty(p)
    options.add_target(p)
    options.add_candidates(p, interior=kind is PLANAR)
    options.add_solver(p, method=True)
    options.add_dofs(
        p,
        "plan for these pose coordinates only: xy, x,theta, ... for planar parts, "
        "x,y,z,rx,ry, ... for meshes (default all); for parts whose boundary leaves a motion "
        "unobservable, such as a disc's rotation",
    )
    if kind is SPATIAL:
        options.add_slivers(p)


def build(kind: Kind) -> argparse.ArgumentParser:
    """The ``plan`` parser of one kind of part.

    Examples
    --------
    >>> args = build(PLANAR).parse_args(["t-slot", "--json", "-"])
    >>> args.part, args.json, args.plan, args.dxf
    ('t-slot', '-', None, None)
    >>> build(SPATIAL).parse_args(["mesh:tetrahedron", "--dxf", "t.dxf"])
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: unrecognized arguments: --dxf t.dxf
    """
    p = new_parser(NAME, kind, DESCRIPTION)
    if kind is CONVEYOR:
        conveyor.add_layout_options(p)
    else:
        add_plan_options(p, kind, stored=True)
    p.add_argument("--json", metavar="PATH|-", help="write the plan JSON (- for stdout)")
    p.add_argument("--plot", metavar="PNG", help="draw the strategy")
    add_quiet(p)  # a conveyor layout takes it too: one option to silence every plan
    if kind is PLANAR:
        p.add_argument(
            "--dxf",
            metavar="OUT.dxf",
            help="write the plan as a drawing: outline, a layer per beam, contacts as points",
        )
    if kind is not CONVEYOR:
        options.add_plan_file(p, "report this plan file (planar or spatial) instead of planning")
    identify.add_prior_options(p)
    return p


def stored_plan(args: argparse.Namespace, allowed: tuple[str, ...] = ()):
    """The plan ``--plan`` names (a Strategy or a SpatialStrategy), checked against PART
    when given; None without ``--plan``. Options in ``allowed`` may be given beside it.

    Parameters
    ----------
    args : argparse.Namespace
        From :func:`probe_cli.main.parse_args` (its ``stored`` is the plan, when read).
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
    >>> from probe_cli.main import parse_args
    >>> stored_plan(parse_args(["plan", "star"])) is None  # plan it afresh
    True
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = str(pathlib.Path(tmp, "tri.json"))
    ...     plan(Part.builtin("triangle"), method="greedy").save(path)
    ...     s = stored_plan(parse_args(["plan", "triangle", "--plan", path]))
    ...     try:
    ...         stored_plan(parse_args(["plan", "--plan", path, "--sigma", "1"]))
    ...     except CliError as exc:
    ...         print(exc)
    --sigma cannot be combined with --plan: the plan file sets it
    >>> type(s).__name__, s.part.name, s.count
    ('Strategy', 'triangle', 5)
    >>> stored_plan(parse_args(["plan"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: give a PART to plan, or --plan FILE
    """
    if not getattr(args, "plan", None):
        if args.part is None:
            raise CliError("give a PART to plan, or --plan FILE")
        return None
    refuse_beside_plan(args, options.PLAN_DESTS, allowed)
    s = getattr(args, "stored", None)
    if s is None:
        s = read_probe_plan(args.plan)
    if args.part is not None:
        spatial.check_plan_matches(s, args.part, **options.drawing_options(args))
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

    >>> from probe_cli.main import parse_args
    >>> args = parse_args(
    ...     ["plan", "triangle", "--units", "in", "--sigma", "20mil", "--method", "greedy"])
    >>> s = plan_from_args(args)
    >>> s.part.units, round(s.sigma, 6), round(s.eps * 25.4, 6), s.count
    ('in', 0.02, 0.025, 5)
    """
    if part is None:
        part = Part.resolve(
            args.part, getattr(args, "units", None), **options.drawing_options(args)
        )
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
    a conveyor layout (``--conveyor``) to :func:`probe_cli.conveyor.run_plan`.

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
        Options beside ``--plan`` that it sets.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from probe_cli.main import parse_args
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = pathlib.Path(tmp, "rect.json")
    ...     args = parse_args(
    ...         ["plan", "rectangle", "--method", "greedy", "--json", str(out)])
    ...     rc = run(args)
    ...     data = json.loads(out.read_text())
            part  rectangle (4 edges, R = 23.58 mm)
    ...
    >>> rc, data["schema"], len(data["probes"]), data["certified"]
    (0, 'probe-plan/2', 4, True)
    """
    if identify.wants_prior(args):
        return identify.run_global(args)
    if args.kind is CONVEYOR:
        return conveyor.run_plan(args)
    # A bar of the plan's stages on stderr (a terminal, past 2 s, not --quiet).
    with bar(args, "plan", len(PLAN_STAGES)):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    s = stored_plan(args)
    if (args.kind if s is None else kind_of(s)) is SPATIAL:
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
