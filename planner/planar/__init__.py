"""Planar parts (polygons with arcs): outlines, candidate probes, reading models, plans."""

__all__: list[str] = []
