"""``probe parts``: list the built-in parts."""

from __future__ import annotations

import argparse

from planner.planar.part import Part, builtin_names
from planner.spatial import solids
from planner.spatial.mesh import Mesh
from probe_cli.inputs import INPUTS
from probe_cli.parsing import MESH_PREFIX, new_parser

__all__ = ["NAME", "HELP", "DESCRIPTION", "KINDS", "build", "run"]

NAME = "parts"
HELP = "list the built-in parts and meshes, and the files PART can be"
DESCRIPTION = "List the built-in parts and meshes, and the kinds of file PART can be."
#: One parser: no options.
KINDS = (None,)


def build(kind: None = None) -> argparse.ArgumentParser:
    """The ``parts`` parser (no options).

    Examples
    --------
    >>> build().parse_args(["--sigma", "1"])
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: unrecognized arguments: --sigma 1
    """
    return new_parser(NAME, kind, DESCRIPTION)


def run(args: argparse.Namespace) -> int:
    """Print one line per built-in: edges, radius and convexity; then the built-in
    meshes (``mesh:NAME``) and every kind of file PART can be.

    Families with parameters (``gear:N``, ``random:N:SEED``) are printed as spelled.

    Parameters
    ----------
    args : argparse.Namespace
        Unused (``parts`` takes no options).

    Returns
    -------
    int
        0.

    Examples
    --------
    >>> run(argparse.Namespace())
    triangle                        3 edges  R =  30.64 mm  convex
    rectangle                       4 edges  R =  23.58 mm  convex
    l-bracket                       6 edges  R =  26.93 mm  non-convex
    t-slot                         36 edges  R =  14.14 mm  non-convex
    star                           10 edges  R =  25.00 mm  non-convex
    gear:N
    random:N:SEED[:star|:twist]
    mesh:block-pocket              92 faces  R =  37.61 mm
    mesh:l-bracket                 28 faces  R =  28.72 mm
    mesh:stepped-shaft            128 faces  R =  28.65 mm
    mesh:tetrahedron                4 faces  R =  16.58 mm
    <BLANKLINE>
    PART may also be a file:
      drawings: .dxf (model space, else the layout holding the geometry), .svg
      outlines: .json, .geojson, .wkt (JSON vertices or GeoJSON, WKT)
      meshes: .stl, .obj, .ply, .off, .glb (STL, OBJ, PLY, OFF, glTF)
      solids: .step/.stp (with the [step] extra)
      built-ins: a planar name (triangle, star, gear:N, ...) or mesh:NAME (probe parts lists both)
    0
    """
    for name in builtin_names():
        if ":" in name:  # a family such as gear:N, spelled with its parameters
            print(name)
            continue
        p = Part.builtin(name)
        convex = "convex" if p.is_convex else "non-convex"
        print(f"{name:<28} {p.n_edges:>4} edges  R = {p.radius:6.2f} {p.units}  {convex}")
    for name in solids.names():
        m = Mesh.builtin(name)
        print(f"{MESH_PREFIX + name:<28} {m.n_faces:>4} faces  R = {m.radius:6.2f} {m.units}")
    print("\nPART may also be a file:")
    for line in INPUTS:
        print(f"  {line}")
    return 0
