"""Conveyor layouts on the command line: ``--conveyor DEG`` for ``plan``, ``validate``, ``compare``.

The part rides a belt at DEG degrees (in the part's nominal frame) past beams fixed
across it; each beam is one element of the cover with its entry, exit and inner
crossings as readings (:mod:`planner.conveyor.plan`). Timing options set eps for every
reading (:data:`planner.conveyor.beams.EPS_FORMULA`); a bare ``--eps`` still works.

``validate --conveyor`` runs the shared campaign (:func:`sim.campaigns.campaign.run_campaign` on a
:class:`sim.physics.conveyor.ConveyorWorld`): ``trials.csv``, ``summary.json``
(``probe-validate/1``), ``campaign.json`` and plots in ``--out``, resumed after an
interruption, on ``--workers`` or ``--executor dask``. Its noise is the scan timing
(``--noise uniform``, the default, reads the scans; ``adversarial`` plays the worst
timing the bound allows). A conveyor layout has a parser of its own for each command
(:mod:`probe_cli.parsing`), made of the options it applies: any other (``--dxf``,
``--max-probes``, ``--k``, ``--pose``, ...) is refused by argparse, and without
``--conveyor`` the conveyor options are not in the parser at all. Timing and grids are
range-checked, naming the options, before any arithmetic
(:func:`planner.conveyor.beams.resolvable_timing`,
:func:`planner.conveyor.layout.check_grid`).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import probe_cli.options as options
from planner.conveyor.beams import EPS_FORMULA, belt_axes, lateral_extent, resolvable_timing
from planner.conveyor.compare import compare_conveyor, comparison_markdown
from planner.conveyor.io import conveyor_plan_to_json, load_conveyor_plan
from planner.conveyor.layout import check_grid
from planner.conveyor.plan import ConveyorPlan, plan_conveyor
from planner.core.displacement import motion_bound, parse_norm
from planner.errors import PlanError
from planner.kinds import SPATIAL
from planner.planar.matching import check_same_part, min_incidence
from planner.planar.part import Part
from planner.plans.schema import STORED_NOTE
from probe_cli.campaign import exit_code, summary_table, validate
from probe_cli.errors import CliError
from probe_cli.output import method_label, report_stream, strict_json, write_text
from probe_cli.parsing import part_kind, refuse_beside_plan
from sim.physics.conveyor import ConveyorWorld

__all__ = [
    "add_layout_options",
    "plan_from_args",
    "table",
    "run_plan",
    "run_validate",
    "run_compare",
]

# The timing inputs as the command line names them, for the planner's range messages.
_TIMING_FLAGS = {
    "speed": "--speed",
    "scan_rate": "--scan-rate",
    "jitter": "--jitter",
    "encoder": "--encoder",
}

_GRID_FLAGS = {"array": "--array", "pitch": "--pitch"}


def add_layout_options(p: argparse.ArgumentParser, stored: bool = False) -> None:
    """Every option that shapes a layout: PART, its units, sigma and eps, the target, the
    cover's solver and the belt (``plan`` and ``validate`` with ``--conveyor``).

    Parameters
    ----------
    p : argparse.ArgumentParser
    stored : bool
        The command has ``--plan`` too (``validate``): PART is optional.

    Examples
    --------
    >>> p = argparse.ArgumentParser(exit_on_error=False)
    >>> add_layout_options(p)
    >>> ns = p.parse_args(["star", "--conveyor", "20", "--tolerance", "0.2"])
    >>> ns.part, ns.conveyor, ns.tolerance, ns.method, ns.jitter
    ('star', 20.0, 0.2, 'auto', 0.0)
    >>> p.parse_known_args(["star", "--conveyor", "20", "--max-probes", "3"])[1]
    ['--max-probes', '3']
    """
    options.add_part(p, stored)
    options.add_units(p)
    options.add_drawing(p)
    options.add_uncertainty(p)
    options.add_target(p, max_probes=False)
    options.add_solver(p, method=True, seed=False)
    options.add_conveyor_options(p)


def plan_from_args(args: argparse.Namespace, part: Part | None = None) -> ConveyorPlan:
    """Plan the layout the parsed options describe.

    With ``--speed`` and ``--scan-rate`` eps comes from the timing unless ``--eps`` is
    given; without them ``--eps`` (or its default) is used.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``plan``, ``validate`` or ``compare`` options with ``--conveyor``.
    part : Part, optional
        The part, if already resolved (else ``args.part`` is).

    Returns
    -------
    ConveyorPlan

    Raises
    ------
    CliError
        ``--array`` without ``--pitch`` (or the reverse), or a mesh part.
    planner.errors.PlanError
        Timing or a grid out of range for the part, naming the options (a speed whose
        eps is more than the part's radius, a grid far wider than the part, ...).

    Examples
    --------
    >>> from probe_cli.main import parse_args as parse
    >>> args = parse(["plan", "rectangle", "--conveyor", "20", "--sigma", "0.3",
    ...               "--speed", "200", "--scan-rate", "1000"])
    >>> plan = plan_from_args(args)
    >>> round(plan.eps, 6), plan.count, bool(plan.gamma <= plan.target_gamma)
    (0.1, 2, True)
    >>> plan_from_args(parse(["plan", "mesh:tetrahedron", "--conveyor", "20"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --conveyor plans planar parts; mesh:tetrahedron is a mesh
    """
    if (args.array is None) != (args.pitch is None):
        raise CliError("--array and --pitch go together")
    if part is None:
        if args.part is not None and part_kind(args.part) is SPATIAL:
            # A belt carries a planar section past planar beams (it said "unknown part").
            raise CliError(f"--conveyor plans planar parts; {args.part} is a mesh")
        part = Part.resolve(
            args.part, getattr(args, "units", None), **options.drawing_options(args)
        )
    timed = args.speed is not None and args.scan_rate is not None
    if timed and "eps" not in getattr(args, "given", ()):
        args.eps = None  # the timing sets it
    options.resolve_lengths(args, part.units)
    if timed:
        # The planner checks the same, naming its parameters: here the options are named.
        resolvable_timing(
            args.speed, args.scan_rate, args.jitter, args.encoder, part.radius, part.units,
            args.speed_tolerance, args.eps is None, names=_TIMING_FLAGS,
        )  # fmt: skip
    if args.array is not None:
        # As the planner will, before any beam is computed, naming the options.
        extent = lateral_extent(part, belt_axes(args.conveyor)[1])
        h = motion_bound(args.sigma, parse_norm(args.norm))
        check_grid(args.array, args.pitch, extent, h, names=_GRID_FLAGS, units=part.units)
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


def table(plan: ConveyorPlan, eps_given: bool = True) -> str:
    """The summary table of a conveyor plan.

    Parameters
    ----------
    plan : ConveyorPlan
    eps_given : bool
        A plan without timing: whether ``--eps`` gave its eps (else it is the default).

    Returns
    -------
    str
        One row per setting and result, then one row per beam (offset, readings).

    Examples
    --------
    >>> from planner import Part
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> lines = table(plan).splitlines()
    >>> for line in lines[:2]:
    ...     print(line)
            part  rectangle (R = 23.58 mm)
            belt  20 deg, speed 200 mm/s, scan 1000 Hz, jitter 0 s
    >>> for line in lines[-3:]:
    ...     print(line)
     beam       offset  readings
        0     -12.8247         2
        1      18.2148         2
    """
    u = plan.part.units
    t = plan.timing
    certified = plan.gamma_certified
    cert = "none" if certified is None or certified == float("inf") else f"{certified:.6g} {u}"
    rows = [
        ("part", f"{plan.part.name} (R = {plan.part.radius:.4g} {u})"),
        (
            "belt",
            f"{plan.direction_deg:g} deg, {_timing_text(t, u, eps_given)}",
        ),
        # Given directly, eps comes from no timing: the formula would say it did.
        (
            "eps",
            f"{plan.eps:.6g} {u}"
            + (
                f"  ({'given' if eps_given else 'default'})"
                if t.get("speed") is None
                else f"  ({EPS_FORMULA})"
            ),
        ),
        ("beams", f"{len(plan.beams)} ({len(plan.probes)} readings), cost {plan.cost:g}"),
        ("Gamma", f"{plan.gamma:.6g} {u}"),
        ("Gamma_all", f"{plan.gamma_all:.6g} {u}"),
        ("certified", cert),
        ("method", method_label(plan)),
    ]
    lines = [f"{k:>12}  {v}" for k, v in rows]
    lines += ["", f"{'beam':>5} {'offset':>12} {'readings':>9}"]
    for i, b in enumerate(plan.beams):
        lines.append(f"{i:>5} {b['offset']:>12.4f} {len(b['readings']):>9}")
    return "\n".join(lines)


def _timing_text(t: dict, units: str, eps_given: bool = True) -> str:
    if t.get("speed") is None:
        # Not "no timing": the eps came from --eps (or is the default), not from a belt.
        return "eps given" if eps_given else "the default eps (--eps, or --speed and --scan-rate)"
    return f"speed {t['speed']:g} {units}/s, scan {t['scan_rate']:g} Hz, jitter {t['jitter']:g} s"


def run_plan(args: argparse.Namespace) -> int:
    """``probe plan PART --conveyor DEG``: plan the layout, print its table, write JSON
    (``probe-plan-conveyor/1``) and a plot when asked.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``plan`` options.

    Returns
    -------
    int
        0.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from probe_cli.main import parse_args
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = pathlib.Path(tmp, "belt.json")
    ...     args = parse_args(
    ...         ["plan", "rectangle", "--conveyor", "20", "--sigma", "0.3", "--speed", "200",
    ...          "--scan-rate", "1000", "--json", str(out)])
    ...     rc = run_plan(args)
    ...     data = json.loads(out.read_text())
            part  rectangle (R = 23.58 mm)
    ...
    >>> rc, data["schema"], len(data["beams"]), data["conveyor"]["speed"]
    (0, 'probe-plan-conveyor/1', 2, 200.0)
    """
    plan = plan_from_args(args)
    out = report_stream(args.json)
    print(table(plan, "eps" in getattr(args, "given", ("eps",))), file=out)
    write_text(conveyor_plan_to_json(plan), args.json)
    if args.plot:
        from planner.conveyor.plot import plot_conveyor  # matplotlib: only when drawing

        plot_conveyor(plan, args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0


def run_validate(args: argparse.Namespace) -> int:
    """``probe validate PART --conveyor DEG``: quantised pybullet passes, held to the bound.

    The campaign runs as every validation does (:func:`probe_cli.campaign.validate`),
    into ``--out``: ``plan.json``,
    ``campaign.json``, ``trials.csv``, ``summary.json`` and plots; an interrupted run
    started again with the same command runs only the trials missing.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``validate`` options (``--plan`` reads a stored conveyor plan).

    Returns
    -------
    int
        0 every trial within the certified bound, 1 a violation, 3 no certificate.

    Raises
    ------
    CliError
        A bias beside adversarial noise, a plan option or conveyor option beside
        ``--plan``, a PART or ``--conveyor DEG`` that is not the stored plan's, or a
        bias beyond the part's radius.
    sim.errors.SimError
        An ``--out`` holding trials of another plan, world or settings.

    Examples
    --------
    A stored layout (``probe plan ... --conveyor 20 --json belt.json``), 5 passes:

    >>> import contextlib, io, pathlib, tempfile
    >>> from planner import Part
    >>> from planner.conveyor.io import conveyor_plan_to_json
    >>> from probe_cli.main import parse_args
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> text = io.StringIO()
    >>> with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(text):
    ...     path = pathlib.Path(tmp, "belt.json")
    ...     _ = path.write_text(conveyor_plan_to_json(plan))
    ...     args = parse_args(
    ...         ["validate", "--plan", str(path), "--conveyor", "20", "--trials", "5",
    ...          "--out", str(pathlib.Path(tmp, "v"))])
    ...     rc = run_validate(args)
    ...     written = sorted(p.name for p in pathlib.Path(tmp, "v").iterdir())
    >>> lines = text.getvalue().splitlines()
    >>> rows = dict(line.split(None, 1) for line in lines if line[:1] == " " and "  " in line)
    >>> rc, rows["trials"], rows["violations"], rows["mismatched"], written[:4]
    (0, '5', '0', '0', ['campaign.json', 'error_in_s.png', 'plan.json', 'plan.png'])
    >>> written[4:]
    ['ratio_hist.png', 'summary.json', 'trials.csv']
    >>> print([line for line in lines if line.startswith("held")][0])  # doctest: +ELLIPSIS
    held to bound 0.2... mm: the certificate at eps_used 0.1... mm = the plan's eps 0.1 mm + ...

    An option given beside ``--plan`` that the plan file sets is refused before
    anything runs:

    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp, "belt.json")
    ...     _ = path.write_text(conveyor_plan_to_json(plan))
    ...     run_validate(parse_args(
    ...         ["validate", "--plan", str(path), "--conveyor", "20", "--speed", "100"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --speed cannot be combined with --plan: the plan file sets it
    """
    if args.noise == "adversarial" and "bias" in args.given:
        raise CliError("--noise adversarial takes no --bias: it is the worst case")
    if args.plan:
        refuse_beside_plan(args, options.PLAN_DESTS + options.CONVEYOR_DESTS)
        plan = load_conveyor_plan(args.plan)
        _check_stored(plan, args)
    else:
        plan = plan_from_args(args)
    bias = _bias(args, plan.part)
    world = ConveyorWorld(plan)
    out_dir = Path(args.out)
    summary = validate(
        world, out_dir, args.trials, args.seed, args.noise, bias, mode=world.modes[0],
        workers=args.workers, executor=args.executor, address=args.dask_address,
    )  # fmt: skip
    out = report_stream(args.json)
    print(table(world.plan), file=out)
    print(summary_table(summary, plan.part.units), file=out)
    for k in _SUMMARY_KEYS:
        v = summary[k]
        text = "none" if v is None else (f"{v:.6g}" if isinstance(v, float) else str(v))
        print(f"{k:>20}  {text}", file=out)
    print(_bound_line(world.plan, world), file=out)
    print(f"wrote {out_dir}/plan.json, trials.csv, summary.json and plots", file=out)
    write_text(json.dumps(summary, indent=1, allow_nan=False), args.json)
    return exit_code(summary)


# The conveyor's summary keys printed beside the shared table's.
_SUMMARY_KEYS = (
    "mismatched",
    "max_error",
    "max_reading_error",
    "bound",
    "eps",
    "eps_used",
    "ray_slack",
    "bias",
    "noise",
)


def _check_stored(plan: ConveyorPlan, args: argparse.Namespace) -> None:
    """Refuse a PART or a ``--conveyor DEG`` other than the stored plan's (else dropped)."""
    turn = (args.conveyor - plan.direction_deg + 180.0) % 360.0 - 180.0
    if abs(turn) > 1e-9:
        raise CliError(
            f"--conveyor {args.conveyor:g} is not the plan file's belt "
            f"({plan.direction_deg:g} deg): give its direction, or plan afresh"
        )
    if args.part is None:
        return
    if part_kind(args.part) is SPATIAL:
        raise CliError(f"--conveyor plans planar parts; {args.part} is a mesh")
    part = Part.resolve(args.part, plan.part.units, **options.drawing_options(args))
    # The part as well as the belt: its polygon, and its lines and arcs where the layout
    # holds them (a layout planned on the chord polygon has lines only: its model is
    # the polygon, and the part's arcs are not what it was proven on).
    try:
        features = plan.part.has_arcs or not part.has_arcs
        incidence = min_incidence(plan.probes)
        check_same_part(plan.part, part, plan.eps, features, incidence)
    except PlanError as exc:
        raise CliError(str(exc)) from None
    plan.notes = [*part.notes, *(n for n in plan.notes if not n.startswith(STORED_NOTE))]


def _bias(args: argparse.Namespace, part: Part) -> float:
    bias = args.bias
    if hasattr(bias, "in_units"):  # a length with its unit (``--bias 1mil``)
        bias = bias.in_units(part.units)
    # As probe validate refuses it: a bias beyond the radius moves readings off the part.
    if abs(bias) > part.radius:
        raise CliError(
            f"--bias {bias:g} is larger than the part's radius ({part.radius:.4g} {part.units})"
        )
    return float(bias)


def _bound_line(plan: ConveyorPlan, result) -> str:
    """Which bound the passes were held to, and why it is not the plan's ``certified``."""
    u = plan.part.units
    eps = (
        f"eps_used {result.eps_used:.6g} {u} = the plan's eps {plan.eps:.6g} {u} + "
        f"Bullet's ray slack {result.eps_used - plan.eps:.3g} {u}"
    )
    if not math.isfinite(result.bound):
        return f"no finite bound at {eps}: errors are reported with no bound to hold them to"
    return (
        f"held to bound {result.bound:.6g} {u}: the certificate at {eps} "
        f"(the plan's 'certified' is at its eps)"
    )


def run_compare(args: argparse.Namespace) -> int:
    """``probe compare PART --conveyor DEG``: the layout against uniform, skew and random.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``compare`` options.

    Returns
    -------
    int
        0 (a Markdown table on stdout, JSON rows where ``--json`` says).

    Examples
    --------
    >>> import contextlib, io
    >>> from probe_cli.main import parse_args
    >>> args = parse_args(
    ...     ["compare", "rectangle", "--conveyor", "20", "--sigma", "0.3", "--speed", "200",
    ...      "--scan-rate", "1000"])
    >>> text = io.StringIO()
    >>> with contextlib.redirect_stdout(text):
    ...     rc = run_compare(args)
    >>> lines = text.getvalue().splitlines()
    >>> rc, lines[0]
    (0, '| layout | beams | cost | Gamma (mm) | reaches target | pitch (mm) |')
    >>> [line.split(" | ")[0] for line in lines[2:]]
    ['| planner', '| uniform', '| uniform-same-pitch', '| skew', '| random']
    """
    plan = plan_from_args(args)
    rows = compare_conveyor(plan, seed=args.seed)
    out = report_stream(args.json)
    print(comparison_markdown(rows, plan.part.units), file=out)
    # An unbounded layout's Gamma is inf: null in the JSON (strict JSON has no inf).
    write_text(json.dumps(strict_json(rows), indent=1, allow_nan=False), args.json)
    return 0
