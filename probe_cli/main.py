"""Build the ``probe`` parser from the subcommand modules, and run it.

Exit codes: 0 success; 1 a validation broke the certified bound; 2 bad input;
3 validation ran but the plan has no finite certificate; 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from probe_cli.commands import COMMANDS
from probe_cli.errors import CliError

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_VIOLATION", "EXIT_USAGE", "EXIT_UNCERTIFIED"]

EXIT_OK = 0
EXIT_VIOLATION = 1
EXIT_USAGE = 2
EXIT_UNCERTIFIED = 3
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (no usage dump) and exit code 2."""

    def error(self, message: str):
        raise CliError(message)


def build_parser() -> argparse.ArgumentParser:
    """The ``probe`` argument parser with every subcommand.

    Examples
    --------
    >>> sorted(build_parser()._subparsers._group_actions[0].choices)
    ['compare', 'demo', 'parts', 'plan', 'validate']
    """
    parser = _Parser(prog="probe", description="Near-optimal line-probing strategies.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``probe`` console script; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        :data:`EXIT_OK`, :data:`EXIT_VIOLATION`, :data:`EXIT_USAGE`,
        :data:`EXIT_UNCERTIFIED`, or 130 when interrupted.

    Examples
    --------
    >>> main(["parts"])
    triangle                        3 edges  R =  30.64 mm  convex
    ...
    0

    Bad input of any kind is one line on stderr and exit code 2:

    >>> import contextlib, io
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     main(["plan", "triangle", "--sigma", "-1"])
    2
    >>> print(err.getvalue().strip())
    probe: error: argument --sigma: expected a positive length, got '-1'
    """
    try:
        args = build_parser().parse_args(_attach_negative_ranges(argv))
        return int(args.func(args) or 0)
    except BrokenPipeError:
        # The reader went away (``probe parts | head``): stop quietly, as Unix tools do.
        sys.stderr.close()
        return EXIT_OK
    except (CliError, ValueError, OSError) as exc:
        # ValueError covers the library's input errors (PartError, PlanError, SimError).
        print(f"probe: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("probe: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


#: Options whose value is a range LO:HI, where LO may be negative.
RANGE_OPTIONS = ("--zone",)


def _attach_negative_ranges(argv: Sequence[str] | None) -> list[str]:
    """``--zone -10:10`` as ``--zone=-10:10``: argparse takes a value that starts with a
    dash and is not a plain number for an option, so a range left of the belt's centre
    line was refused ("expected one argument")."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out: list[str] = []
    for token in argv:
        if out and out[-1] in RANGE_OPTIONS and token.startswith("-") and ":" in token:
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def _one_line(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return " ".join(text.split())
