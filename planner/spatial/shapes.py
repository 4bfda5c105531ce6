"""Built-in spatial parts, sized in millimetres like real small parts.

``block-pocket`` (a 60 x 40 x 20 block with a 30 x 20 x 10 pocket in its top),
``l-bracket`` (an L profile 40 x 30, 10 thick, extruded 20), ``stepped-shaft`` (radius
10 for 20, then radius 6 for 25, as 16-sided prisms: each side panel a narrow facet)
and ``tetrahedron`` (the corner of a 20 mm cube).

Rectilinear parts come from :func:`box_grid`, which any test or caller can use to
build a union of grid cells (thin ribs, plates) with exactly coplanar faces. The
geometry is :mod:`planner.spatial.solids` (arrays, below the mesh class); this module
returns meshes.

Examples
--------
>>> from planner.spatial.shapes import make, names
>>> names()
['block-pocket', 'l-bracket', 'stepped-shaft', 'tetrahedron']
>>> m = make("block-pocket")
>>> round(m.volume), m.radius > 30
(42000, True)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.errors import PartError
from planner.spatial import solids
from planner.spatial.mesh import Mesh

__all__ = ["make", "names", "box_grid", "revolved", "pin_plate"]


def box_grid(
    xs: Sequence[float],
    ys: Sequence[float],
    zs: Sequence[float],
    occupied: np.ndarray,
    name: str = "grid",
) -> Mesh:
    """The union of the occupied cells of a rectilinear grid, as a closed mesh.

    Parameters
    ----------
    xs, ys, zs : sequences of increasing floats
        Grid planes along each axis.
    occupied : array_like of bool, shape (len(xs) - 1, len(ys) - 1, len(zs) - 1)
    name : str

    Examples
    --------
    >>> box_grid([0, 2], [0, 3], [0, 4], np.ones((1, 1, 1), bool)).volume
    24.0
    """
    vertices, faces = solids.grid_arrays(xs, ys, zs, occupied)
    return Mesh(vertices, faces, name=name, source="builtin")


def pin_plate(
    nx: int,
    ny: int,
    pitch: float = 7.0,
    width: float = 3.0,
    base: float = 3.0,
    height: float = 6.0,
    margin: float = 2.0,
) -> Mesh:
    """A pin-fin heat sink: a plate with a grid of square pins, every face planar.

    ``nx`` by ``ny`` pins ``width`` square and ``height`` tall at ``pitch`` on a plate
    ``base`` thick with ``margin`` beyond the outer pins' cells (millimetres). Each pin
    has 5 facets (top and four walls), the plate 6 (floor with a hole per pin, bottom,
    four sides): ``5 nx ny + 6`` facets, exactly known geometry, one watertight body (a
    :func:`box_grid`, so every face is cut at the grid planes). The defaults leave 4 mm
    between pins, room for a 0.5 mm sigma-tube to reach every wall. The speed benchmark
    (``scripts/bench_spatial.py``) plans 45 x 45 (10,131 facets) and 142 x 142 (100,826).

    Examples
    --------
    >>> m = pin_plate(3, 2)
    >>> len(m.facets), m.volume == (2 * 2 + 3 * 7) * (2 * 2 + 2 * 7) * 3 + 6 * 9 * 6
    (36, True)
    """
    if min(int(nx), int(ny)) < 1 or not 0 < width < pitch:
        raise PartError("pin_plate: need at least one pin each way and 0 < width < pitch")
    gap = (pitch - width) / 2.0

    def planes(n: int) -> list[float]:
        starts = margin + pitch * np.arange(int(n)) + gap
        inner = np.stack([starts, starts + width], axis=1).reshape(-1)
        return [0.0, *inner.tolist(), 2.0 * margin + pitch * int(n)]

    xs, ys = planes(nx), planes(ny)
    occ = np.zeros((len(xs) - 1, len(ys) - 1, 2), bool)
    occ[:, :, 0] = True
    occ[1:-1:2, 1:-1:2, 1] = True
    return box_grid(xs, ys, [0.0, base, base + height], occ, f"pin-plate-{nx}x{ny}")


def revolved(profile: Sequence[Sequence[float]], sections: int, name: str) -> Mesh:
    """A solid of revolution about z of a (radius, z) profile that starts and ends on the axis.

    Examples
    --------
    >>> round(revolved([[0, 0], [10, 0], [10, 5], [0, 5]], 64, "disc").volume, 1)  # a 64-gon disc
    1568.3
    """
    vertices, faces = solids.revolved_arrays(profile, sections)
    return Mesh(vertices, faces, name=name, source="builtin")


def names() -> list[str]:
    """Names of the built-in spatial parts.

    Examples
    --------
    >>> "block-pocket" in names()
    True
    """
    return solids.names()


def make(name: str) -> Mesh:
    """Build a spatial part by name (:meth:`Mesh.builtin`).

    Raises
    ------
    PartError
        An unknown name.

    Examples
    --------
    >>> make("tetrahedron").n_faces
    4
    """
    return Mesh.builtin(name)
