"""The built-in spatial parts as arrays: vertices and faces of closed triangle meshes.

``block-pocket`` (a 60 x 40 x 20 block with a 30 x 20 x 10 pocket in its top),
``l-bracket`` (an L profile 40 x 30, 10 thick, extruded 20), ``stepped-shaft`` (radius
10 for 20, then radius 6 for 25, as 16-sided prisms: each side panel a narrow facet)
and ``tetrahedron`` (the corner of a 20 mm cube), in millimetres.

Arrays only, so that :meth:`planner.spatial.mesh.Mesh.builtin` can build from them
without this module knowing the mesh class; :mod:`planner.spatial.shapes` offers the
same builders returning meshes.

Examples
--------
>>> names()
['block-pocket', 'l-bracket', 'stepped-shaft', 'tetrahedron']
>>> vertices, faces, name = solid("Tetrahedron")
>>> vertices.shape, faces.shape, name
((4, 3), (4, 3), 'tetrahedron')
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import trimesh

from planner.errors import PartError

__all__ = ["grid_arrays", "revolved_arrays", "solid", "names"]

Arrays = tuple[np.ndarray, np.ndarray]


def grid_arrays(
    xs: Sequence[float], ys: Sequence[float], zs: Sequence[float], occupied: np.ndarray
) -> Arrays:
    """Vertices and faces of the union of the occupied cells of a rectilinear grid.

    Parameters
    ----------
    xs, ys, zs : sequences of increasing floats
        Grid planes along each axis.
    occupied : array_like of bool, shape (len(xs) - 1, len(ys) - 1, len(zs) - 1)

    Raises
    ------
    PartError
        Planes not increasing, or an occupancy array of another shape.

    Examples
    --------
    >>> v, f = grid_arrays([0, 2], [0, 3], [0, 4], np.ones((1, 1, 1), bool))
    >>> v.shape, f.shape
    ((8, 3), (12, 3))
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
    return nodes[used], inverse.reshape(-1, 3)


def revolved_arrays(profile: Sequence[Sequence[float]], sections: int) -> Arrays:
    """Vertices and faces of a solid of revolution about z of a (radius, z) profile.

    The profile starts and ends on the axis.

    Examples
    --------
    >>> v, f = revolved_arrays([[0, 0], [10, 0], [10, 5], [0, 5]], 8)
    >>> len(f) > 0, bool(np.allclose(np.hypot(v[:, 0], v[:, 1]).max(), 10))
    (True, True)
    """
    tm = trimesh.creation.revolve(np.asarray(profile, float), sections=int(sections))
    return np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64)


def _block_pocket() -> Arrays:
    occ = np.ones((3, 3, 2), bool)
    occ[1, 1, 1] = False
    return grid_arrays([0, 15, 45, 60], [0, 10, 30, 40], [0, 10, 20], occ)


def _l_bracket() -> Arrays:
    occ = np.ones((2, 2, 1), bool)
    occ[1, 1, 0] = False
    return grid_arrays([0, 10, 40], [0, 10, 30], [0, 20], occ)


def _stepped_shaft() -> Arrays:
    profile = [[0, 0], [10, 0], [10, 20], [6, 20], [6, 45], [0, 45]]
    return revolved_arrays(profile, 16)


def _tetrahedron() -> Arrays:
    v = np.array([[0, 0, 0], [20, 0, 0], [0, 20, 0], [0, 0, 20]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return v, f


_BUILDERS: dict[str, Callable[[], Arrays]] = {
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


def solid(name: str) -> tuple[np.ndarray, np.ndarray, str]:
    """The vertices, faces and canonical (lower-case) name of a built-in spatial part.

    Raises
    ------
    PartError
        An unknown name.

    Examples
    --------
    >>> solid("cube")
    Traceback (most recent call last):
    ...
    planner.errors.PartError: unknown spatial part 'cube'; built-ins: block-pocket, ...
    """
    key = str(name).strip().lower()
    if key not in _BUILDERS:
        raise PartError(f"unknown spatial part {name!r}; built-ins: {', '.join(_BUILDERS)}")
    vertices, faces = _BUILDERS[key]()
    return vertices, faces, key
