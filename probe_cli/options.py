"""Argument types and the option groups the subcommands' parsers are built from.

Every number is checked for finiteness and range while parsing, so no NaN, inf or
negative value reaches the arithmetic (and no numpy warning reaches the user). Each
kind of part has a parser of its own (:mod:`probe_cli.parsing`), made of the groups
here that apply to it: an option a kind does not take is not in its parser, and
argparse refuses it.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from planner.conveyor.beams import MAX_DEGREES
from planner.core.displacement import NORMS
from planner.core.units import Length, parse_length
from planner.cover import METHODS
from planner.defaults import (
    DEFAULT_EPS,
    DEFAULT_METHOD,
    DEFAULT_NORM,
    DEFAULT_SIGMA,
    DEFAULT_TIME_LIMIT,
    DEFAULT_TOLERANCE,
)
from probe_cli.inputs import part_help  # every input PART can be, from the suffix registry

__all__ = [
    "positive_float",
    "nonnegative_float",
    "finite_float",
    "probability",
    "positive_int",
    "trial_count",
    "MAX_TRIALS",
    "nonnegative_int",
    "int_list",
    "positive_length",
    "nonnegative_length",
    "finite_length",
    "resolve_lengths",
    "LENGTH_DESTS",
    "add_part",
    "add_drawing",
    "drawing_options",
    "add_plan_file",
    "add_uncertainty",
    "add_units",
    "add_candidates",
    "add_target",
    "add_solver",
    "add_dofs",
    "add_slivers",
    "add_conveyor_options",
    "PLAN_DESTS",
    "CONVEYOR_DESTS",
]


def _number(kind: str, ok: Callable[[float], bool]) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value) or not ok(value):
            raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}")
        return value

    parse.__name__ = kind  # argparse names the type in its messages
    return parse


#: A finite number > 0.
positive_float = _number("a positive number", lambda v: v > 0)
#: A finite number >= 0.
nonnegative_float = _number("a number >= 0", lambda v: v >= 0)
#: Any finite number.
finite_float = _number("a finite number", lambda v: True)
#: A number in [0, 1).
probability = _number("a probability in [0, 1)", lambda v: 0 <= v < 1)

# The argument types are closures made by a factory: their docstrings are set here, one
# per type, so that each names its own range and runs its own examples.
positive_float.__doc__ = """A finite number > 0, from its text (an argparse ``type``).

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, not finite, or not positive (argparse prints it in one line).

    Examples
    --------
    >>> positive_float("0.5"), positive_float("1e3")
    (0.5, 1000.0)
    >>> positive_float("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a positive number, got '0'
    >>> positive_float("nan")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a positive number, got 'nan'
    """
nonnegative_float.__doc__ = """A finite number >= 0, from its text (an argparse ``type``).

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, not finite, or negative.

    Examples
    --------
    >>> nonnegative_float("0"), nonnegative_float("0.1")
    (0.0, 0.1)
    >>> nonnegative_float("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a number >= 0, got '-1'
    """
finite_float.__doc__ = """Any finite number, from its text (an argparse ``type``).

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, or infinite or NaN.

    Examples
    --------
    >>> finite_float("-2.5")
    -2.5
    >>> finite_float("inf")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a finite number, got 'inf'
    >>> finite_float("abc")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a number, got 'abc'
    """
probability.__doc__ = """A number in [0, 1), from its text (an argparse ``type``; ``--dropout``).

    1 is refused: a reading lost with certainty leaves nothing to validate.

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, or outside [0, 1).

    Examples
    --------
    >>> probability("0"), probability("0.25")
    (0.0, 0.25)
    >>> probability("1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a probability in [0, 1), got '1'
    """


def _length(kind: str, ok: Callable[[float], bool]) -> Callable[[str], Length]:
    def parse(text: str) -> Length:
        try:
            value = parse_length(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        if not ok(float(value)):
            raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}")
        return value

    parse.__name__ = kind
    return parse


#: A length > 0 with an optional unit (``0.5mm``, ``0.02in``, ``20mil``; bare: part units).
positive_length = _length("a positive length", lambda v: v > 0)
#: A length >= 0 with an optional unit.
nonnegative_length = _length("a length >= 0", lambda v: v >= 0)
#: Any finite length with an optional unit (an offset such as ``--bias 1mil``).
finite_length = _length("a finite length", lambda v: True)

positive_length.__doc__ = """A length > 0 with an optional unit (an argparse ``type``).

    Returns
    -------
    planner.core.units.Length
        The value and its unit (None for a bare number: the part's units), converted
        by :func:`resolve_lengths` once the part's units are known.

    Raises
    ------
    argparse.ArgumentTypeError
        Not a length, an unknown unit, or not positive.

    Examples
    --------
    >>> positive_length("0.5mm"), positive_length("20mil"), positive_length("3")
    (Length(0.5, 'mm'), Length(20.0, 'mil'), Length(3.0, None))
    >>> round(positive_length("20mil").in_units("mm"), 6)
    0.508
    >>> positive_length("0in")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a positive length, got '0in'
    >>> positive_length("1 furlong")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: unknown length unit 'furlong' in '1 furlong'
    """
nonnegative_length.__doc__ = """A length >= 0 with an optional unit (an argparse ``type``).

    Returns
    -------
    planner.core.units.Length

    Raises
    ------
    argparse.ArgumentTypeError
        Not a length, an unknown unit, or negative.

    Examples
    --------
    >>> nonnegative_length("0in")
    Length(0.0, 'in')
    >>> nonnegative_length("-1mm")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a length >= 0, got '-1mm'
    """
finite_length.__doc__ = """Any finite length, unit optional (an argparse ``type``: ``--bias``).

    Returns
    -------
    planner.core.units.Length

    Raises
    ------
    argparse.ArgumentTypeError
        Not a finite length, or an unknown unit.

    Examples
    --------
    >>> finite_length("-1mil")
    Length(-1.0, 'mil')
    >>> round(finite_length("-1mil").in_units("mm"), 6)
    -0.0254
    """

#: Options holding lengths, resolved into the part's units by :func:`resolve_lengths`.
LENGTH_DESTS = ("sigma", "eps", "target_gamma")


def resolve_lengths(
    args: argparse.Namespace, units: str, dests: tuple[str, ...] = LENGTH_DESTS
) -> None:
    """Replace each :class:`~planner.core.units.Length` option by its value in ``units``.

    Examples
    --------
    >>> ns = argparse.Namespace(sigma=Length(0.5, "mm"), eps=Length(1.0), target_gamma=None)
    >>> resolve_lengths(ns, "in")
    >>> round(ns.sigma, 6), ns.eps, ns.target_gamma
    (0.019685, 1.0, None)
    """
    for dest in dests:
        value = getattr(args, dest, None)
        if isinstance(value, Length):
            setattr(args, dest, value.in_units(units))


def _integer(kind: str, lowest: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < lowest:
            raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}")
        return value

    parse.__name__ = kind
    return parse


#: An integer >= 1.
positive_int = _integer("an integer >= 1", 1)
positive_int.__doc__ = """An integer >= 1, from its text (an argparse ``type``).

    Raises
    ------
    argparse.ArgumentTypeError
        Not an integer (``2.5`` included), or below 1.

    Examples
    --------
    >>> positive_int("3")
    3
    >>> positive_int("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected an integer >= 1, got '0'
    >>> positive_int("2.5")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected an integer, got '2.5'
    """

#: Most trials one campaign may ask for (its resume state is 8 bytes a trial).
MAX_TRIALS = 100_000_000


def trial_count(text: str) -> int:
    """A number of trials: an integer from 1 to :data:`MAX_TRIALS`.

    Examples
    --------
    >>> trial_count("2000")
    2000
    """
    value = positive_int(text)
    if value > MAX_TRIALS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_TRIALS:,} trials, got {text!r}")
    return value


#: An integer >= 0.
nonnegative_int = _integer("an integer >= 0", 0)
nonnegative_int.__doc__ = """An integer >= 0, from its text (an argparse ``type``).

    Raises
    ------
    argparse.ArgumentTypeError
        Not an integer, or negative.

    Examples
    --------
    >>> nonnegative_int("0")
    0
    >>> nonnegative_int("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected an integer >= 0, got '-1'
    """


def int_list(text: str) -> list[int]:
    """Comma-separated positive integers, e.g. ``3,4,6,8``.

    Examples
    --------
    >>> int_list("3, 4,6")
    [3, 4, 6]
    """
    items = [t.strip() for t in text.split(",") if t.strip()]
    try:
        values = [int(t) for t in items]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integers like 3,4,6,8, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers like 3,4,6,8, got {text!r}")
    return values


def add_part(p: argparse.ArgumentParser, stored: bool = False) -> None:
    """The positional PART: a file or a built-in name.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    stored : bool
        The parser has ``--plan`` (:func:`add_plan_file`): PART is optional beside it,
        since the plan file holds its part.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_part(p)
    >>> p.parse_args(["t-slot"]).part
    't-slot'
    >>> q = argparse.ArgumentParser()
    >>> add_part(q, stored=True)
    >>> q.parse_args([]).part is None
    True
    """
    if stored:
        p.add_argument("part", nargs="?", help=part_help(stored=True))
    else:
        p.add_argument("part", help=part_help())


def add_drawing(p: argparse.ArgumentParser) -> None:
    """``--layout NAME`` and ``--loop N``: which layout and outline of a drawing to read.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_drawing(p)
    >>> ns = p.parse_args(["--layout", "Sheet1", "--loop", "2"])
    >>> drawing_options(ns)
    {'layout': 'Sheet1', 'loop': 2}
    """
    g = p.add_argument_group("drawings (.dxf, .svg)")
    g.add_argument(
        "--layout",
        metavar="NAME",
        help="the DXF layout to read (default model space; if that is empty, the paper-space "
        "layout holding geometry, as SolidWorks prints it)",
    )
    g.add_argument(
        "--loop",
        type=positive_int,
        metavar="N",
        help="which outline of the drawing to take, numbered by area from 1, the largest "
        "(default); a note names outlines tied for the largest",
    )


def drawing_options(args: argparse.Namespace) -> dict:
    """The ``layout`` and ``loop`` a command line gives, for ``Part.resolve``.

    Examples
    --------
    >>> drawing_options(argparse.Namespace())
    {'layout': None, 'loop': None}
    """
    return {"layout": getattr(args, "layout", None), "loop": getattr(args, "loop", None)}


def add_plan_file(p: argparse.ArgumentParser, help: str) -> None:
    """``--plan FILE``: a stored plan instead of planning (PART then optional).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_plan_file(p, "read this plan")
    >>> p.parse_args(["--plan", "tslot.json"]).plan
    'tslot.json'
    """
    p.add_argument("--plan", metavar="PLAN.json", help=help)


def add_units(p: argparse.ArgumentParser) -> None:
    """``--units``: convert the part into a unit (or give an undeclared drawing's unit).

    Parameters
    ----------
    p : argparse.ArgumentParser

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_units(p)
    >>> p.parse_args([]).units, p.parse_args(["--units", "in"]).units
    (None, 'in')
    """
    p.add_argument(
        "--units",
        help="the part's unit: a file that declares units is converted into it, one that "
        "does not (a DXF with $INSUNITS 0) is read in it; built-ins are in mm",
    )


def add_uncertainty(p: argparse.ArgumentParser) -> None:
    """``--sigma``, ``--eps`` and ``--norm``, at the planner's defaults.

    Whether one was given, rather than left at its default, is the parsed namespace's
    ``given`` (:func:`probe_cli.parsing.parse_args`): a timed conveyor takes eps from
    its timing unless ``--eps`` is given.

    Parameters
    ----------
    p : argparse.ArgumentParser

    Examples
    --------
    Lengths stay :class:`~planner.core.units.Length` until the part's units are known:

    >>> p = argparse.ArgumentParser()
    >>> add_uncertainty(p)
    >>> ns = p.parse_args(["--sigma", "20mil"])
    >>> ns.sigma, ns.eps, ns.norm
    (Length(20.0, 'mil'), Length(0.025, 'mm'), '2')
    >>> resolve_lengths(ns, "mm")
    >>> round(ns.sigma, 6), ns.eps
    (0.508, 0.025)
    """
    p.add_argument(
        "--sigma",
        type=positive_length,
        default=Length(DEFAULT_SIGMA, "mm"),
        help=f"pose uncertainty, e.g. 0.5mm or 0.02in; bare numbers in the part's units "
        f"(default {DEFAULT_SIGMA} mm, converted)",
    )
    p.add_argument(
        "--eps",
        type=positive_length,
        default=Length(DEFAULT_EPS, "mm"),
        help=f"reading error bound, e.g. 1mil; bare numbers in the part's units "
        f"(default {DEFAULT_EPS} mm, converted)",
    )
    p.add_argument(
        "--norm",
        default=DEFAULT_NORM,
        choices=list(NORMS),
        help=f"weighted pose metric (default {DEFAULT_NORM})",
    )


def add_candidates(p: argparse.ArgumentParser, interior: bool = True) -> None:
    """``--directions`` and ``--interior``: which candidate probes exist.

    Parameters
    ----------
    p : argparse.ArgumentParser
    interior : bool
        Add ``--interior`` (candidates along planar edges: a mesh has none).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_candidates(p)
    >>> vars(p.parse_args(["--directions", "0,90", "--interior", "2"]))
    {'directions': '0,90', 'interior': 2}
    >>> vars(p.parse_args([]))
    {'directions': 'normal', 'interior': 0}
    >>> q = argparse.ArgumentParser(exit_on_error=False)
    >>> add_candidates(q, interior=False)
    >>> q.parse_known_args(["--interior", "2"])[1]  # not an option of this parser
    ['--interior', '2']
    """
    p.add_argument(
        "--directions",
        default="normal",
        help="travel directions: normal, axis, or DEG,DEG,... (default normal)",
    )
    if interior:
        p.add_argument(
            "--interior",
            type=nonnegative_int,
            default=0,
            help="extra interior candidates per edge (default 0)",
        )


def add_target(p: argparse.ArgumentParser, max_probes: bool = True) -> None:
    """The mutually exclusive targets of a plan.

    ``--tolerance``, ``--target-gamma`` (a length) and ``--max-probes``; none given
    means the planner's default tolerance.

    Parameters
    ----------
    p : argparse.ArgumentParser
    max_probes : bool
        Add ``--max-probes`` (a conveyor layout is planned to a target, not a count).

    Examples
    --------
    >>> p = argparse.ArgumentParser(exit_on_error=False)
    >>> add_target(p)
    >>> vars(p.parse_args(["--max-probes", "4"]))
    {'tolerance': None, 'target_gamma': None, 'max_probes': 4}
    >>> try:
    ...     p.parse_args(["--tolerance", "0.1", "--max-probes", "4"])
    ... except argparse.ArgumentError as exc:
    ...     print(exc)
    argument --max-probes: not allowed with argument --tolerance
    """
    target = p.add_mutually_exclusive_group()
    target.add_argument(
        "--tolerance",
        type=nonnegative_float,
        help=f"Gamma <= (1+T) Gamma_all (default {DEFAULT_TOLERANCE})",
    )
    target.add_argument(
        "--target-gamma", type=positive_length, help="absolute target on Gamma (a length)"
    )
    if max_probes:
        target.add_argument(
            "--max-probes", type=positive_int, help="best Gamma with at most K probes"
        )


def add_solver(p: argparse.ArgumentParser, method: bool = True, seed: bool = True) -> None:
    """``--method``, ``--seed`` and ``--time-limit``.

    Parameters
    ----------
    p : argparse.ArgumentParser
    method : bool
        Add ``--method`` (``probe compare`` runs every method and has none).
    seed : bool
        Add ``--seed`` (the conveyor layout planner takes none).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_solver(p)
    >>> vars(p.parse_args(["--method", "exact"]))
    {'method': 'exact', 'seed': 0, 'time_limit': 30.0}
    >>> q = argparse.ArgumentParser()
    >>> add_solver(q, method=False)
    >>> vars(q.parse_args(["--seed", "3"]))
    {'seed': 3, 'time_limit': 30.0}
    """
    if method:
        p.add_argument(
            "--method",
            default=DEFAULT_METHOD,
            choices=list(METHODS),
            help=f"cover method (default {DEFAULT_METHOD})",
        )
    if seed:
        p.add_argument("--seed", type=nonnegative_int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=DEFAULT_TIME_LIMIT,
        help=f"seconds for the exact MILP (default {DEFAULT_TIME_LIMIT:g})",
    )


def add_dofs(p: argparse.ArgumentParser, help: str) -> None:
    """``--dofs``: plan (or compare) over some pose coordinates only.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_dofs(p, "these coordinates only")
    >>> p.parse_args(["--dofs", "x,y"]).dofs
    'x,y'
    """
    p.add_argument("--dofs", help=help)


def add_slivers(p: argparse.ArgumentParser) -> None:
    """``--slivers``: keep a mesh's zero-area faces that close its surface.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_slivers(p)
    >>> p.parse_args([]).slivers, p.parse_args(["--slivers", "keep"]).slivers
    ('reject', 'keep')
    """
    p.add_argument(
        "--slivers",
        default="reject",
        choices=["reject", "keep"],
        help="keep zero-area faces that close the surface (never probed)",
    )
    p.add_argument(
        "--solid",
        type=int,
        default=None,
        metavar="N",
        help="a STEP file's solid N (0-based; default the largest by volume)",
    )


def _direction(text: str) -> float:
    deg = finite_float(text)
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
    """``--conveyor DEG`` and the options of a belt and its beams (a conveyor's parser).

    Only the conveyor parsers have them, so without ``--conveyor`` argparse refuses
    ``--speed`` and the rest (a probe plan would have dropped them).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The conveyor parser of ``plan``, ``validate`` or ``compare``.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_conveyor_options(p)
    >>> ns = p.parse_args(["--conveyor", "20", "--speed", "200", "--zone=-10:10"])
    >>> ns.conveyor, ns.speed, ns.scan_rate, ns.zone, ns.readings
    (20.0, 200.0, None, [(-10.0, 10.0)], 'all')
    """
    g = p.add_argument_group("the belt and its beams")
    g.add_argument(
        "--conveyor",
        type=_direction,
        required=True,
        metavar="DEG",
        help="plan fixed beams across a belt running at DEG degrees in the part's frame",
    )
    g.add_argument("--speed", type=positive_float, help="belt speed, part units per s")
    g.add_argument("--scan-rate", type=positive_float, help="beam scans per second (Hz)")
    g.add_argument("--jitter", type=nonnegative_float, default=0.0, help="stamp jitter, s")
    g.add_argument("--encoder", type=positive_float, help="encoder counts per part unit")
    g.add_argument(
        "--zone", type=_zone, action="append", metavar="LO:HI", help="mounting range (repeatable)"
    )
    g.add_argument("--min-spacing", type=nonnegative_float, default=0.0)
    g.add_argument("--beam-cost", type=positive_float, default=1.0)
    g.add_argument("--array", type=positive_int, metavar="N", help="light grids of N beams")
    g.add_argument("--pitch", type=positive_float, help="beam pitch of a light grid")
    g.add_argument(
        "--speed-tolerance",
        type=positive_float,
        metavar="FRAC",
        help="the belt speed is known within FRAC: it becomes a fourth unknown",
    )
    g.add_argument(
        "--readings", default="all", choices=["all", "entry"], help="crossings used per beam"
    )


#: The options that change a plan (validate refuses them beside ``--plan``).
PLAN_DESTS = (
    "units",
    "sigma",
    "eps",
    "norm",
    "directions",
    "interior",
    "tolerance",
    "target_gamma",
    "max_probes",
    "method",
    "time_limit",
    "dofs",
)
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
