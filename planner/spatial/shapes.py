"""Built-in spatial parts, sized in millimetres like real small parts.

``block-pocket`` (a 60 x 40 x 20 block with a 30 x 20 x 10 pocket in its top),
``l-bracket`` (an L profile 40 x 30, 10 thick, extruded 20), ``stepped-shaft`` (radius
10 for 20, then radius 6 for 25, as 16-sided prisms: each side panel a narrow facet)
and ``tetrahedron`` (the corner of a 20 mm cube).

Rectilinear parts come from :func:`box_grid`, which any test or caller can use to
build a union of grid cells (thin ribs, plates) with exactly coplanar faces.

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
import trimesh

from planner.errors import PartError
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
    axes = [np.asarray(a, float) for a in (xs, ys, zs)]
    occ = np.asarray(occupied, bool)
    shape = tuple(len(a) - 1 for a in axes)
    if occ.shape != shape or any((np.diff(a) <= 0).any() for a in axes):
        raise PartError(f"box_grid: need increasing planes and an occupancy array of {shape}")
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    dims = tuple(len(a) for a in axes)
    padded = np.pad(occ, 1)
    quads = []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        for side in (1, -1):
            step = [0, 0, 0]
            step[a] = side
            nb = np.roll(padded, -side, axis=a)[1:-1, 1:-1, 1:-1]
            cells = np.argwhere(occ & ~nb)
            base = cells.copy()
            if side == 1:
                base[:, a] += 1
            corner = []
            for db, dc in ((0, 0), (1, 0), (1, 1), (0, 1)):
                q = base.copy()
                q[:, b] += db
                q[:, c] += dc
                corner.append(np.ravel_multi_index(q.T, dims))
            quad = np.stack(corner, axis=1)
            quads.append(quad if side == 1 else quad[:, ::-1])
    quads = np.concatenate(quads)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    used, inverse = np.unique(faces, return_inverse=True)
    return Mesh(nodes[used], inverse.reshape(-1, 3), name=name, source="builtin")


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
    tm = trimesh.creation.revolve(np.asarray(profile, float), sections=int(sections))
    return Mesh(tm.vertices, tm.faces, name=name, source="builtin")


def _block_pocket() -> Mesh:
    occ = np.ones((3, 3, 2), bool)
    occ[1, 1, 1] = False
    return box_grid([0, 15, 45, 60], [0, 10, 30, 40], [0, 10, 20], occ, "block-pocket")


def _l_bracket() -> Mesh:
    occ = np.ones((2, 2, 1), bool)
    occ[1, 1, 0] = False
    return box_grid([0, 10, 40], [0, 10, 30], [0, 20], occ, "l-bracket")


def _stepped_shaft() -> Mesh:
    profile = [[0, 0], [10, 0], [10, 20], [6, 20], [6, 45], [0, 45]]
    return revolved(profile, 16, "stepped-shaft")


def _tetrahedron() -> Mesh:
    v = np.array([[0, 0, 0], [20, 0, 0], [0, 20, 0], [0, 0, 20]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return Mesh(v, f, name="tetrahedron", source="builtin")


_BUILDERS = {
    "block-pocket": _block_pocket,
    "l-bracket": _l_bracket,
    "stepped-shaft": _stepped_shaft,
    "tetrahedron": _tetrahedron,
}


def names() -> list[str]:
    """Names of the built-in spatial parts.

    Examples
    --------
    >>> "block-pocket" in names()
    True
    """
    return list(_BUILDERS)


def make(name: str) -> Mesh:
    """Build a spatial part by name.

    Raises
    ------
    PartError
        An unknown name.

    Examples
    --------
    >>> make("tetrahedron").n_faces
    4
    """
    key = str(name).strip().lower()
    if key not in _BUILDERS:
        raise PartError(f"unknown spatial part {name!r}; built-ins: {', '.join(_BUILDERS)}")
    return _BUILDERS[key]()
