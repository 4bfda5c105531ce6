"""3-2-1 locating for meshes: the fixture designer's default, as a peer of the planner.

A 3-2-1 fixture puts three locators on a primary datum plane, two on a secondary and
one on a tertiary, the three planes' normals independent: the six contacts fix the six
DOF of a rigid body. Here the datums are the largest facets holding candidates, and the
locators are the candidates on them, spread as far apart as possible.

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> from planner.spatial.probes import spatial_candidates
>>> c = spatial_candidates(Mesh.builtin("block-pocket"), 0.5)
>>> idx = three_two_one_spatial(c, 6)
>>> len(idx), len(set(c.facets[idx].tolist()))
(6, 3)
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["three_two_one_spatial"]


def _spread(points: np.ndarray, m: int) -> list[int]:
    """m of the points spread as far apart as possible: the farthest pair, then the
    point farthest from those taken (for three: the largest triangle among the
    farthest-point picks and an exhaustive search where the facet holds few)."""
    count = len(points)
    if count <= m:
        return list(range(count))
    dist = np.linalg.norm(points[:, None] - points[None], axis=2)
    if m == 3 and count <= 60:
        a, b, c = np.array(list(itertools.combinations(range(count), 3))).T
        area = np.linalg.norm(np.cross(points[b] - points[a], points[c] - points[a]), axis=1)
        t = int(np.argmax(area))
        return [int(a[t]), int(b[t]), int(c[t])]
    a, b = np.unravel_index(int(np.argmax(dist)), dist.shape)
    taken = [int(a), int(b)][:m]
    while len(taken) < m:
        taken.append(int(np.argmax(dist[taken].min(axis=0))))
    return taken


def three_two_one_spatial(cands, k: int) -> np.ndarray:
    """3-2-1 locating for a mesh, extended to k by the next largest facets.

    Three probes on the primary datum (the largest facet holding candidates), two on
    the secondary (the largest not parallel to it), one on the tertiary (the largest
    whose normal is independent of both), each set spread as far apart as possible,
    preferring candidates that travel along the facet's normal. Then one probe per
    facet in order of area, farthest from the contacts already taken, until k.

    Parameters
    ----------
    cands : SpatialCandidates
        A mesh's candidates (their mesh's facets are used).
    k : int
        How many to choose (at most all of them).

    Returns
    -------
    (k,) int array
        Candidate indices, sorted.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.probes import spatial_candidates
    >>> c = spatial_candidates(Mesh.builtin("tetrahedron"), 0.5)
    >>> picks = three_two_one_spatial(c, 6)
    >>> picks.tolist()
    [1, 2, 4, 9, 10, 11]
    >>> sorted(np.bincount(c.facets[picks]).tolist(), reverse=True)[:3]  # 3, 2, 1 per datum
    [3, 2, 1]
    """
    facets = cands.mesh.facets
    ids = np.unique(cands.facets)
    order = ids[np.argsort(-facets.areas[ids], kind="stable")]
    normals = facets.normals
    members = {}
    for f in order:
        idx = np.flatnonzero(cands.facets == f)
        along = -cands.directions[idx] @ normals[f]
        members[int(f)] = idx[along >= along.max() - 1e-9]  # normal (or most nearly) beams
    datums: list[int] = []
    for f in order:
        n = normals[int(f)]
        if not datums:
            datums.append(int(f))
        elif len(datums) == 1 and np.linalg.norm(np.cross(n, normals[datums[0]])) > 1e-3:
            datums.append(int(f))
        elif len(datums) == 2 and abs(np.linalg.det(np.array([*normals[datums], n]))) > 1e-3:
            datums.append(int(f))
            break
    chosen: list[int] = []
    for f, m in zip(datums, (3, 2, 1), strict=False):
        idx = members[f]
        chosen += [int(idx[i]) for i in _spread(cands.contacts[idx], m)]
    # Extension: facets by area, round robin, each time the candidate farthest away.
    while len(chosen) < k and len(chosen) < len(cands):
        before = len(chosen)
        for f in order:
            if len(chosen) >= k:
                break
            idx = np.setdiff1d(np.flatnonzero(cands.facets == f), chosen)
            if len(idx):
                gap = np.linalg.norm(
                    cands.contacts[idx][:, None] - cands.contacts[chosen][None], axis=2
                ).min(axis=1)
                chosen.append(int(idx[int(np.argmax(gap))]))
        if len(chosen) == before:
            break
    return np.sort(np.array(chosen[:k]))
