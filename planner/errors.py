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
    """A part outline that cannot be used, with a message naming the problem and where.

    Raised by :class:`planner.planar.part.Part`, the loaders and the built-in shapes; being a
    ``ValueError``, the command line prints it as one line and exits with code 2.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> try:
    ...     Part([[0, 0], [1, 0]])
    ... except PartError as exc:
    ...     print(type(exc).__name__, isinstance(exc, ValueError))
    PartError True
    """


class PlanError(ValueError):
    """Planning inputs that admit no strategy (message names the problem).

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.planar.strategy import plan
    >>> try:
    ...     plan(Part.resolve("triangle"), sigma=-1.0)
    ... except PlanError as exc:
    ...     print(type(exc).__name__, isinstance(exc, ValueError))
    PlanError True
    """
