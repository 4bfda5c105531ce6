"""Small STEP solids written by Open CASCADE, for examples and tests.

:func:`write_sample` builds a solid with Open CASCADE's primitives and writes it as a
STEP file in a chosen length unit (the file then states that unit, as a CAD system's
would): ``"block-with-hole"``, a 40 x 20 x 10 mm block with a 6 mm hole through it, and
``"pin"``, a 4 mm radius, 30 mm long cylinder (axisymmetric: its spin is unobservable).

Examples
--------
>>> import tempfile, pathlib
>>> f = write_sample(pathlib.Path(tempfile.mkdtemp()) / "block.step")
>>> f.suffix, f.stat().st_size > 1000
('.step', True)
"""

from __future__ import annotations

from pathlib import Path

from planner.errors import PartError
from planner.io.step import STEP_EXTRA

__all__ = ["write_sample", "SAMPLES"]

#: The solids :func:`write_sample` builds.
SAMPLES = ("block-with-hole", "pin")
# Open CASCADE's names of the units a sample may be written in.
_UNITS = {"mm": "MM", "in": "INCH", "m": "M", "cm": "CM"}


def write_sample(path: str | Path, name: str = "block-with-hole", units: str = "mm") -> Path:
    """Write a sample solid as a STEP file in ``units`` ("mm", "in", "m", "cm").

    Raises
    ------
    PartError
        No Open CASCADE, an unknown sample or unit.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from planner.brep.part import BrepPart
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> p = BrepPart.from_file(write_sample(d / "b.step", units="in"))
    >>> p.units, round(p.volume, 4), p.kinds_summary()
    ('in', 0.4709, '6 planes, 1 cylinder')
    """
    if name not in SAMPLES:
        raise PartError(f"unknown sample {name!r:.40}; use {', '.join(SAMPLES)}")
    if units not in _UNITS:
        raise PartError(f"a sample is written in {', '.join(_UNITS)}, not {units!r:.20}")
    try:
        from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
        from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
        from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
        from OCP.Interface import Interface_Static
        from OCP.Message import Message, Message_Gravity
        from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer
    except ImportError:
        raise PartError(f"writing STEP files needs Open CASCADE: {STEP_EXTRA}") from None
    printers = Message.DefaultMessenger_s().Printers()
    for i in range(1, printers.Length() + 1):  # Open CASCADE prints to stdout otherwise
        printers.Value(i).SetTraceLevel(Message_Gravity.Message_Fail)
    if name == "pin":
        solid = BRepPrimAPI_MakeCylinder(4.0, 30.0).Shape()
    else:
        box = BRepPrimAPI_MakeBox(40.0, 20.0, 10.0).Shape()
        axis = gp_Ax2(gp_Pnt(12.0, 10.0, -1.0), gp_Dir(0, 0, 1))
        hole = BRepPrimAPI_MakeCylinder(axis, 3.0, 12.0)
        solid = BRepAlgoAPI_Cut(box, hole.Shape()).Shape()
    writer = STEPControl_Writer()  # it resets the unit: set it after
    Interface_Static.SetCVal_s("write.step.unit", _UNITS[units])
    writer.Transfer(solid, STEPControl_AsIs)
    path = Path(path)
    writer.Write(str(path))
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    return path
