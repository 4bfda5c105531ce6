"""Errors the environments raise, defined once.

Bad constructor arguments and actions are ``ValueError`` subclasses with a one-line
message naming the problem, as the planner's are; misuse of the episode protocol
(stepping before ``reset()``, after the episode ended, or after ``close()``) is a
``RuntimeError``, as gymnasium's own ``ResetNeeded`` is.

Examples
--------
>>> from envs.errors import EnvArgumentError, ResetNeeded
>>> issubclass(EnvArgumentError, ValueError), issubclass(ResetNeeded, RuntimeError)
(True, True)
"""

from __future__ import annotations

__all__ = ["EnvArgumentError", "ResetNeeded"]


class EnvArgumentError(ValueError):
    """A constructor argument or an action outside its documented range.

    A ``ValueError``: the command line and callers that catch the planner's bad-input
    errors catch these too.

    Examples
    --------
    >>> from envs.checks import check_int
    >>> try:
    ...     check_int("max_steps", 0, low=1)
    ... except ValueError as exc:
    ...     print(type(exc).__name__, exc)
    EnvArgumentError max_steps must be an integer >= 1, got 0
    """


class ResetNeeded(RuntimeError):
    """``step()`` called with no episode running: call ``reset()`` first.

    Examples
    --------
    >>> from envs.placement import ProbePlacementEnv
    >>> env = ProbePlacementEnv(parts=["triangle"])
    >>> env.step(0)
    Traceback (most recent call last):
    ...
    envs.errors.ResetNeeded: no episode runs: call reset() before step()
    >>> env.close()
    """
