"""Independent oracles: exact ray casting, pose sampling, Gamma by duality, worst pairs.

Nothing here uses the planner's validity, reading-model or gradient code: rays are cast
against the displaced part by the exact backends of :mod:`planner.raycast`, which the
planner's reading models do not use (line segments and exact circles for planar
boundaries, every triangle of a mesh in float64), or here from scratch (the moving
polygon for conveyor beams, a polygon's outline by shapely); Gamma is computed from the
dual side (the gauge of conv(+-g) by linear programs), so a check built on these does
not share a bug with what it checks.

Examples
--------
>>> import numpy as np
>>> from planner.planar.part import Part
>>> square = Part([[0.0, 0], [2, 0], [2, 2], [0, 2]])
>>> t, feature = feature_hits(square, [0.0, 0.0, 0.0], [[1.0, 5.0]], [[0.0, -1.0]])
>>> float(t[0]), int(feature[0])
(3.0, 2)
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import shapely
from scipy.optimize import linprog, minimize
from scipy.spatial import ConvexHull, QhullError

from planner.core.displacement import norm_values, parse_norm
from planner.raycast import PolygonCaster, TriangleCaster
from planner.raycast import sample_ball as _sample_planar_ball
from planner.spatial.mesh import rotation_matrix

__all__ = [
    "displaced_vertices",
    "first_hits",
    "sample_ball",
    "ball_extremes",
    "feature_hits",
    "beam_crossings",
    "boundary_crossings",
    "first_hit_on_polygon",
    "gamma_oracle",
    "dual_gamma",
    "worst_pair",
    "OutlineReadings",
]


# -- meshes -----------------------------------------------------------------------------
def displaced_vertices(mesh, w: np.ndarray) -> np.ndarray:
    """Vertices of ``mesh`` at the weighted displacement ``w = (x, y, z, R r)``.

    Rotation by the rotation vector r about the volume centroid, then translation.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> tet = Mesh.builtin("tetrahedron")
    >>> v = displaced_vertices(tet, [1.0, 0, 0, 0, 0, 0])
    >>> bool(np.allclose(v - tet.vertices, [1.0, 0, 0]))
    True
    """
    w = np.asarray(w, float)
    d = np.concatenate([w[:3], w[3:] / mesh.radius])
    Q = rotation_matrix(d[3:])
    c = mesh.centroid
    return (mesh.vertices - c) @ Q.T + c + d[:3]


def first_hits(vertices, faces, starts, dirs):
    """First hit of each ray on a triangle mesh (Moller-Trumbore over every triangle).

    The exact triangle backend, :class:`planner.raycast.TriangleCaster`.

    Returns
    -------
    dist : numpy.ndarray, shape (k,)
        Distance along each ray, ``inf`` for a miss.
    face : numpy.ndarray of int, shape (k,)
        The triangle hit, -1 for a miss.

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> dist, face = first_hits(v, np.array([[0, 1, 2]]), [[0.2, 0.2, 3.0], [5, 5, 3]],
    ...                         [[0, 0, -1.0], [0, 0, -1]])
    >>> dist.tolist(), face.tolist()
    ([3.0, inf], [0, -1])
    """
    hits = TriangleCaster(vertices, faces).cast(starts, dirs)
    return hits.distance, hits.feature


# -- poses ------------------------------------------------------------------------------
def sample_ball(rng, count: int, sigma: float, norm: str = "2", dim: int = 6) -> np.ndarray:
    """Weighted displacements in the sigma-ball of the m-norm: half on its boundary.

    Examples
    --------
    >>> w = sample_ball(np.random.default_rng(0), 4, 0.5, "inf", dim=3)
    >>> w.shape, float(np.abs(w[0]).max()), bool((np.abs(w) <= 0.5 + 1e-12).all())
    ((4, 3), 0.5, True)
    """
    if norm == "2":
        x = rng.normal(size=(count, dim))
        x /= np.linalg.norm(x, axis=1)[:, None]
    elif norm == "inf":
        x = rng.uniform(-1, 1, size=(count, dim))
        x /= np.abs(x).max(axis=1)[:, None]
    else:
        x = rng.laplace(size=(count, dim))
        x /= np.abs(x).sum(axis=1)[:, None]
    radius = np.where(np.arange(count) % 2 == 0, 1.0, rng.uniform(0, 1, count) ** (1 / dim))
    return sigma * x * radius[:, None]


def _argmax_on_ball(c: np.ndarray, sigma: float, norm: str) -> np.ndarray:
    """The point of the m-norm sigma-ball where ``c . w`` is largest (rows of c)."""
    c = np.atleast_2d(np.asarray(c, float))
    if norm == "2":
        n = np.linalg.norm(c, axis=1, keepdims=True)
        return sigma * c / np.where(n > 0, n, 1.0)
    if norm == "inf":
        return sigma * np.where(c >= 0, 1.0, -1.0)
    out = np.zeros_like(c)
    j = np.abs(c).argmax(axis=1)
    out[np.arange(len(c)), j] = sigma * np.where(c[np.arange(len(c)), j] >= 0, 1.0, -1.0)
    return out


def ball_extremes(sigma: float, norm: str, dim: int, functionals=None) -> np.ndarray:
    """Extreme weighted poses of the sigma-ball: its vertices, the largest pure
    rotations, and the maximizers of each given linear functional (both signs).

    For the 1- and inf-norms the ball's vertices are its extreme points (``+-sigma e_i``
    and the ``2^d`` corners); for the 2-norm the axis points and the normalized corners
    stand for them. A probe's worst poses are where its reading, or the slide of its
    contact along the feature, is largest: pass those functionals.

    Examples
    --------
    >>> w = ball_extremes(0.5, "inf", 3)
    >>> len(w), float(np.abs(w).max())
    (14, 0.5)
    >>> ball_extremes(1.0, "2", 3, functionals=[[3.0, 4.0, 0.0]])[-2:].tolist()
    [[0.6, 0.8, 0.0], [-0.6, -0.8, 0.0]]
    """
    norm = parse_norm(norm)
    axes = np.vstack([np.eye(dim), -np.eye(dim)]) * sigma
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * dim, indexing="ij")).reshape(dim, -1).T
    if norm == "1":
        rows = [axes]
    else:
        scale = 1.0 if norm == "inf" else 1.0 / math.sqrt(dim)
        rows = [axes, sigma * scale * corners]
    if functionals is not None and len(functionals):
        c = np.asarray(functionals, float).reshape(-1, dim)
        rows.append(_argmax_on_ball(np.vstack([c, -c]), sigma, norm))
        # Interleave +c and -c so each functional's pair is adjacent.
        both = rows.pop()
        k = len(c)
        rows.append(np.stack([both[:k], both[k:]], axis=1).reshape(-1, dim))
    return np.vstack(rows)


# -- planar parts -----------------------------------------------------------------------
def feature_hits(part, displacement, starts, directions):
    """First hit of each ray on the exact boundary of a planar part at a pose.

    Every boundary feature (:attr:`planner.planar.part.Part.boundary`) is moved rigidly
    (rotation by theta about the centroid, then translation) and intersected exactly:
    a line feature as its segment, an arc as its circle restricted to its angles (the
    exact polygon backend, :class:`planner.raycast.PolygonCaster`).

    Parameters
    ----------
    part : Part
    displacement : sequence of 3 floats
        ``(x, y, theta)``, theta in radians.
    starts, directions : array_like, shape (k, 2)

    Returns
    -------
    t : numpy.ndarray, shape (k,)
        Distance along each ray (``inf`` for a miss).
    feature : numpy.ndarray of int, shape (k,)
        The boundary feature hit first (-1 for a miss).

    Examples
    --------
    A half disc of radius 10 (an arc and its diameter) read from above and from below,
    then moved up by 0.5: the arc's reading shrinks by 0.5, the diameter's grows by 0.5:

    >>> from planner.planar.part import Part
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> [f.kind for f in half_disc.boundary]
    ['arc', 'line']
    >>> rays = [[0.0, 20.0], [6.0, -5.0]], [[0.0, -1.0], [0.0, 1.0]]
    >>> d, f = feature_hits(half_disc, [0.0, 0.5, 0.0], *rays)
    >>> np.round(d, 9).tolist(), f.tolist()
    ([9.5, 5.5], [0, 1])
    """
    hits = PolygonCaster(part, displacement).cast(starts, directions)
    return hits.distance, hits.feature


def beam_crossings(vertices, start, direction, belt):
    """Crossings of a beam's whole line with a polygon, in the order the beam meets them.

    The conveyor oracle: the beam is the line through ``start`` along ``direction``,
    the part moves along ``belt``, so it meets first the crossing with the largest
    ``belt . x``. A crossing is an entry where the polygon's outward normal has
    ``n . belt > 0``.

    Returns
    -------
    t : numpy.ndarray
        Each crossing's signed distance from ``start`` along ``direction``.
    edges : numpy.ndarray of int
        The edge crossed (from vertex i to i + 1).
    entry : numpy.ndarray of bool

    Examples
    --------
    A beam at y = 1 across the 4 x 2 rectangle on a belt along +x meets the right edge
    (entry), then the left edge (exit):

    >>> box = np.array([[0.0, 0], [4, 0], [4, 2], [0, 2]])
    >>> t, edges, entry = beam_crossings(box, [10.0, 1.0], [-1.0, 0.0], [1.0, 0.0])
    >>> t.tolist(), edges.tolist(), entry.tolist()
    ([6.0, 10.0], [1, 3], [True, False])
    """
    v = np.asarray(vertices, float)
    s, d, b = (np.asarray(q, float) for q in (start, direction, belt))
    lateral = np.array([-d[1], d[0]])
    side = (v - s) @ lateral
    nxt = np.roll(side, -1)
    crossed = np.flatnonzero(side * nxt < 0)
    p, q = v[crossed], v[(crossed + 1) % len(v)]
    frac = side[crossed] / (side[crossed] - nxt[crossed])
    pts = p + frac[:, None] * (q - p)
    order = np.argsort(-(pts @ b), kind="stable")
    e = q - p
    normal = np.column_stack([e[:, 1], -e[:, 0]])  # outward for a CCW polygon
    return (pts[order] - s) @ d, crossed[order], (normal[order] @ b) > 0


def boundary_crossings(part, displacement, start, direction, belt):
    """Crossings of a beam's whole line with a planar part's exact boundary at a pose.

    The conveyor oracle on parts with arcs: every feature is moved rigidly (rotation by
    theta about the centroid, then translation); a line feature's edges are crossed as
    segments, an arc where the line meets its circle at an angle on the arc. In the
    order the beam meets them (largest ``belt . x`` first); an entry where the outward
    normal has ``n . belt > 0``.

    Returns
    -------
    t : numpy.ndarray
        Each crossing's signed distance from ``start`` along ``direction``.
    keys : numpy.ndarray of int
        The edge crossed on a line feature; ``n_edges + k`` on arc k.
    entry : numpy.ndarray of bool

    Examples
    --------
    A half disc of radius 10, moved up by 0.5, crossed by the vertical line x = 6 on a
    belt along +y: the arc (key 33 + 0: 33 edges) at y = 8.5, then the flat side (edge 32):

    >>> from planner.planar.part import Part
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> d, keys, entry = boundary_crossings(half_disc, [0.0, 0.5, 0.0], [6.0, 20.0],
    ...                                     [0.0, -1.0], [0.0, 1.0])
    >>> np.round(d, 9).tolist(), keys.tolist(), entry.tolist()
    ([11.5, 19.5], [33, 32], [True, False])
    """
    o = np.asarray(displacement, float)
    s, d, b = (np.asarray(q, float) for q in (start, direction, belt))
    c = part.centroid
    cos, sin = math.cos(o[2]), math.sin(o[2])
    rot = np.array([[cos, -sin], [sin, cos]])
    v = (part.vertices - c) @ rot.T + c + o[:2]
    n = len(v)
    is_arc = np.array([f.kind == "arc" for f in part.boundary], bool)
    lateral = np.array([-d[1], d[0]])
    side = (v - s) @ lateral
    nxt = np.roll(side, -1)
    crossed = np.flatnonzero((side * nxt < 0) & ~is_arc[part.edge_feature])
    p, q = v[crossed], v[(crossed + 1) % n]
    frac = side[crossed] / (side[crossed] - nxt[crossed])
    pts = [*(p + frac[:, None] * (q - p))]
    e = q - p
    normals = [*np.column_stack([e[:, 1], -e[:, 0]])]
    keys = [*crossed.tolist()]
    for k in np.flatnonzero(is_arc):
        f = part.boundary[k]
        center = rot @ (np.asarray(f.center, float) - c) + c + o[:2]
        w = s - center
        half_b = float(w @ d)
        disc = half_b * half_b - (float(w @ w) - f.radius**2)
        if disc <= 0:
            continue
        for root in (-half_b - math.sqrt(disc), -half_b + math.sqrt(disc)):
            x = s + root * d
            rel = (math.atan2(*(x - center)[::-1]) - f.start_angle - o[2]) % (2 * math.pi)
            if rel <= f.span:
                out = (x - center) / f.radius
                pts.append(x)
                normals.append(out if f.convex else -out)
                keys.append(n + int(k))
    pts_a = np.array(pts, float).reshape(-1, 2)
    order = np.argsort(-(pts_a @ b), kind="stable")
    nrm = np.array(normals, float).reshape(-1, 2)[order]
    return (pts_a[order] - s) @ d, np.array(keys, int)[order], (nrm @ b) > 0


def first_hit_on_polygon(vertices: np.ndarray, start, direction, span: float) -> float:
    """Distance to the first crossing of a ray with a polygon's outline, by shapely.

    NaN when the ray (a segment of length ``span``) meets no edge.

    Examples
    --------
    >>> square = np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]])
    >>> first_hit_on_polygon(square, [1.0, 5.0], [0.0, -1.0], 10.0)
    3.0
    """
    ray = shapely.LineString([start, np.asarray(start) + span * np.asarray(direction)])
    hit = ray.intersection(shapely.Polygon(vertices).exterior)
    pts = np.array([g.coords[0] for g in getattr(hit, "geoms", [hit])] if not hit.is_empty else [])
    return float(np.min(np.hypot(*(pts - start).T))) if len(pts) else math.nan


# -- Gamma ------------------------------------------------------------------------------
def gamma_oracle(G: np.ndarray, eps: float) -> float:
    """Gamma (2-norm) as 2 eps over the inradius of conv(+-g), from qhull's facets.

    An independent route to Gamma: the polytope S = {|g_k . w| <= 2 eps} is the polar
    of conv(+-g_k / (2 eps)), so its farthest point lies at 1 / (nearest facet distance).

    Examples
    --------
    >>> round(gamma_oracle(np.eye(3), 0.5), 6)  # the octahedron's inradius is 1/sqrt(3)
    1.732051
    """
    hull = ConvexHull(np.vstack([G, -G]))
    offsets = -hull.equations[:, -1]  # facet planes a . x = b with unit a
    return 2.0 * eps / float(offsets.min())


def _gauge(G: np.ndarray, u: np.ndarray) -> float:
    """Gauge of conv(+-g) at u: ``min ||mu||_1`` with ``G^T mu = u`` (HiGHS)."""
    k = len(G)
    res = linprog(
        np.ones(2 * k),
        A_eq=np.hstack([G.T, -G.T]),
        b_eq=u,
        bounds=(0, None),
        method="highs",
    )
    if res.status != 0:
        return math.inf
    return float(res.fun)


def dual_gamma(G: np.ndarray, eps: float, norm: str = "2") -> float:
    """Gamma(S) from the dual side: ``2 eps max gauge(u)`` over the dual norm's unit ball.

    The support function of S = {|G w| <= 2 eps} is ``2 eps`` times the gauge of
    P = conv(+-g), a linear program for each u; Gamma, the largest m-norm on S, is its
    largest value over the unit ball of the dual norm, attained at an extreme point.
    For the inf-norm those are ``+-e_i``, for the 1-norm the ``2^d`` corners; for the
    2-norm it is ``2 eps`` over P's inradius, and the inradius is the LP's boundary
    distance along the normals of the nearest facets qhull finds (the nearest boundary
    point of a convex set is the foot of its nearest facet).

    Examples
    --------
    >>> G = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.8, 0], [0.6, -0.8, 0]])
    >>> [round(dual_gamma(G, 0.5, m), 6) for m in ("1", "2", "inf")]
    [2.5, 1.5, 1.0]
    >>> dual_gamma(G[:2], 0.5)
    inf
    """
    norm = parse_norm(norm)
    G = np.atleast_2d(np.asarray(G, float))
    d = G.shape[1]
    if np.linalg.matrix_rank(G) < d:
        return math.inf
    if norm == "inf":
        dirs = np.eye(d)
    elif norm == "1":
        corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * (d - 1), indexing="ij"))
        dirs = np.hstack([np.ones((2 ** (d - 1), 1)), corners.reshape(d - 1, -1).T])
    else:
        pts = np.vstack([G, -G])
        try:
            eq = ConvexHull(pts).equations
        except QhullError:
            eq = ConvexHull(pts, qhull_options="QJ").equations
        near = np.argsort(-eq[:, -1])[:8]
        radius = min(1.0 / _gauge(G, a) for a in eq[near, :-1])
        return 2.0 * float(eps) / radius if radius > 0 else math.inf
    # Gauges are symmetric (P = -P), so half the extreme points suffice.
    return 2.0 * float(eps) * max(_gauge(G, u) for u in dirs)


# -- the certificate --------------------------------------------------------------------
class OutlineReadings:
    """Exact readings of rays on a bare vertex outline moved to a pose: a drawing's own
    geometry, independent of the features a part was fitted with.

    The ray is moved into the outline's frame (the inverse displacement: exact) and cast
    by Cramer's rule against the segments that can lie near it over the ball (those
    within ``band`` of its nominal line), the first hit read.

    Parameters
    ----------
    vertices : array_like, shape (M, 2)
        The outline (a drawing flattened far below eps), at the nominal pose.
    centroid : array_like, shape (2,)
        Rotations are about it (the part's centroid, as the plan's).
    starts, directions : array_like, shape (k, 2)
    band : float, optional
        Keep only segments within this distance of each ray's nominal line (every one
        when None): the ray in the outline's frame stays within it over the ball.

    Examples
    --------
    >>> square = np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]])
    >>> m = OutlineReadings(square, [1.0, 1.0], [[1.0, 5.0]], [[0.0, -1.0]])
    >>> m.readings(np.zeros(3)).tolist(), m.readings([0.0, 0.5, 0.0]).tolist()
    ([3.0], [2.5])
    """

    def __init__(self, vertices, centroid, starts, directions, band=None) -> None:
        v = np.asarray(vertices, float)
        self.c = np.asarray(centroid, float)
        self.S = np.asarray(starts, float).reshape(-1, 2)
        self.L = np.asarray(directions, float).reshape(-1, 2)
        a, b = v, np.roll(v, -1, axis=0)
        self.segments = []
        for s, ell in zip(self.S, self.L, strict=True):
            nrm = np.array([-ell[1], ell[0]])
            da, db = (a - s) @ nrm, (b - s) @ nrm
            keep = slice(None)
            if band is not None:
                keep = (np.minimum(da, db) <= band) & (np.maximum(da, db) >= -band)
            self.segments.append((a[keep], b[keep] - a[keep]))

    def __len__(self) -> int:
        return len(self.S)

    def readings(self, o) -> np.ndarray:
        """The first hit of each ray at the displacement ``o = (x, y, theta)``."""
        x, y, th = (float(q) for q in np.asarray(o, float).ravel()[:3])
        c, s = math.cos(th), math.sin(th)
        out = np.full(len(self.S), np.inf)
        for k, ((a, e), S, L) in enumerate(zip(self.segments, self.S, self.L, strict=True)):
            q = S - self.c - (x, y)  # the ray in the outline's frame: rotate back by theta
            Sp = np.array([c * q[0] + s * q[1], -s * q[0] + c * q[1]]) + self.c
            Lp = np.array([c * L[0] + s * L[1], -s * L[0] + c * L[1]])
            den = Lp[0] * e[:, 1] - Lp[1] * e[:, 0]
            w = a - Sp
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / den
                u = (w[:, 0] * Lp[1] - w[:, 1] * Lp[0]) / den
            ok = (den != 0) & (t >= 0) & (u >= 0) & (u <= 1)
            if ok.any():
                out[k] = float(t[ok].min())
        return out


def worst_pair(
    model,
    gradients,
    sigma,
    eps,
    R,
    norm,
    rng,
    signs=None,
    starts=12,
    truth=None,
    tolerance=None,
    initial=(),
    dofs=None,
    nominal=(),
):
    """Largest ``||w_e - w_t||_m`` over poses in the ball explaining common readings.

    A brute-force search (SLSQP from many starts, toward the witness and at random) on a
    planar exact reading model, the oracle a finite-sigma certificate must stay above.

    Parameters
    ----------
    model : ReadingModel or PlanModel
        Exact readings of the probes at displacements ``(x, y, theta)``.
    gradients : numpy.ndarray, shape (k, 3)
        Nominal weighted gradients (for the witness direction).
    sigma, eps, R : float
    norm : {"1", "2", "inf"}
    rng : numpy.random.Generator
    signs : numpy.ndarray, optional
        Readings at ``h(o_t) + signs eps`` (worst corners) instead of any within eps.
    starts : int
        Number of SLSQP starts.
    dofs : sequence of int, optional
        Measure ``w_e - w_t`` over these coordinates only (a ``--dofs`` plan's); all by
        default. The others still move, within the ball, unless held by ``nominal``.
    nominal : sequence of int
        Coordinates held at nominal (0) in both poses (a plan's known ones).
    truth : optional
        The readings of the true pose ``o_t`` on other geometry (a drawing's own curves,
        :class:`OutlineReadings`), the estimate ``o_e`` explaining them in ``model``.
    tolerance : float or array_like, optional
        The largest ``|model(o_e) - truth(o_t)|`` per probe (default ``2 eps``): with a
        truth, eps for the true readings plus each probe's own bound for the estimate.
    initial : sequence of array_like, optional
        Pose pairs ``(o_t, o_e)`` (6 numbers each) to start from first, besides
        ``starts`` starts of its own.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from planner.estimation.estimate import ReadingModel
    >>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
    >>> w = worst_pair(ReadingModel.of(s), s.gradients, s.sigma, s.eps, s.part.radius,
    ...                "2", np.random.default_rng(0), starts=4)
    >>> bool(0.5 * s.gamma < w <= s.gamma_certified)
    True
    """
    k = len(model)
    scale = np.array([1.0, 1.0, R])
    measured = list(range(3) if dofs is None else dofs)
    fixed = {j for j in nominal} | {3 + j for j in nominal}
    # The search moves the other coordinates of both poses; held ones stay exactly 0.
    free = [j for j in range(6) if j not in fixed]

    def full(y):
        z = np.zeros(6)
        z[free] = y
        return z

    def unpack(z):
        return z[:3], z[3:]

    def in_ball(o):
        return (
            sigma - float(norm_values((o * scale)[None], norm)[0])
            if norm != "2"
            else (sigma**2 - float(((o * scale) ** 2).sum()))
        )

    cons = [
        {"type": "ineq", "fun": lambda z: in_ball(unpack(z)[0])},
        {"type": "ineq", "fun": lambda z: in_ball(unpack(z)[1])},
    ]
    true = model if truth is None else truth
    allowed = 2 * eps if tolerance is None else np.asarray(tolerance, float)
    if signs is None:
        # Some readings explain both poses: |h(o_e) - h(o_t)| <= 2 eps.
        cons.append(
            {
                "type": "ineq",
                "fun": lambda z: allowed - np.abs(model.readings(z[3:]) - true.readings(z[:3])),
            }
        )
    else:
        # Readings at the worst corners: r = h(o_t) + signs eps; o_e must explain them.
        cons.append(
            {
                "type": "ineq",
                "fun": lambda z: (
                    eps - np.abs(model.readings(z[3:]) - model.readings(z[:3]) - signs * eps)
                ),
            }
        )
    w_star = np.linalg.lstsq(gradients, 2 * eps * np.sign(rng.normal(size=k)), rcond=None)[0]
    best = 0.0
    given = [np.asarray(z, float).ravel() for z in initial]
    for i in range(starts + len(given)):
        if i < len(given):
            z0 = given[i]
        else:
            o_t = _sample_planar_ball(rng, 1, sigma, R, norm)[0] * 0.5
            direction = w_star / scale if i % 2 == 0 else rng.normal(size=3) * eps / scale
            z0 = np.concatenate([o_t, o_t + direction * rng.uniform(0.2, 1.0)])

        def objective(y):
            z = full(y)
            d = ((z[3:] - z[:3]) * scale)[measured]
            if norm == "2":
                return -float(d @ d)
            return -(float(norm_values(d[None], norm)[0]) ** 2)

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = minimize(
                objective,
                z0[free],
                constraints=[
                    {"type": "ineq", "fun": lambda y, f=c["fun"]: f(full(y))} for c in cons
                ],
                method="SLSQP",
                options={"maxiter": 300, "ftol": 1e-15},
            )

        def feasible(z):
            return all(np.all(np.asarray(c["fun"](z)) >= -1e-12 * max(eps, 1)) for c in cons)

        # The start with its held coordinates at nominal too (a start is a pair as well).
        for z in (full(res.x), full(z0[free])):
            if not feasible(z):
                # Pull the estimate toward the truth until the pair is feasible (it is at
                # the truth itself when the readings allow it): still a valid pair.
                lo, hi, top = 0.0, 1.0, z
                for _ in range(40 if feasible(np.r_[z[:3], z[:3]]) else 0):
                    mid = 0.5 * (lo + hi)
                    trial = np.r_[z[:3], z[:3] + mid * (z[3:] - z[:3])]
                    lo, hi = (mid, hi) if feasible(trial) else (lo, mid)
                z = np.r_[top[:3], top[:3] + lo * (top[3:] - top[:3])]
                if not feasible(z):
                    continue
            d = ((z[3:] - z[:3]) * scale)[measured]
            best = max(best, float(norm_values(d[None], norm)[0]))
    return best
