"""Load parts from files: the part-level entry points over :mod:`planner.io.registry`.

Every format (JSON, GeoJSON, WKT, DXF, SVG; meshes for
:class:`~planner.spatial.mesh.Mesh`) is read by suffix through one registry, whose
readers return plain outlines; :meth:`planner.planar.part.Part.from_file` builds the
part, and :func:`load` is that. Only the outer boundary matters to a probe that
approaches from outside, so holes are dropped (and said so in ``Part.notes``). Every bad
file ends as one :class:`~planner.errors.PartError` line starting with the file name.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "p.wkt").write_text("POLYGON ((0 0, 30 0, 30 20, 0 20, 0 0))")
>>> load(d / "p.wkt").area
600.0
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.io.dxf import load_dxf
from planner.io.dxf_reader import join_loops
from planner.planar.part import Part

__all__ = ["load", "load_dxf", "chain_loops"]


def load(path: str | Path, chord_tolerance: float | None = None, units: str | None = None) -> Part:
    """Load a part from ``path``, choosing the reader by suffix (:meth:`Part.from_file`).

    Parameters
    ----------
    path : str or Path
        A ``.json`` part (``{"name", "units", "vertices"}``) or GeoJSON, ``.geojson``,
        ``.wkt``, ``.dxf`` or ``.svg`` file.
    chord_tolerance : float, optional
        For DXF: the largest distance between an arc and its polygonization, in the
        drawing's units (default 0.01 mm converted).
    units : str, optional
        The unit the part should be in. A file that declares units (a JSON or GeoJSON
        ``units``, a DXF header) is converted into it; one that does not is read as
        being in it. Without it, undeclared JSON, GeoJSON and WKT are millimetres, and
        the part's notes say so (as a mesh's do).

    Raises
    ------
    PartError
        One line naming the file and the problem: missing or unreadable file, unknown
        suffix, malformed content, or no usable outline in it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> f = d / "wedge.json"
    >>> _ = f.write_text('{"name": "wedge", "units": "in", "vertices": [[0, 0], [1, 0], [0, 1]]}')
    >>> p = load(f)
    >>> p.name, p.units, p.area
    ('wedge', 'in', 0.5)
    >>> q = load(f, units="mm")  # declared inches, converted
    >>> q.units, round(q.area, 2)
    ('mm', 322.58)
    >>> _ = f.write_text('{"vertices": [[0, 0], [1, 0], [0, 1]]}')  # no units
    >>> load(f).notes
    ['the file gives no units: millimetres assumed']
    >>> load(f, units="in").notes  # --units says what they are
    []
    >>> load(d / "missing.wkt")
    Traceback (most recent call last):
    ...
    planner.errors.PartError: .../missing.wkt: no such file
    """
    return Part.from_file(path, chord_tolerance, units)


def chain_loops(pieces: list[np.ndarray], tolerance: float | None = None) -> list[np.ndarray]:
    """Join polyline pieces end to end into closed loops.

    See :func:`planner.io.dxf_reader.join_loops`.

    Parameters
    ----------
    pieces : list of (k, 2) arrays
        Open or closed polylines in any order and direction.
    tolerance : float, optional
        Endpoints closer than this are the same point; default 1e-6 of the extent.

    Returns
    -------
    list of (m, 2) arrays
        Each loop's vertices without the closing repeat; pieces in no loop are left out.

    Examples
    --------
    >>> pieces = [np.array([[0.0, 0], [2, 0]]), np.array([[0.0, 2], [0, 0]]),
    ...           np.array([[2.0, 0], [2, 2], [0, 2]])]
    >>> [loop.tolist() for loop in chain_loops(pieces)]
    [[[0.0, 0.0], [0.0, 2.0], [2.0, 2.0], [2.0, 0.0]]]
    """
    extent = float(np.ptp(np.vstack(pieces), axis=0).max()) or 1.0
    return join_loops(pieces, tolerance if tolerance is not None else 1e-6 * extent)[0]
