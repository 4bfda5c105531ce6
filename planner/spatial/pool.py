"""The candidates a large spatial cover needs: per beam class, the extreme lever arms.

Probes of one beam class (same direction l, same facet normal n) differ only through
``p x n``, so a probe whose ``p x n`` is inside its class's hull adds nothing to
``conv(+-G)``: :func:`class_hull_pool` keeps the hull vertices, and Gamma_all of the
pool is that of every candidate. Plans of more than :data:`POOL_ABOVE` candidates cover
the pool (the principled limit, stated in the plan's notes).

Derivation and its caveats: docs/theory/spatial.md#theory-spatial-pool

Examples
--------
>>> from planner.spatial.shapes import pin_plate
>>> from planner.spatial.probes import spatial_candidates
>>> c = spatial_candidates(pin_plate(4, 4), sigma=0.5)
>>> keep = class_hull_pool(c)
>>> len(c), len(keep)
(536, 32)
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

__all__ = ["class_hull_pool", "POOL_ABOVE"]

#: Spatial plans of more candidates than this cover the pool of :func:`class_hull_pool`.
POOL_ABOVE = 20_000


def class_hull_pool(cands) -> np.ndarray:
    """Indices (sorted) of the candidates that are hull vertices of their beam class.

    Parameters
    ----------
    cands : SpatialCandidates

    Returns
    -------
    numpy.ndarray of int
        Every candidate of a class of at most 3, and the vertices of the 2-D hull of
        ``p x n`` in larger classes (docs/theory/spatial.md#theory-spatial-pool).

    Examples
    --------
    >>> from planner.spatial.shapes import pin_plate
    >>> from planner.spatial.probes import spatial_candidates
    >>> c = spatial_candidates(pin_plate(4, 4), sigma=0.5)
    >>> len(c), len(class_hull_pool(c))
    (536, 32)
    """
    n_all = len(cands)
    if n_all == 0:
        return np.zeros(0, np.int64)
    key = np.hstack([cands.normals, cands.directions])
    # Classes: equal rows of (n, l), found by a lexicographic sort (np.unique's row mode
    # is far slower on half a million rows).
    order = np.lexsort(key.T[::-1])
    splits = np.flatnonzero((key[order][1:] != key[order][:-1]).any(axis=1)) + 1
    # p x n: the only part of the gradient that differs within a class (theory-spatial-pool).
    arm = np.cross(cands.contacts - cands.mesh.centroid, cands.normals)
    keep = []
    for members in np.split(order, splits):
        # Small classes are kept whole (keeping more never changes Gamma_all).
        if len(members) <= 3:
            keep.append(members)
            continue
        keep.append(members[_hull_vertices(arm[members], cands.normals[members[0]])])
    return np.sort(np.concatenate(keep))


def _hull_vertices(arm: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of points of the plane perpendicular to ``normal``."""
    # A basis of the plane normal to n, from the axis least aligned with n.
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    xy = np.stack([arm @ u, arm @ np.cross(normal, u)], axis=1)
    try:
        return np.asarray(ConvexHull(xy).vertices, np.int64)
    except QhullError:
        # Flat: the points lie on a line (or are one point), whose two ends span it;
        # anything else qhull refuses is kept whole.
        centred = xy - xy.mean(axis=0)
        _, sv, vt = np.linalg.svd(centred, full_matrices=False)
        t = centred @ vt[0]
        # Collinear to rounding: the line's two ends span every point of the class.
        if len(sv) < 2 or sv[-1] <= 1e-12 * max(sv[0], 1e-300):
            return np.unique([int(np.argmin(t)), int(np.argmax(t))])
        return np.arange(len(xy))
