"""Build the ``probe`` parser from the subcommand modules, and run it.

Exit codes (:mod:`probe_cli.errors` defines them): 0 success; 1 a validation broke the
certified bound; 2 bad input; 3 validation ran but the plan has no finite certificate;
4 validation ran but no trial was checked (every trial was unbounded: it read too few
probes to fix the pose); 130 interrupted (Ctrl-C at any moment, once the interpreter
itself has started, ~50 ms: one line ``probe: interrupted``, no traceback).

This module imports only the standard library at import time: the subcommands (numpy,
scipy, shapely, pybullet: about two seconds) are imported by :func:`main`, inside its
handling of Ctrl-C, so an interrupt while they load is reported like any other.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence

# The exit codes are the error policy's (probe_cli.errors); main re-exports them.
from probe_cli.errors import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_UNCERTIFIED,
    EXIT_UNCHECKED,
    EXIT_USAGE,
    EXIT_VIOLATION,
    INTERRUPTS,
    CliError,
    raise_if_interrupted,
)

__all__ = [
    "main",
    "raise_if_interrupted",
    "build_parser",
    "parse_args",
    "EXIT_OK",
    "EXIT_VIOLATION",
    "EXIT_USAGE",
    "EXIT_UNCERTIFIED",
    "EXIT_UNCHECKED",
    "EXIT_INTERRUPTED",
]


def build_parser() -> argparse.ArgumentParser:
    """The ``probe`` parser of the first pass: every subcommand, with every kind's options.

    What ``probe --help`` and ``probe plan --help`` print; :func:`parse_args` parses with
    it first, then with the parser of the kind of part it found
    (:mod:`probe_cli.parsing`).

    Examples
    --------
    >>> sorted(build_parser()._subparsers._group_actions[0].choices)
    ['compare', 'demo', 'locate', 'parts', 'plan', 'validate']
    """
    # Imported here, not at the top: the subcommands' imports take seconds, and must run
    # inside main's handling of Ctrl-C (a traceback otherwise, review F-I1).
    from probe_cli.commands import COMMANDS
    from probe_cli.parsing import build_parser as build

    return build(COMMANDS)


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse a ``probe`` command line (without the program name) with its kind's parser.

    Examples
    --------
    >>> args = parse_args(["plan", "l-bracket", "--conveyor", "20", "--speed", "200"])
    >>> args.kind.name, args.speed, args.given
    ('conveyor', 200.0, ('conveyor', 'speed'))
    """
    from probe_cli.commands import COMMANDS  # as in build_parser
    from probe_cli.parsing import parse_args as parse

    return parse(_attach_negative_ranges(argv), COMMANDS)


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
        :data:`EXIT_UNCERTIFIED`, :data:`EXIT_UNCHECKED`, or :data:`EXIT_INTERRUPTED`
        (130, after one line ``probe: interrupted`` on stderr).

    Notes
    -----
    While it runs, in the main thread, a Ctrl-C is noted as well as raised, so that the
    error it may turn into on its way up (in a C extension's import, say) is reported as
    the interrupt it is. Run as the program (``argv`` omitted), a Ctrl-C after the
    command has finished or been interrupted, while the interpreter exits, ends the
    process at once with 130 instead of a traceback from its exit handlers.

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
    program = argv is None and threading.current_thread() is threading.main_thread()
    if program:
        # multiprocessing's resource tracker (a process of its own, started with these
        # options) cleans up what a Ctrl-C left, and says so on our stderr: that is the
        # interrupt's doing, and "probe: interrupted" says it.
        sys.warnoptions.append("ignore:resource_tracker:UserWarning")
    interrupts = INTERRUPTS
    interrupts.clear()
    previous = _catch_interrupts(interrupts)
    try:
        try:
            args = parse_args(sys.argv[1:] if argv is None else argv)
            from probe_cli.output import (  # imports the planner
                check_output_paths,
                check_outputs_spare_inputs,
            )

            check_outputs_spare_inputs(args)  # never write over the part or plan read
            check_output_paths(args)  # every output writable before any work
            raise_if_interrupted()
            return int(args.func(args) or 0)
        except BrokenPipeError:
            # The reader went away (``probe parts | head``): stop quietly, as Unix tools do.
            sys.stderr.close()
            return EXIT_OK
        except (CliError, ValueError, OSError) as exc:
            if interrupts:
                raise  # an interrupt some library turned into another error: see below
            # ValueError covers the library's input errors (PartError, PlanError, SimError).
            print(f"probe: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_USAGE
    except BaseException as exc:
        # Outside the handlers above, so a Ctrl-C while one of them prints is caught too.
        # Any error after a Ctrl-C is its doing: one that lands in a C extension's import
        # comes out as that import's error (numpy: "ImportError: PyCapsule_Import could
        # not import module datetime"), not as KeyboardInterrupt.
        if not (interrupts or isinstance(exc, KeyboardInterrupt)):
            raise
        interrupts.append(signal.SIGINT)
        print("probe: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if previous is not None and program:
            _exit_on_interrupt(announced=bool(interrupts))
            if interrupts:
                _exit_interrupted()
        elif previous is not None:
            signal.signal(signal.SIGINT, previous)


#: Seconds an interrupted program waits for its other (non-daemon) threads to end.
_THREAD_WAIT_S = 5.0


def _exit_interrupted() -> None:
    """End the program now with :data:`EXIT_INTERRUPTED`, as a normal exit would end it.

    After some interrupts main catches, the interpreter still ends the process by SIGINT
    (status -2), whatever ``sys.exit`` said: 4 of 10 interrupts 0.5 s into ``probe
    parts`` ended so, after "probe: interrupted" (it keeps a note of a KeyboardInterrupt
    that went unhandled in code run from C, such as an extension's import). Hence the
    exit done here: other threads joined and exit handlers run as at a normal exit,
    standard streams flushed, then ``os._exit``. A thread still busy after
    :data:`_THREAD_WAIT_S` is left (the command's own cleanup is done: it ran in the
    ``finally`` blocks the interrupt went through).
    """
    main_thread = threading.current_thread()
    deadline = time.monotonic() + _THREAD_WAIT_S
    for thread in threading.enumerate():
        if thread is not main_thread and not thread.daemon:
            thread.join(max(0.0, deadline - time.monotonic()))
    with contextlib.suppress(Exception):
        atexit._run_exitfuncs()  # what the interpreter's own exit would run now
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(EXIT_INTERRUPTED)


def _quiet(unraisable) -> None:
    """An unraisable-exception hook that says nothing (after an interrupt)."""


def _catch_interrupts(seen: list[int]):
    """Note every SIGINT in ``seen`` (still raising KeyboardInterrupt); the old handler.

    None, and nothing set, outside the main thread (only it may set signal handlers) or
    when SIGINT is not Python's to handle (ignored, as in a background job).
    """

    def note(signum, frame):
        seen.append(signum)
        # Objects the interrupt leaves half-built still run their __del__ and report
        # what they lack ("Exception ignored in: BulletClient.__del__ ..."): the
        # interrupt is the one thing to say.
        sys.unraisablehook = _quiet
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        return None
    previous = signal.getsignal(signal.SIGINT)
    if previous in (signal.SIG_IGN, signal.SIG_DFL, None):
        return None
    signal.signal(signal.SIGINT, note)
    return previous


def _exit_on_interrupt(announced: bool) -> None:
    """From now on, Ctrl-C ends the process at once with 130, without a traceback.

    Once :func:`main` is done, nothing is left to clean up but the interpreter's own exit
    (thread joins, ``atexit`` handlers of multiprocessing and Dask), where a
    KeyboardInterrupt would print "Exception ignored" tracebacks. Only for the program
    itself: a caller of ``main()`` in process keeps its own SIGINT handling.
    """
    message = b"" if announced else b"probe: interrupted\n"

    def end(signum, frame):
        with contextlib.suppress(Exception):  # a write it cut may refuse a nested flush
            sys.stdout.flush()
        with contextlib.suppress(OSError):
            os.write(2, message)
        os._exit(EXIT_INTERRUPTED)

    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGINT, end)


#: Options whose value is a range LO:HI, where LO may be negative.
RANGE_OPTIONS = ("--zone",)


def _attach_negative_ranges(argv: Sequence[str]) -> list[str]:
    """``--zone -10:10`` as ``--zone=-10:10``: argparse takes a value that starts with a
    dash and is not a plain number for an option, so a range left of the belt's centre
    line was refused ("expected one argument")."""
    argv = list(argv)
    out: list[str] = []
    for token in argv:
        if out and out[-1] in RANGE_OPTIONS and token.startswith("-") and ":" in token:
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def _one_line(exc: BaseException) -> str:
    # A library error that names a parameter to change is spelt with this CLI's flag.
    phrased = getattr(exc, "phrased", None)
    text = phrased(_flag) if callable(phrased) else str(exc) or type(exc).__name__
    return " ".join(text.split())


def _flag(parameter: str, value: str) -> str:
    """A library parameter and value as this command line's option: ``--dofs x,y``."""
    return f"--{parameter.replace('_', '-')} {value}".rstrip()
