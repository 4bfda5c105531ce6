"""The command line's error policy: its exit codes, and its own usage error.

Exit codes: 0 success; 1 a validation broke the certified bound; 2 bad input (a usage
mistake, or any library input error: one line, no traceback); 3 validation ran but the
plan has no finite certificate; 4 validation ran but no trial was checked; 130
interrupted.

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
