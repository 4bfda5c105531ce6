"""What PART can be, said once for ``probe --help``, ``probe plan --help`` and ``probe parts``.

A new user reads these three first; each lists every input the planner takes, from the
suffix registry (:mod:`planner.io.registry`), so a format added there is listed here.

Examples
--------
>>> print(INPUTS[0])
drawings: .dxf (model space, else the layout holding the geometry), .svg
>>> any("mesh:" in line for line in INPUTS)
True
"""

from __future__ import annotations

from planner.io.registry import MESH_SUFFIXES, PART_SUFFIXES

__all__ = ["INPUTS", "STEP_LINE", "part_help", "inputs_epilog"]

#: STEP solids: read through Open CASCADE, installed with the package's ``[step]`` extra.
STEP_LINE = "solids: .step/.stp (with the [step] extra)"
_STEP = (".step", ".stp")
_DRAWINGS = (".dxf", ".svg")

#: One line per kind of input, in the order a newcomer meets them.
INPUTS: tuple[str, ...] = (
    "drawings: .dxf (model space, else the layout holding the geometry), .svg",
    "outlines: "
    + ", ".join(s for s in PART_SUFFIXES if s not in _DRAWINGS)
    + " (JSON vertices or GeoJSON, WKT)",
    "meshes: "
    + ", ".join(s for s in MESH_SUFFIXES if s not in _STEP)
    + " (STL, OBJ, PLY, OFF, glTF)",
    STEP_LINE,
    "built-ins: a planar name (triangle, star, gear:N, ...) or mesh:NAME (probe parts lists both)",
)


def part_help(stored: bool = False) -> str:
    """The help of the positional PART.

    Examples
    --------
    >>> text = part_help()
    >>> all(s in text for s in (".dxf", ".svg", ".wkt", ".stl", ".ply", "mesh:", ".step"))
    True
    """
    text = "a part file or a built-in name: " + "; ".join(INPUTS)
    return text + ("; optional with --plan (the plan holds it)" if stored else "")


def inputs_epilog() -> str:
    """The closing paragraph of ``probe --help``: what PART can be.

    Examples
    --------
    >>> inputs_epilog().splitlines()[0]
    'PART, the part to probe, is one of:'
    """
    return "PART, the part to probe, is one of:\n" + "\n".join(f"  {line}" for line in INPUTS)
