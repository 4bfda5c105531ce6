"""Errors the simulation raises for campaigns it cannot run as asked."""

from __future__ import annotations

__all__ = ["SimError"]


class SimError(ValueError):
    """Bad campaign input or an output directory it cannot use (message names the problem).

    A ``ValueError`` like the planner's errors, so a command line that reports those
    in one line reports these the same way.

    Examples
    --------
    >>> issubclass(SimError, ValueError)
    True
    """
