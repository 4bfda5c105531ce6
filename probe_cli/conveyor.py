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
    """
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

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``validate`` options (``--plan`` reads a stored conveyor plan).

    Returns
    -------
    int
        0 every trial within the certified bound, 1 a violation, 3 no certificate.

    Examples
    --------
    A stored layout (``probe plan ... --conveyor 20 --json belt.json``), 5 passes:

    >>> import contextlib, io, pathlib, tempfile
    >>> from planner import Part
    >>> from planner.conveyor_io import conveyor_plan_to_json
    >>> from probe_cli.main import build_parser
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> text = io.StringIO()
    >>> with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(text):
    ...     path = pathlib.Path(tmp, "belt.json")
    ...     _ = path.write_text(conveyor_plan_to_json(plan))
    ...     args = build_parser().parse_args(
    ...         ["validate", "--plan", str(path), "--conveyor", "20", "--trials", "5"])
    ...     rc = run_validate(args)
    >>> rows = dict(line.split(None, 1) for line in text.getvalue().splitlines()[-10:])
    >>> rc, rows["trials"], rows["violations"], rows["certified"]
    (0, '5', '0', 'True')
    """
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
    plan = plan_from_args(args)
    rows = compare_conveyor(plan, seed=args.seed)
    out = report_stream(args.json)
    print(comparison_markdown(rows), file=out)
    write_text(json.dumps(rows, indent=1, allow_nan=False), args.json)
    return 0
