"""Errors the planner raises for inputs it cannot plan for, defined once here.

Both are ``ValueError`` subclasses whose one-line message names the problem, so a
caller (the command line, a notebook) can report bad input without a traceback.

Examples
--------
>>> from planner.errors import PartError, PlanError
>>> issubclass(PartError, ValueError), issubclass(PlanError, ValueError)
(True, True)
"""

from __future__ import annotations

__all__ = ["PartError", "PlanError"]


class PartError(ValueError):
    """A part outline that cannot be used, with a message naming the problem and where."""


class PlanError(ValueError):
    """Planning inputs that admit no strategy (message names the problem)."""
