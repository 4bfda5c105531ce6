"""Spatial parts (triangle meshes): facets, patches, candidate probes, 6-DOF plans."""

__all__: list[str] = []
