"""``probe compare``: registered here so the command exists once the comparison lands."""

from __future__ import annotations

__all__ = ["register"]


def register(sub) -> None:
    """Add the ``compare`` subcommand (see :mod:`planner.compare`) when available."""
    try:
        from planner import compare
    except ImportError:
        return
    compare.register(sub)
