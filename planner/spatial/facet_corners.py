"""Contact points near facet corners, at least u from the facet's boundary (rule 2).

The candidates of :func:`planner.spatial.probes.spatial_candidates` sit as near as rule 2
allows to each corner of each facet (thesis 4.2): on the bisectors for one-triangle
facets (:func:`triangle_corner_contacts`), and on the inner offset of the facet polygon
otherwise (:func:`polygon_corner_contacts`, vectorized over facets). Every point is
checked exactly: inside its facet, at least u from its boundary.

At a reflex corner the offset's arc is a chain of chords whose midpoints are all
nearest to the corner; shapely returns the first in ring order, so big facets (more
than :data:`BIG_RING` corners, searched through STR trees) may pick another of these
equidistant points than a whole-polygon search would.

Examples
--------
>>> import numpy as np
>>> tri = np.array([[[0.0, 0, 0], [4, 0, 0], [0, 4, 0]]])
>>> pts, fits = triangle_corner_contacts(tri, np.array([0.5]))
>>> pts.shape, bool(fits[0]), pts[0, 0].round(6).tolist()
((1, 3, 3), True, [0.5, 0.5, 0.0])
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["triangle_corner_contacts", "polygon_corner_contacts", "BIG_RING", "SAME_POINT_RTOL"]

#: Above this many boundary corners a facet's nearest points and distances go through
#: an STR tree of its edges (the plain calls are linear in the corners per corner).
BIG_RING = 2000
#: Contact points of one facet closer than this (fraction of R) are one candidate.
SAME_POINT_RTOL = 1e-7


def triangle_corner_contacts(tri: np.ndarray, u: np.ndarray):
    """Points at distance u from both edges at each corner, and which triangles fit them.

    Parameters
    ----------
    tri : numpy.ndarray, shape (n, 3, 3)
        Triangles (vertex rows).
    u : numpy.ndarray, shape (n,)
        Distance each contact keeps from the triangle's edges.

    Returns
    -------
    contacts : numpy.ndarray, shape (n, 3, 3)
        Per triangle and corner, the point on the corner's bisector at u from both edges.
    fits : numpy.ndarray of bool, shape (n,)
        The triangle's inradius exceeds u: then its three points lie inside it, at least
        u from every edge.

    Examples
    --------
    >>> tri = np.array([[[0.0, 0, 0], [4, 0, 0], [0, 4, 0]]])
    >>> pts, fits = triangle_corner_contacts(tri, np.array([0.5]))
    >>> bool(fits[0]), pts[0, 0].round(6).tolist()
    (True, [0.5, 0.5, 0.0])
    """
    out = np.empty_like(tri)
    for i in range(3):
        a, b, c = tri[:, i], tri[:, (i + 1) % 3], tri[:, (i + 2) % 3]
        e1 = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
        e2 = (c - a) / np.linalg.norm(c - a, axis=1)[:, None]
        half_sin = np.linalg.norm(e1 - e2, axis=1) / 2.0
        bis = e1 + e2
        bis /= np.linalg.norm(bis, axis=1)[:, None]
        out[:, i] = a + (u / half_sin)[:, None] * bis
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    perimeter = sum(np.linalg.norm(tri[:, (i + 1) % 3] - tri[:, i], axis=1) for i in range(3))
    return out, area2 / perimeter > u


def polygon_corner_contacts(facets, ks: np.ndarray, us: np.ndarray):
    """Contacts near each corner of multi-triangle facets, at least u from the boundary.

    For facet ``ks[i]`` with radius ``us[i]``: the points of its inner offset nearest to
    each corner of its boundary, kept where they are checked exactly to lie inside it,
    at least u from its boundary. Vectorized over facets (shapely's array functions);
    facets with more than :data:`BIG_RING` corners find the nearest points through an
    STR tree of the offset's edges, not against the whole polygon per corner.

    Parameters
    ----------
    facets : Facets
    ks : numpy.ndarray of int
        Facets (repeats allowed, one per beam direction).
    us : numpy.ndarray
        The distance each one's contacts keep from its boundary.

    Returns
    -------
    owner : numpy.ndarray of int, shape (m,)
        Index into ``ks`` of each contact.
    contacts : numpy.ndarray, shape (m, 3)

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> f = Mesh.builtin("block-pocket").facets
    >>> top = np.array([int(np.argmax(f.areas))])
    >>> owner, pts = polygon_corner_contacts(f, top, np.array([0.75]))
    >>> pts.shape, bool((owner == 0).all())
    ((12, 3), True)
    """
    ks = np.asarray(ks, np.int64)
    us = np.asarray(us, float)
    if not len(ks):
        return np.zeros(0, np.int64), np.zeros((0, 3))
    polys = facets.polygons(ks)
    # The offset's arcs are chords (inside the true offset): shrink a little more, then
    # check every point exactly against the boundary.
    inner = shapely.buffer(polys, -us * 1.02, quad_segs=8)
    boundary = shapely.boundary(polys)
    scale = float(facets.mesh.radius)
    corners, owner, inward, reflex = _corners(polys)
    n_corners = np.bincount(owner, minlength=len(ks))
    empty = shapely.is_empty(inner)
    small = ~empty & (n_corners <= BIG_RING)
    sel = small[owner]
    near = np.full(corners.shape, np.nan)
    if sel.any():
        lines = shapely.shortest_line(inner[owner[sel]], shapely.points(corners[sel]))
        near[sel] = shapely.get_coordinates(lines)[0::2]
    for i in np.flatnonzero(~empty & ~small):
        rows = np.flatnonzero(owner == i)
        near[rows] = _nearest_on(inner[i], corners[rows])
    # Every point of the offset's arc around a reflex corner is nearest to it (a tie that
    # rounding breaks differently in each unit): take the arc's middle, on the bisector.
    arc = reflex & ~np.isnan(near[:, 0])
    near[arc] = corners[arc] + (1.02 * us[owner[arc]])[:, None] * inward[arc]
    keep = ~np.isnan(near[:, 0])
    owner, near = owner[keep], near[keep]
    # One point per facet and position (neighbouring corners can share one), in the
    # order (facet, then x, then y).
    order = np.lexsort((near[:, 1], near[:, 0], owner))
    owner, near = owner[order], near[order]
    new = _first_of_clusters(owner, near, SAME_POINT_RTOL * scale)
    owner, near = owner[new], near[new]
    ok = _far_from(boundary, owner, near, us[owner])
    ok &= _inside(polys, owner, near)
    owner, near = owner[ok], near[ok]
    origins, bases = facets.frames()
    k = ks[owner]
    return owner, origins[k] + np.einsum("ij,ijk->ik", near, bases[k])


def _edges(geom) -> np.ndarray:
    """The edges of a polygonal region's rings, or of a boundary's lines, as line strings."""
    parts = shapely.get_parts(geom)
    polygonal = shapely.get_type_id(parts) == 3
    rings = np.concatenate([shapely.get_rings(parts[polygonal]), parts[~polygonal]])
    xy, ring = shapely.get_coordinates(rings, return_index=True)
    # Consecutive coordinates of one ring are an edge.
    same = ring[1:] == ring[:-1]
    return shapely.linestrings(np.stack([xy[:-1][same], xy[1:][same]], axis=1))


def _nearest_on(region, points: np.ndarray) -> np.ndarray:
    """Nearest points of a polygonal region to points outside it, through an STR tree of
    its edges (the nearest point of a region to an outside point is on its boundary)."""
    edges = _edges(region)
    tree = shapely.STRtree(edges)
    pts = shapely.points(points)
    qi, ej = tree.query_nearest(pts, all_matches=False)
    out = np.full(points.shape, np.nan)
    out[qi] = shapely.get_coordinates(shapely.shortest_line(edges[ej], pts[qi]))[0::2]
    return out


def _inside(polys: np.ndarray, owner: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """True where each point lies inside its facet's polygon (a big one prepared once)."""
    inside = np.zeros(len(pts), bool)
    counts = np.bincount(owner, minlength=len(polys))
    small = counts[owner] <= BIG_RING
    if small.any():
        inside[small] = shapely.contains_xy(polys[owner[small]], pts[small, 0], pts[small, 1])
    for i in np.unique(owner[~small]):
        rows = np.flatnonzero(owner == i)
        shapely.prepare(polys[i])
        inside[rows] = shapely.contains_xy(polys[i], pts[rows, 0], pts[rows, 1])
    return inside


def _far_from(boundary: np.ndarray, owner: np.ndarray, pts: np.ndarray, u: np.ndarray):
    """True where each point is at least u from its facet's boundary (exact distances;
    facets with many corners through an STR tree of their edges)."""
    ok = np.zeros(len(pts), bool)
    n_corners = shapely.get_num_coordinates(boundary)
    small = n_corners[owner] <= BIG_RING
    if small.any():
        ok[small] = shapely.distance(shapely.points(pts[small]), boundary[owner[small]]) >= u[small]
    for i in np.unique(owner[~small]):
        rows = np.flatnonzero(owner == i)
        edges = _edges(boundary[i])
        p = shapely.points(pts[rows])
        qi, ej = shapely.STRtree(edges).query(p, predicate="dwithin", distance=u[rows].max())
        d = shapely.distance(p[qi], edges[ej])
        bad = np.zeros(len(rows), bool)
        bad[qi[d < u[rows][qi]]] = True
        ok[rows] = ~bad
    return ok


def _first_of_clusters(owner: np.ndarray, pts: np.ndarray, tol: float) -> np.ndarray:
    """Mask of the first point of each cluster of one facet's points within ``tol``.

    A tolerance of the part's size, not exact equality: the corners of a facet stored
    in float32 (STL) meet the inner offset at points that differ by rounding, and which
    ones coincide must not depend on the unit the part is drawn in.
    """
    keep = np.ones(len(owner), bool)
    if len(owner) < 2:
        return keep
    # Facets apart by far more than tol in a third coordinate: pairs stay within one.
    spread = float(np.ptp(pts, axis=0).max()) + 1.0
    lifted = np.column_stack([pts, owner * (4.0 * spread + 4.0 * tol)])
    pairs = cKDTree(lifted).query_pairs(tol, output_type="ndarray")
    if not len(pairs):
        return keep
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(owner),) * 2)
    labels = connected_components(graph, directed=False)[1]
    first = np.full(labels.max() + 1, len(owner))
    np.minimum.at(first, labels, np.arange(len(owner)))
    keep[:] = False
    keep[first] = True
    return keep


