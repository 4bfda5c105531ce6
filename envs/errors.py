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
    """A constructor argument or an action outside its documented range."""


class ResetNeeded(RuntimeError):
    """``step()`` called with no episode running: call ``reset()`` first."""
