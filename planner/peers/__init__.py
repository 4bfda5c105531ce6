"""The usual alternatives to the planner, and comparisons on the same candidates."""

__all__: list[str] = []
