"""Conveyor layouts on the command line: ``--conveyor DEG`` for ``plan``, ``validate``, ``compare``.

The part rides a belt at DEG degrees (in the part's nominal frame) past beams fixed
across it; each beam is one element of the cover with its entry, exit and inner
crossings as readings (:mod:`planner.conveyor.plan`). Timing options set eps for every
reading (:data:`planner.conveyor.beams.EPS_FORMULA`); a bare ``--eps`` still works.

``validate --conveyor`` runs the shared campaign (:func:`sim.campaign.run_campaign` on a
:class:`sim.conveyor.ConveyorWorld`): ``trials.csv``, ``summary.json``
(``probe-validate/1``), ``campaign.json`` and plots in ``--out``, resumed after an
interruption, on ``--workers`` or ``--executor dask``. Its noise is the scan timing
(``--noise uniform``, the default, reads the scans; ``adversarial`` plays the worst
timing the bound allows); it applies ``--trials``, ``--seed``, ``--bias``, ``--noise``,
``--workers``, ``--executor``, ``--dask-address``, ``--out`` and ``--json`` (and the
plan's options), and refuses by name every other option given
(:data:`VALIDATE_APPLIES`), so that none is dropped without a word; ``plan`` and
``compare`` with ``--conveyor`` likewise refuse what they do not apply (``--dxf``,
``--max-probes``, ``--k``, ...), and without ``--conveyor`` every conveyor option is
refused by name (a probe plan takes none). Timing and grids are range-checked, naming
the options, before any arithmetic (:func:`planner.conveyor.beams.resolvable_timing`,
:func:`planner.conveyor.layout.check_grid`).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from planner.conveyor.beams import (
    EPS_FORMULA,
    MAX_DEGREES,
    belt_axes,
    lateral_extent,
    resolvable_timing,
)
from planner.conveyor.compare import compare_conveyor, comparison_markdown
from planner.conveyor.io import conveyor_plan_to_json, load_conveyor_plan
from planner.conveyor.layout import check_grid
from planner.conveyor.plan import ConveyorPlan, plan_conveyor
from planner.conveyor.plot import plot_conveyor
from planner.core.displacement import motion_bound, parse_norm
from planner.planar.part import Part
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
    "given_options",
    "VALIDATE_APPLIES",
]

#: The conveyor options that shape a layout (``--speed``, ...): set by ``--plan`` when given.
CONVEYOR_DESTS = (
    "speed",
    "scan_rate",
    "jitter",
    "encoder",
    "zone",
    "min_spacing",
    "beam_cost",
    "array",
    "pitch",
    "speed_tolerance",
    "readings",
)
#: The plan options :func:`plan_from_args` passes to the conveyor planner.
_PLANNED = ("units", "sigma", "eps", "norm", "tolerance", "target_gamma", "method", "time_limit")
#: What ``validate --conveyor`` applies beside the plan's options (with ``--plan``: the
#: plan file's): every other option given is refused by name.
VALIDATE_APPLIES = (
    "conveyor",
    "plan",
    "trials",
    "seed",
    "bias",
    "noise",
    "workers",
    "executor",
    "dask_address",
    "out",
    "json",
)
# What plan --conveyor and compare --conveyor apply (the rest is refused likewise).
_PLAN_APPLIES = ("conveyor", "json", "plot", *_PLANNED, *CONVEYOR_DESTS)
_COMPARE_APPLIES = ("conveyor", "json", "seed", *_PLANNED, *CONVEYOR_DESTS)
# Why an option given to validate --conveyor is refused (others: the generic reason).
_WHY_NOT = {
    "dropout": "every scan is read; lost readings are not simulated",
    "pose": "its true poses are uniform in the sigma-ball",
    "mode": "each beam is sampled by the scans, neither swept nor binary",
    "slivers": "a belt carries planar parts, not meshes",
    "directions": "the beams cross the belt; their direction is --conveyor's",
    "interior": "the beams cross the belt; their readings are the part's crossings",
    "max_probes": "a layout is planned to --tolerance or --target-gamma",
    "dofs": "a layout bounds every pose coordinate",
    "dxf": "a layout is written by --json and drawn by --plot",
    "seed": "the layout planner takes no seed",
    "k": "the layouts are compared at the plan's beam count",
    "plot": "the comparison is a table; --json writes its rows",
}


# The timing inputs as the command line names them, for the planner's range messages.
_TIMING_FLAGS = {
    "speed": "--speed",
    "scan_rate": "--scan-rate",
    "jitter": "--jitter",
    "encoder": "--encoder",
}

_GRID_FLAGS = {"array": "--array", "pitch": "--pitch"}


def _direction(text: str) -> float:
    deg = options.finite_float(text)
    # Beyond this the angle's digits are lost to its reduction modulo a turn (1e308 ran).
    if abs(deg) > MAX_DEGREES:
        raise argparse.ArgumentTypeError(
            f"expected an angle within +-{MAX_DEGREES:g} degrees, got {text!r}"
        )
    return deg


def _zone(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO:HI, got {text!r}") from None
    if not (lo < hi) or not all(abs(v) < 1e12 for v in (lo, hi)):
        raise argparse.ArgumentTypeError(f"expected finite LO < HI, got {text!r}")
    return lo, hi


def add_conveyor_options(p: argparse.ArgumentParser) -> None:
    """The conveyor options (inactive unless ``--conveyor`` is given).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser (``plan``, ``validate`` and ``compare`` take them).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_conveyor_options(p)
    >>> ns = p.parse_args(["--conveyor", "20", "--speed", "200", "--zone=-10:10"])
    >>> ns.conveyor, ns.speed, ns.scan_rate, ns.zone, ns.readings
    (20.0, 200.0, None, [(-10.0, 10.0)], 'all')
    >>> p.parse_args([]).conveyor is None  # no --conveyor: a probe plan
    True
    >>> given_options(ns)  # what the command line gave, in its order
    ('conveyor', 'speed', 'zone')

    Without ``--conveyor`` they are refused by name (a probe plan would drop them):

    >>> from probe_cli.main import build_parser
    >>> build_parser().parse_args(["plan", "l-bracket", "--array", "8"])
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --array needs --conveyor DEG
    """
    g = p.add_argument_group("conveyor layouts (with --conveyor DEG)")
    g.add_argument(
        "--conveyor",
        type=_direction,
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
    _record_given(p)
    _refuse_without_conveyor(p)


def _refuse_without_conveyor(p: argparse.ArgumentParser) -> None:
    """Make ``p`` refuse, once parsed, a conveyor option given without ``--conveyor``.

    Without ``--conveyor`` the command makes a probe plan, which takes none of them:
    ``--speed 200`` or ``--array 8`` was silently dropped (found by review). The check
    is on the parsed options, not in an action: ``--conveyor`` may come after them.
    """
    cls = type(p)
    if getattr(cls, "_needs_conveyor", False):
        return
    if cls not in _NEEDS_CONVEYOR:

        def parse_known_args(self, args=None, namespace=None):
            ns, rest = cls.parse_known_args(self, args, namespace)
            if getattr(ns, "conveyor", None) is None:
                for dest in given_options(ns):
                    if dest in CONVEYOR_DESTS:
                        self.error(f"--{dest.replace('_', '-')} needs --conveyor DEG")
            return ns, rest

        _NEEDS_CONVEYOR[cls] = type(
            cls.__name__, (cls,), {"parse_known_args": parse_known_args, "_needs_conveyor": True}
        )
    p.__class__ = _NEEDS_CONVEYOR[cls]


# One checking subclass per parser class, as for the recording actions below.
_NEEDS_CONVEYOR: dict[type, type] = {}


def _record_given(p: argparse.ArgumentParser) -> None:
    """Make every option of ``p`` so far note its dest in ``_given`` when it is given.

    A value equal to the default cannot tell ``--noise uniform`` from no ``--noise``, and
    validate's options keep their defaults for the probe campaign; argparse calls an
    action only for an option on the command line, so the action is where to see it.
    """
    p.set_defaults(_given=())
    for action in p._actions:
        if action.option_strings and not isinstance(action, argparse._HelpAction):
            action.__class__ = _recording(type(action))


# One recording subclass per action class: argparse's isinstance checks still hold, and
# a parser built twice (plan, validate, compare each add these options) reuses it.
_RECORDING: dict[type, type] = {}


def _recording(cls: type) -> type:
    if getattr(cls, "_records_given", False):
        return cls
    if cls not in _RECORDING:

        def __call__(self, parser, namespace, values, option_string=None):
            cls.__call__(self, parser, namespace, values, option_string)
            before = getattr(namespace, "_given", ())
            if self.dest not in before:
                namespace._given = (*before, self.dest)

        _RECORDING[cls] = type(cls.__name__, (cls,), {"__call__": __call__, "_records_given": True})
    return _RECORDING[cls]


def given_options(args: argparse.Namespace) -> tuple[str, ...]:
    """The dests of the options given on the command line, in their order.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed by a parser with :func:`add_conveyor_options` (which notes them).

    Returns
    -------
    tuple of str
        Empty for a namespace made otherwise.

    Examples
    --------
    >>> from probe_cli.main import build_parser
    >>> args = build_parser().parse_args(
    ...     ["validate", "star", "--conveyor", "20", "--noise", "uniform", "--trials", "9"])
    >>> given_options(args)  # --noise uniform is the default value, and given
    ('conveyor', 'noise', 'trials')
    """
    return tuple(getattr(args, "_given", ()))


def _refuse_dropped(args: argparse.Namespace, applies: tuple[str, ...], what: str) -> None:
    """Refuse, by name, the first option given that is not in ``applies`` (else dropped)."""
    stored = bool(getattr(args, "plan", None))
    for dest in given_options(args):
        if dest in applies:
            continue
        flag = "--" + dest.replace("_", "-")
        if stored and dest in options.PLAN_DESTS + CONVEYOR_DESTS:
            raise CliError(f"{flag} cannot be combined with --plan: the plan file sets it")
        why = _WHY_NOT.get(dest, "it takes the conveyor's own settings")
        raise CliError(f"{flag} does not apply to {what} ({why})")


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
    >>> from probe_cli.main import build_parser
    >>> parse = build_parser().parse_args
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
        if args.part is not None and is_mesh(args.part):
            # A belt carries a planar section past planar beams (it said "unknown part").
            raise CliError(f"--conveyor plans planar parts; {args.part} is a mesh")
        part = Part.resolve(args.part, getattr(args, "units", None))
    eps_default = getattr(args, "_eps_default", None)
    timed = args.speed is not None and args.scan_rate is not None
    eps = None if timed and (args.eps is None or args.eps is eps_default) else args.eps
    args.eps = eps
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


def table(plan: ConveyorPlan) -> str:
    """The summary table of a conveyor plan.

    Parameters
    ----------
    plan : ConveyorPlan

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
            f"{plan.direction_deg:g} deg, {_timing_text(t, u)}",
        ),
        ("eps", f"{plan.eps:.6g} {u}  ({EPS_FORMULA})"),
        ("beams", f"{len(plan.beams)} ({len(plan.probes)} readings), cost {plan.cost:g}"),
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

    Raises
    ------
    CliError
        An option given that a layout does not take (``--dxf``, ``--max-probes``, ...).

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from probe_cli.main import build_parser
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = pathlib.Path(tmp, "belt.json")
    ...     args = build_parser().parse_args(
    ...         ["plan", "rectangle", "--conveyor", "20", "--sigma", "0.3", "--speed", "200",
    ...          "--scan-rate", "1000", "--json", str(out)])
    ...     rc = run_plan(args)
    ...     data = json.loads(out.read_text())
            part  rectangle (R = 23.58 mm)
    ...
    >>> rc, data["schema"], len(data["beams"]), data["conveyor"]["speed"]
    (0, 'probe-plan-conveyor/1', 2, 200.0)
    """
    _refuse_dropped(args, _PLAN_APPLIES, "--conveyor plans")
    plan = plan_from_args(args)
    out = report_stream(args.json)
    print(table(plan), file=out)
    write_text(conveyor_plan_to_json(plan), args.json)
    if args.plot:
        plot_conveyor(plan, args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0


def run_validate(args: argparse.Namespace) -> int:
    """``probe validate PART --conveyor DEG``: quantised pybullet passes, held to the bound.

    Options the passes do not apply are refused by name first (:data:`VALIDATE_APPLIES`);
    then the campaign runs as every validation does
    (:func:`probe_cli.commands.validate.validate`), into ``--out``: ``plan.json``,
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
        An option given that the conveyor validation does not apply (a ``--noise``
        other than uniform or adversarial, a bias beside adversarial noise), a plan
        option or conveyor option beside ``--plan``, a PART or ``--conveyor DEG`` that
        is not the stored plan's, or a bias beyond the part's radius.
    sim.errors.SimError
        An ``--out`` holding trials of another plan, world or settings.

    Examples
    --------
    A stored layout (``probe plan ... --conveyor 20 --json belt.json``), 5 passes:

    >>> import contextlib, io, pathlib, tempfile
    >>> from planner import Part
    >>> from planner.conveyor.io import conveyor_plan_to_json
    >>> from probe_cli.main import build_parser
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> text = io.StringIO()
    >>> with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(text):
    ...     path = pathlib.Path(tmp, "belt.json")
    ...     _ = path.write_text(conveyor_plan_to_json(plan))
    ...     args = build_parser().parse_args(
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
    held to bound 0.2... mm: the certificate at eps_used 0.11... mm = the plan's eps 0.1 mm + ...

    An option the passes would drop is refused before anything runs:

    >>> run_validate(build_parser().parse_args(
    ...     ["validate", "rectangle", "--conveyor", "20", "--noise", "none"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --noise none does not apply to --conveyor validation (its \
reading errors are the scan timing: uniform reads the scans, adversarial the worst timing \
the bound allows)
    """
    from probe_cli.commands.validate import exit_code, summary_table, validate
    from sim.conveyor import NOISE_KINDS, ConveyorWorld

    applies = VALIDATE_APPLIES if args.plan else VALIDATE_APPLIES + _PLANNED + CONVEYOR_DESTS
    _refuse_dropped(args, applies, "--conveyor validation")
    if args.noise not in NOISE_KINDS:
        raise CliError(
            f"--noise {args.noise} does not apply to --conveyor validation (its reading "
            "errors are the scan timing: uniform reads the scans, adversarial the worst "
            "timing the bound allows)"
        )
    if args.noise == "adversarial" and "bias" in given_options(args):
        raise CliError("--noise adversarial takes no --bias: it is the worst case")
    if args.plan:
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
    print(summary_table(summary), file=out)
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
    if is_mesh(args.part):
        raise CliError(f"--conveyor plans planar parts; {args.part} is a mesh")
    part = Part.resolve(args.part, plan.part.units)
    a, b = plan.part.vertices, part.vertices
    if a.shape != b.shape or abs(a - b).max() > 1e-9 * plan.part.radius:
        raise CliError(
            f"the plan was made for part {plan.part.name!r} ({plan.part.n_edges} edges), "
            f"not for {part.name!r} ({part.n_edges} edges)"
        )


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

    Raises
    ------
    CliError
        An option given that the comparison does not apply (``--k``, ``--plot``, ...).

    Examples
    --------
    >>> import contextlib, io
    >>> from probe_cli.main import build_parser
    >>> args = build_parser().parse_args(
    ...     ["compare", "rectangle", "--conveyor", "20", "--sigma", "0.3", "--speed", "200",
    ...      "--scan-rate", "1000"])
    >>> text = io.StringIO()
    >>> with contextlib.redirect_stdout(text):
    ...     rc = run_compare(args)
    >>> lines = text.getvalue().splitlines()
    >>> rc, lines[0]
    (0, '| layout | beams | cost | Gamma | reaches target | pitch |')
    >>> [line.split(" | ")[0] for line in lines[2:]]
    ['| planner', '| uniform', '| uniform-same-pitch', '| skew', '| random']
    """
    _refuse_dropped(args, _COMPARE_APPLIES, "--conveyor comparisons")
    plan = plan_from_args(args)
    rows = compare_conveyor(plan, seed=args.seed)
    out = report_stream(args.json)
    print(comparison_markdown(rows), file=out)
    write_text(json.dumps(rows, indent=1, allow_nan=False), args.json)
    return 0
