"""The command line's own error: a usage mistake, printed as one line with exit code 2."""

from __future__ import annotations

__all__ = ["CliError"]


class CliError(Exception):
    """A user error in the command line's arguments (one line, exit code 2).

    Examples
    --------
    >>> str(CliError("--trials must be at least 1, got 0"))
    '--trials must be at least 1, got 0'
    """
