"""What a file reader returns: plain arrays and labels, not a part.

Readers (:mod:`planner.io.registry`) sit below :class:`planner.planar.part.Part` and
:class:`planner.spatial.mesh.Mesh`: they parse and check a file and hand back one of these
records; the part classes build themselves from it. So the dependency points one way
(part -> reader), and every file format is reached through one suffix registry.

Examples
--------
>>> import numpy as np
>>> d = Drawing(np.array([[0.0, 0], [1, 0], [0, 1]]), "wedge", "mm")
>>> d.name, d.units, d.notes, d.curves
('wedge', 'mm', (), None)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Drawing", "MeshData", "Original"]


@dataclass(frozen=True)
class Original:
    """A drawing's own geometry along its outline loop, for measuring what a fit changed.

    The loop runs through the same points, in the same order, as the drawing's pieces
    (its first point is the outline's first vertex), but every curve that is not a
    circle (SPLINE, ELLIPSE, Bezier) is flattened far below eps, so the fitted features
    can be compared with the drawing rather than with their own chords.

    Attributes
    ----------
    points : numpy.ndarray, shape (M, 2)
        The closed loop, without the closing repeat.
    kinds : numpy.ndarray of int, shape (M,)
        Segment k (point k to k + 1): 0 a straight piece of the drawing (exact), 1 a
        chord of the circle ``circles[k]`` (the drawing's arc runs on that circle), 2 a
        chord of a curve, which it misses by at most ``tolerance``.
    circles : numpy.ndarray, shape (M, 3)
        Centre x, y and radius of each kind-1 segment's circle (NaN elsewhere).
    tolerance : float
        The flattening tolerance of the kind-2 segments.

    Examples
    --------
    >>> o = Original(np.array([[0.0, 0], [1, 0], [0, 1]]), np.zeros(3, int),
    ...              np.full((3, 3), np.nan), 1e-5)
    >>> len(o.points), int(o.kinds.max())
    (3, 0)
    """

    points: np.ndarray
    kinds: np.ndarray
    circles: np.ndarray
    tolerance: float

    def reversed(self) -> Original:
        """The same loop traversed the other way (still starting at point 0)."""
        order = np.r_[0, np.arange(len(self.points) - 1, 0, -1)]
        seg = np.arange(len(self.points) - 1, -1, -1)  # segment k joins k and k + 1
        return Original(self.points[order], self.kinds[seg], self.circles[seg], self.tolerance)


@dataclass(frozen=True)
class Drawing:
    """A planar outline read from a file, before it becomes a :class:`~planner.planar.part.Part`.

    Parameters
    ----------
    vertices : numpy.ndarray, shape (N, 2)
        The outline, coordinates already checked (finite, in range); the part cleans it.
    name, units : str
        The part's name and the unit the coordinates are in.
    notes : tuple of str
        How the file was read and what was ignored.
    curves : float, optional
        Fit circular arcs within this distance (curves sampled to a chord tolerance).
    holes : tuple of numpy.ndarray, optional
        Loops inside the outline (a probe from outside never meets them: drawn in plots,
        not planned on).
    original : Original, optional
        The drawing's own geometry along the outline (curves flattened far below eps):
        what the fitted features are measured against.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> d = Drawing(np.array([[0.0, 0], [2, 0], [2, 1], [0, 1]]), "plate", "in", ("noted",))
    >>> p = Part.from_drawing(d)
    >>> p.name, p.units, p.area, p.notes
    ('plate', 'in', 2.0, ['noted'])
    """

    vertices: np.ndarray
    name: str
    units: str
    notes: tuple[str, ...] = ()
    curves: float | None = None
    holes: tuple = ()
    original: Original | None = None


@dataclass(frozen=True)
class MeshData:
    """A triangle mesh read from a file, before it becomes a :class:`~planner.spatial.mesh.Mesh`.

    Parameters
    ----------
    vertices : numpy.ndarray, shape (V, 3)
    faces : numpy.ndarray of int, shape (F, 3)
    units : str or None
        The unit the file declares, or None when it declares none.

    Examples
    --------
    >>> m = MeshData(np.zeros((4, 3)), np.array([[0, 1, 2]]), None)
    >>> m.units is None, m.faces.shape
    (True, (1, 3))
    """

    vertices: np.ndarray
    faces: np.ndarray
    units: str | None = None
