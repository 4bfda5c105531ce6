"""Argument types and the option groups several subcommands share.

Every number is checked for finiteness and range while parsing, so no NaN, inf or
negative value reaches the arithmetic (and no numpy warning reaches the user).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from planner.core.displacement import NORMS
from planner.core.units import Length, parse_length
from planner.cover import METHODS
from planner.defaults import ALL_PART_SUFFIXES as PART_SUFFIXES
from planner.defaults import (
    DEFAULT_EPS,
    DEFAULT_METHOD,
    DEFAULT_NORM,
    DEFAULT_SIGMA,
    DEFAULT_TIME_LIMIT,
    DEFAULT_TOLERANCE,
)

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
    "add_uncertainty",
    "add_units",
    "add_candidates",
    "add_target",
    "add_solver",
    "PLAN_DESTS",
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


def add_part(p: argparse.ArgumentParser) -> None:
    """The positional PART: a file or a built-in name.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_part(p)
    >>> p.parse_args(["t-slot"]).part
    't-slot'
    """
    p.add_argument(
        "part", help=f"a part file ({' '.join(PART_SUFFIXES)}) or a built-in name (probe parts)"
    )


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


def add_uncertainty(p: argparse.ArgumentParser, defaults: bool = True) -> None:
    """``--sigma``, ``--eps`` and ``--norm`` (defaults None when ``defaults`` is False).

    Parameters
    ----------
    p : argparse.ArgumentParser
    defaults : bool
        Give the planner's defaults (0.5 mm, 0.025 mm, norm 2); without them an option
        left out stays None (``validate --plan`` takes the plan's own values).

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
    >>> q = argparse.ArgumentParser()
    >>> add_uncertainty(q, defaults=False)
    >>> vars(q.parse_args([]))
    {'sigma': None, 'eps': None, 'norm': None}
    """
    p.add_argument(
        "--sigma",
        type=positive_length,
        default=Length(DEFAULT_SIGMA, "mm") if defaults else None,
        help=f"pose uncertainty, e.g. 0.5mm or 0.02in; bare numbers in the part's units "
        f"(default {DEFAULT_SIGMA} mm, converted)",
    )
    p.add_argument(
        "--eps",
        type=positive_length,
        default=Length(DEFAULT_EPS, "mm") if defaults else None,
        help=f"reading error bound, e.g. 1mil; bare numbers in the part's units "
        f"(default {DEFAULT_EPS} mm, converted)",
    )
    p.add_argument(
        "--norm",
        default=DEFAULT_NORM if defaults else None,
        choices=list(NORMS),
        help=f"weighted pose metric (default {DEFAULT_NORM})",
    )


def add_candidates(p: argparse.ArgumentParser, defaults: bool = True) -> None:
    """``--directions`` and ``--interior``: which candidate probes exist.

    Parameters
    ----------
    p : argparse.ArgumentParser
    defaults : bool
        Give the defaults (``normal``, 0); else an option left out stays None.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_candidates(p)
    >>> vars(p.parse_args(["--directions", "0,90", "--interior", "2"]))
    {'directions': '0,90', 'interior': 2}
    >>> vars(p.parse_args([]))
    {'directions': 'normal', 'interior': 0}
    """
    p.add_argument(
        "--directions",
        default="normal" if defaults else None,
        help="travel directions: normal, axis, or DEG,DEG,... (default normal)",
    )
    p.add_argument(
        "--interior",
        type=nonnegative_int,
        default=0 if defaults else None,
        help="extra interior candidates per edge (default 0)",
    )


def add_target(p: argparse.ArgumentParser) -> None:
    """The three mutually exclusive targets of a plan.

    ``--tolerance``, ``--target-gamma`` (a length) and ``--max-probes``; none given
    means the planner's default tolerance.

    Parameters
    ----------
    p : argparse.ArgumentParser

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
    target.add_argument("--max-probes", type=positive_int, help="best Gamma with at most K probes")


def add_solver(p: argparse.ArgumentParser, method: bool = True, defaults: bool = True) -> None:
    """``--method`` (optional), ``--seed`` and ``--time-limit``.

    Parameters
    ----------
    p : argparse.ArgumentParser
    method : bool
        Add ``--method`` (``probe compare`` runs every method and has none).
    defaults : bool
        Give the defaults; else ``--method`` and ``--time-limit`` left out stay None.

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
            default=DEFAULT_METHOD if defaults else None,
            choices=list(METHODS),
            help=f"cover method (default {DEFAULT_METHOD})",
        )
    p.add_argument("--seed", type=nonnegative_int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=DEFAULT_TIME_LIMIT if defaults else None,
        help=f"seconds for the exact MILP (default {DEFAULT_TIME_LIMIT:g})",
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
