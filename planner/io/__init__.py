"""Reading part files (DXF, SVG, JSON, GeoJSON, WKT, meshes) and writing plans as DXF."""

__all__: list[str] = []
