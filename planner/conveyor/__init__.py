"""Conveyor break-beam layouts: beams crossing a moving part, covers, timing."""

__all__: list[str] = []
