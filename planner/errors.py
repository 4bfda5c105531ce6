"""Errors the planner raises for inputs it cannot plan for."""

from __future__ import annotations

from planner.part import PartError

__all__ = ["PartError", "PlanError"]


class PlanError(ValueError):
    """Planning inputs that admit no strategy (message names the problem)."""
