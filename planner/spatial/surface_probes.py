"""Probes on curved, tessellated surfaces: the whole sigma-tube on one smooth patch.

Where a facet is too small for the sigma-tube (a gear tooth's flank, a shaft's cylinder),
:func:`planner.spatial.probes.spatial_candidates` falls back to these: probes at
triangle centroids whose whole corridor stays on one smooth patch
(:mod:`planner.spatial.patches`) facing the beam, so that the first hit is on the patch
in every pose and the reading is continuous and piecewise linear in the pose. Their
certificate rows are in :mod:`planner.certificate.surface`.

Rules 1-2, their proof and the placement: docs/theory/spatial.md#theory-surface-probes

Examples
--------
>>> import math
>>> from planner.spatial.mesh import Mesh
>>> m = Mesh.builtin("stepped-shaft")
>>> c = patch_candidates(m, m.patches.members[0], theta=0.5 / m.radius, h=math.sqrt(2) * 0.5)
>>> len(c["faces"]) > 0, bool((m.patches.face_patch[c["faces"]] == 0).all())
(True, True)
"""

from __future__ import annotations

import math

import numpy as np

from planner.spatial.patches import faces_near

__all__ = ["patch_candidates", "patch_corridors"]

# Placements keep this relative margin beyond the proven radius (as for facets).
_MARGIN = 1e-6
# At most this many placements per cell of the thinning grid are tried, best first.
_TRIES = 2


def patch_corridors(contacts, directions, normals, theta: float, h: float):
    """Starts and corridor ends ``(s, e)`` of patch probes.

    Derivation: docs/theory/spatial.md#theory-surface-probes

    Parameters
    ----------
    contacts, directions, normals : numpy.ndarray, shape (k, 3)
        Nominal contacts, unit travel directions and the contact triangles' normals.
    theta, h : float
        Largest rotation and largest point motion over the sigma-ball.

    Examples
    --------
    >>> s, e = patch_corridors([[0, 0, 0.0]], [[0, 0, -1.0]], [[0, 0, 1.0]], theta=0.0, h=1.0)
    >>> s.tolist(), e.round(6).tolist()
    ([[0.0, 0.0, 2.0]], [[0.0, 0.0, -2.000001]])
    """
    c = -np.einsum("ij,ij->i", normals, directions)
    # D_min: how squarely f faces the beam in the worst pose (theory-surface-probes).
    c_min = np.sin(np.arcsin(np.clip(c, 0.0, 1.0)) - theta)
    with np.errstate(divide="ignore"):
        reach = h + h / np.where(c_min > 0, c_min, 0.0) * (1.0 + _MARGIN)
    # 2 h / c_f back along l puts s 2 h off f's plane; rule 2 checks every triangle.
    t0 = 2.0 * h / np.maximum(c, 1e-300)
    return contacts - t0[:, None] * directions, contacts + reach[:, None] * directions


def patch_candidates(
    mesh,
    faces,
    theta: float,
    h: float,
    allowed: np.ndarray | None = None,
    cell: float | None = None,
) -> dict:
    """Valid patch probes at the centroids of some of ``faces``, a few per grid cell.

    Parameters
    ----------
    mesh : Mesh
    faces : array_like of int
        Triangles that may hold a contact (kept slivers are ignored).
    theta, h : float
        Largest rotation and largest point motion over the sigma-ball.
    allowed : numpy.ndarray, shape (d, 3), optional
        Travel directions; None for each triangle's inward normal.
    cell : float, optional
        Edge of the thinning grid: at most one probe per cell and direction bin (default
        the larger of the tube's diameter and R / 30).

    Returns
    -------
    dict
        ``starts``, ``directions``, ``contacts`` (k, 3), ``faces``, ``patches`` (k,) and
        ``tried``: the patches that had placements, valid or not.

    Examples
    --------
    >>> import math
    >>> from planner.spatial.mesh import Mesh
    >>> m = Mesh.builtin("stepped-shaft")
    >>> c = patch_candidates(m, m.patches.members[0], theta=0.5 / m.radius, h=math.sqrt(2) * 0.5)
    >>> len(c["faces"]) > 0, bool((m.patches.face_patch[c["faces"]] == 0).all())
    (True, True)
    """
    faces = np.asarray(faces, np.int64).reshape(-1)
    # Kept slivers hold no contact: rule 1 counts them offending on any corridor.
    faces = faces[~mesh.degenerate[faces]]
    patch = mesh.patches.face_patch
    normals = mesh.face_normals
    sin_th = math.sin(theta)
    if allowed is None:
        pf, pd = faces, -normals[faces]
    else:
        dots = normals[faces] @ allowed.T
        # Rule 1 for f itself: it faces the beam in every pose (1e-12: rounding).
        i, j = np.nonzero(dots < -sin_th - 1e-12)
        pf, pd = faces[i], allowed[j]
    keep = -np.einsum("ij,ij->i", normals[pf], pd) > sin_th + 1e-12
    pf, pd = pf[keep], pd[keep]
    contacts = mesh.triangles[pf].mean(axis=1)
    tried = np.unique(patch[pf])
    if cell is None:
        cell = max(4.0 * h, mesh.radius / 30.0)
    # Thin: one placement per cell and direction bin, the best-facing first.
    facing = -np.einsum("ij,ij->i", normals[pf], pd)
    key = np.hstack([np.floor(contacts / cell), np.floor(pd * 2.0), patch[pf, None]])
    order = np.lexsort((-facing, *key.T[::-1]))
    key, pf, pd, contacts = key[order], pf[order], pd[order], contacts[order]
    new = np.concatenate([[True], np.any(key[1:] != key[:-1], axis=1)])[: len(key)]
    group = np.cumsum(new) - 1
    rank_in = np.arange(len(group)) - np.flatnonzero(new)[group]
    done = np.zeros(len(group), bool)
    chosen = []
    for attempt in range(_TRIES):
        idx = np.flatnonzero((rank_in == attempt) & ~done[group])
        if not len(idx):
            break
        ok = _valid(mesh, pf[idx], pd[idx], contacts[idx], theta, h)
        done[group[idx[ok]]] = True
        chosen.append(idx[ok])
    sel = np.sort(np.concatenate(chosen)) if chosen else np.zeros(0, np.int64)
    pf, pd, contacts = pf[sel], pd[sel], contacts[sel]
    starts, _ = patch_corridors(contacts, pd, normals[pf], theta, h)
    return {
        "starts": starts,
        "directions": pd,
        "contacts": contacts,
        "faces": pf,
        "patches": patch[pf],
        "tried": tried,
    }


def _valid(mesh, faces, dirs, contacts, theta: float, h: float) -> np.ndarray:
    """Rules 1 and 2 (docs/theory/spatial.md#theory-surface-probes), over placements."""
    normals = mesh.face_normals
    patch = mesh.patches.face_patch
    sin_th = math.sin(theta)
    starts, ends = patch_corridors(contacts, dirs, normals[faces], theta, h)

    def offending(ci, tj):
        # Facing triangles of the probe's own patch are allowed anywhere on the corridor.
        same = patch[tj] == patch[faces[ci]]
        faces_beam = -np.einsum("ij,ij->i", normals[tj], dirs[ci]) > sin_th + 1e-12
        return ~(same & faces_beam & ~mesh.degenerate[tj])

    bad = np.zeros(len(faces), bool)
    ci, _ = faces_near(mesh, starts, ends, h, select=offending)
    bad[ci] = True
    # Rule 2: the start and the end farther than h from every triangle.
    for point in (starts, ends):
        ci, _ = faces_near(mesh, point, point, h)
        bad[ci] = True
    return ~bad