def _corners(polys: np.ndarray):
    """The corners of each polygon's rings, with their owner, inward bisector and whether
    the polygon's angle there exceeds 180 degrees (a reflex corner)."""
    rings, owner = shapely.get_rings(polys, return_index=True)
    hole = np.ones(len(rings), bool)
    hole[np.unique(owner, return_index=True)[1]] = False  # each polygon's first ring
    left_inside = shapely.is_ccw(rings) != hole
    coords, ring = shapely.get_coordinates(rings, return_index=True)
    # Drop each ring's closing point; neighbours wrap within the ring.
    last = np.r_[ring[1:] != ring[:-1], True]
    coords, ring = coords[~last], ring[~last]
    start = np.flatnonzero(np.r_[True, ring[1:] != ring[:-1]])
    size = np.diff(np.r_[start, len(ring)])
    pos = np.arange(len(ring)) - np.repeat(start, size)
    base = np.repeat(start, size)
    prev = coords[base + (pos - 1) % np.repeat(size, size)]
    nxt = coords[base + (pos + 1) % np.repeat(size, size)]
    t_in = _unit(coords - prev)
    t_out = _unit(nxt - coords)
    sign = np.where(left_inside[ring], 1.0, -1.0)[:, None]
    # Inward normals of the two edges (left of travel when the inside is on the left).
    n_in = sign * np.column_stack([-t_in[:, 1], t_in[:, 0]])
    n_out = sign * np.column_stack([-t_out[:, 1], t_out[:, 0]])
    inward = _unit(n_in + n_out)
    turn = sign[:, 0] * (t_in[:, 0] * t_out[:, 1] - t_in[:, 1] * t_out[:, 0])
    return coords, owner[ring], inward, turn < -1e-9


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
