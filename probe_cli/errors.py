"""The command line's error policy: its exit codes, and its own usage error.

Exit codes: 0 success; 1 a validation broke the certified bound; 2 bad input (a usage
mistake, or any library input error: one line, no traceback); 3 validation ran but the
plan has no finite certificate; 4 validation ran but no trial was checked; 130
interrupted. The interrupts :func:`probe_cli.main.main` has seen are kept here too
(:func:`raise_if_interrupted`), so that a command can ask without importing the main
module that imports it.

Examples
--------
>>> EXIT_USAGE, EXIT_INTERRUPTED
(2, 130)
"""

from __future__ import annotations

__all__ = [
    "CliError",
    "EXIT_OK",
    "EXIT_VIOLATION",
    "EXIT_USAGE",
    "EXIT_UNCERTIFIED",
    "EXIT_UNCHECKED",
    "EXIT_INTERRUPTED",
    "raise_if_interrupted",
]

EXIT_OK = 0
EXIT_VIOLATION = 1
EXIT_USAGE = 2
EXIT_UNCERTIFIED = 3
#: No trial was checked: every trial was unbounded (it read too few probes to fix the pose).
EXIT_UNCHECKED = 4
EXIT_INTERRUPTED = 130


class CliError(Exception):
    """A user error in the command line's arguments (one line, exit code 2).

    Examples
    --------
    >>> str(CliError("--trials must be at least 1, got 0"))
    '--trials must be at least 1, got 0'
    """


#: The SIGINTs :func:`probe_cli.main.main` has seen while it runs (its handler appends).
INTERRUPTS: list[int] = []


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt if Ctrl-C came while :func:`probe_cli.main.main` runs and
    was swallowed.

    A Ctrl-C that lands inside a C extension's import can come out as an ImportError,
    which a library's ``try: import x / except ImportError`` then ignores: the command
    went on (found in testing: a million-trial campaign started after the interrupt).
    Called after the heavy imports, before long work starts.

    Examples
    --------
    >>> raise_if_interrupted()  # no interrupt seen
    """
    if INTERRUPTS:
        raise KeyboardInterrupt
