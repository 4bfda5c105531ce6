"""The pose space every kind of part shares: displacements, Gamma, intervals, units."""

__all__: list[str] = []
