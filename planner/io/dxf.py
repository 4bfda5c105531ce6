"""DXF drawings as parts: :func:`load_dxf`, and :func:`outline_from_pieces` for pieces.

The reading itself (tolerant readers, block references, loops joined within a
tolerance, units from the header) is :mod:`planner.io.dxf_reader`, which returns a plain
outline and sits below :class:`~planner.planar.part.Part`; this module builds the part.

Examples
--------
>>> import tempfile, pathlib, ezdxf
>>> doc = ezdxf.new(units=4)
>>> _ = doc.modelspace().add_lwpolyline([(0, 0), (30, 0), (30, 20), (0, 20)], close=True)
>>> path = pathlib.Path(tempfile.mkdtemp()) / "plate.dxf"
>>> doc.saveas(path)
>>> part = load_dxf(path)
>>> part.area, part.units
(600.0, 'mm')
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.errors import PartError
from planner.io.dxf_reader import DXF_KINDS, JOIN_TOLERANCE, drawing_from_pieces, join_loops
from planner.messages import show_path
from planner.planar.part import Part

__all__ = ["load_dxf", "join_loops", "outline_from_pieces", "JOIN_TOLERANCE", "DXF_KINDS"]


def load_dxf(
    path: str | Path, chord_tolerance: float | None = None, units: str | None = None
) -> Part:
    """Load the outline of a DXF drawing (model space, block references expanded).

    :meth:`Part.from_file <planner.planar.part.Part.from_file>` for a ``.dxf`` path.

    Parameters
    ----------
    path : str or Path
        The drawing.
    chord_tolerance : float, optional
        Largest distance between an arc (or bulge, circle, spline) and its chords, in
        the drawing's units; default :data:`~planner.defaults.DXF_CHORD_TOLERANCE` mm.
    units : str, optional
        The unit the part should be in: the drawing is converted from its declared
        units into it, or, when it declares none, read as being in it.

    Raises
    ------
    PartError
        One line naming the file and the problem: not a ``.dxf`` path, unreadable by
        both readers, no units, a bad chord tolerance, out-of-range coordinates, no
        closed loop.

    Examples
    --------
    A 30 x 20 mm plate with a bore (the hole is noted and ignored):

    >>> import tempfile, ezdxf
    >>> d = Path(tempfile.mkdtemp())
    >>> doc = ezdxf.new(units=4)  # $INSUNITS 4: millimetres
    >>> _ = doc.modelspace().add_lwpolyline([(0, 0), (30, 0), (30, 20), (0, 20)], close=True)
    >>> _ = doc.modelspace().add_circle((15, 10), 3)
    >>> doc.saveas(d / "plate.dxf")
    >>> p = load_dxf(d / "plate.dxf")
    >>> p.name, p.units, p.area, p.n_edges
    ('plate', 'mm', 600.0, 4)
    >>> p.notes[-1]
    '1 hole(s) ignored: a probe from outside never meets a hole'
    >>> round(load_dxf(d / "plate.dxf", units="in").area, 4)
    0.93
    """
    path = Path(path)
    if path.suffix.lower() != ".dxf":
        raise PartError(f"{show_path(path)}: not a DXF file (expected a .dxf suffix)")
    return Part.from_file(path, chord_tolerance, units)


def outline_from_pieces(
    pieces: list[np.ndarray], name: str, units: str, tol: float, reader: str
) -> Part:
    """The part from drawing pieces: loops joined, the largest the outline, holes noted.

    :func:`planner.io.dxf_reader.drawing_from_pieces`, as a part (the parameters are
    its own).

    Raises
    ------
    PartError
        No closed loop, none enclosing area, or the outline crossing itself.

    Examples
    --------
    >>> pieces = [np.array([[0.0, 0], [2, 0]]), np.array([[0.0, 2], [0, 0]]),
    ...           np.array([[2.0, 0], [2, 2], [0, 2]])]
    >>> p = outline_from_pieces(pieces, "square", "mm", 0.01, "hand")
    >>> p.area, p.notes[0]
    (4.0, 'read by hand; units mm')
    """
    return Part.from_drawing(drawing_from_pieces(pieces, name, units, tol, reader))
