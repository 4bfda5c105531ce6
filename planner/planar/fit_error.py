"""How far a part's features are from the drawing they were fitted to, and what that
adds to each probe's reading bound.

A DXF or SVG drawing's curves are flattened to chords and its smooth chains fitted by
circular arcs within a tolerance (:func:`planner.planar.features.fit_features`): the
planner then proves its certificate on lines and arcs that are not the drawing. The
drawing's own geometry (:class:`planner.io.records.Original`: straight pieces exactly,
arcs on their circles, SPLINEs and ellipses flattened far below eps) is kept, and each
feature's largest normal distance from it, :func:`feature_deviations`, is a bound on how
far the real boundary lies from the fitted one. Along a probe's ray that distance is
stretched by the incidence, so a reading of the real part differs from the fitted
model's by at most ``deviation / cos(incidence)``, the incidence taken at its largest
over the sigma-ball (:func:`probe_eps`); the probe is certified with that much more than
eps (docs/theory/certificate.md#theory-fitted-curves).

Examples
--------
>>> import numpy as np
>>> from planner.planar.part import Part
>>> part = Part.builtin("rectangle")  # no drawing behind it: the polygon is the part
>>> feature_deviations(part).tolist()
[0.0, 0.0, 0.0, 0.0]
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from planner.core.displacement import motion_bound

__all__ = ["feature_deviations", "probe_eps", "EXACT_FIT"]

#: A deviation at most this many outline extents is rounding (the outline's own
#: cleaning merges vertices and collinear edges at the same relative size), so a
#: drawing's LINE or ARC read back as a feature deviates by exactly 0.
EXACT_FIT = 1e-12


def feature_deviations(part) -> np.ndarray:
    """Per boundary feature, a bound on the normal distance from the drawing's geometry.

    Parameters
    ----------
    part : Part
        With :attr:`~planner.planar.part.Part.original` (a drawing); without one the
        polygon is the part and every deviation is 0.

    Returns
    -------
    numpy.ndarray, shape (number of features,)
        In the part's units; 0 where the feature is the drawing's own LINE or ARC.

    Examples
    --------
    A drawn ellipse fitted by arcs within 0.01 mm: the arcs stay within about that of it.

    >>> import tempfile, pathlib, ezdxf
    >>> from planner.planar.part import Part
    >>> doc = ezdxf.new(units=4)
    >>> _ = doc.modelspace().add_ellipse((0, 0), major_axis=(40, 0), ratio=0.55)
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "ellipse.dxf"
    >>> doc.saveas(f)
    >>> dev = feature_deviations(Part.from_file(f))
    >>> len(dev), bool(0.001 < dev.max() < 0.02)
    (21, True)
    """
    return part._cached("fit_deviation", lambda: _deviations(part))


def _deviations(part) -> np.ndarray:
    feats = part.boundary
    out = np.zeros(len(feats))
    original = part.original
    if original is None:
        return out
    P = original.points
    M = len(P)
    Q = np.roll(P, -1, axis=0)
    seg = np.hypot(*(Q - P).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])  # s[k]: where segment k starts
    total = float(s[-1])
    ring = shapely.LinearRing(P)
    v, n = part.vertices, part.n_edges
    where = np.asarray(shapely.line_locate_point(ring, shapely.points(v)), float)
    floor = EXACT_FIT * float(np.ptp(v, axis=0).max())
    owner = part.edge_feature
    for k, f in enumerate(feats):
        # The feature's run of edges from the owner array (features read from a plan
        # file do not carry theirs): it starts where the previous edge is another's.
        mine = owner == k
        if not mine.any():
            continue
        first = np.flatnonzero(mine & ~np.roll(mine, 1))
        e0 = int(first[0]) if first.size else 0
        e1 = (e0 + int(mine.sum()) - 1) % n
        if len(feats) == 1:
            idx = np.arange(M)
        else:
            a, b = where[e0], where[(e1 + 1) % n]
            span = (b - a) % total
            # Segments overlapping (a, a + span) along the loop, wrapping round.
            lo = (s[:-1] - a) % total
            hi = lo + seg
            touch = 1e-12 * total
            idx = np.flatnonzero((lo < span - touch) | (hi > total + touch))
        dev = _segment_deviation(f, P[idx], Q[idx], original.kinds[idx], original.circles[idx])
        dev = dev + np.where(original.kinds[idx] == 2, original.tolerance, 0.0)
        worst = float(dev.max()) if len(dev) else 0.0
        out[k] = worst if worst > floor else 0.0
    return out


def _segment_deviation(f, a, b, kinds, circles) -> np.ndarray:
    """Largest normal distance of each segment (or the drawing's arc over it) from ``f``."""
    if f.kind == "line":
        p0, p1 = np.asarray(f.start), np.asarray(f.end)
        t = p1 - p0
        t = t / math.hypot(*t)

        def dist(p):
            return np.abs((p[:, 0] - p0[0]) * t[1] - (p[:, 1] - p0[1]) * t[0])

        dev = np.maximum(dist(a), dist(b))  # linear along a straight segment
        on_circle = kinds == 1
        if on_circle.any():  # the drawing's arc bulges from its chord by the sagitta
            r0 = circles[on_circle, 2]
            half = np.hypot(*(b - a)[on_circle].T) / 2.0
            dev[on_circle] += r0 - np.sqrt(np.maximum(r0 * r0 - half * half, 0.0))
        return dev
    c, r = np.asarray(f.center), f.radius
    da, db = np.hypot(*(a - c).T), np.hypot(*(b - c).T)
    # |p - c| is convex along a segment: its largest value at an end, its smallest at
    # the foot of the perpendicular from c (clamped to the segment).
    e = b - a
    ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-300)
    u = np.clip(np.einsum("ij,ij->i", c - a, e) / ee, 0.0, 1.0)
    dmin = np.hypot(*(a + u[:, None] * e - c).T)
    dev = np.maximum(np.maximum(da, db) - r, r - dmin)
    on_circle = kinds == 1
    if on_circle.any():
        # A point of the drawing's circle (c0, r0) is within |c - c0| + |r - r0| of f's.
        c0, r0 = circles[on_circle, :2], circles[on_circle, 2]
        dev[on_circle] = np.hypot(*(c0 - c).T) + np.abs(r0 - r)
    return dev


def _largest_incidence(base: float, slide: float) -> float:
    """The least phi with ``phi >= base + slide / cos(phi)`` (pi / 2 when there is none).

    Iterated up from ``base``: the right-hand side grows with phi, so the iterates rise
    to the least fixed point; one not reached within the steps counts as none.
    """
    phi = base
    for _ in range(200):
        if not phi < math.pi / 2:
            return math.pi / 2
        nxt = base + slide / math.cos(phi)
        if nxt <= phi:
            return phi
        # Settled: try a step just past the fixed point (the test above proves it).
        phi = nxt + 1e-9 if nxt - phi <= 1e-12 else nxt
    return math.pi / 2


def probe_eps(part, features, contacts, directions, normals, sigma: float, norm: str, eps: float):
    """Each probe's reading bound: eps plus its feature's deviation along the ray.

    ``deviation / cos(phi)``, phi the largest incidence between the ray and the
    feature's normal at any contact the sigma-ball allows: the nominal incidence, plus
    the rotation sigma / R, plus (on an arc) the turn of the normal as the contact slides
    along it (the ray moves by at most the strip half width ``motion_bound`` against the
    part, so the contact slides by at most that over cos(phi)).

    Parameters
    ----------
    part : Part
    features : array_like of int, shape (k,)
        Each probe's boundary feature.
    contacts, directions, normals : array_like, shape (k, 2)
    sigma, eps : float
    norm : {"1", "2", "inf"}

    Returns
    -------
    numpy.ndarray, shape (k,)
        ``eps`` exactly where the feature is the drawing's own (or the part has no
        drawing); ``inf`` where the ray could graze the feature.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> part = Part.builtin("rectangle")
    >>> probe_eps(part, [0], [[20.0, 0.0]], [[0.0, 1.0]], [[0.0, -1.0]], 0.5, "2", 0.025)
    array([0.025])
    """
    feats = np.asarray(features, int).ravel()
    dev = feature_deviations(part)[feats] if len(feats) else np.zeros(0)
    out = np.full(len(feats), float(eps))
    fitted = np.flatnonzero(dev > 0)
    if not fitted.size:
        return out
    contacts = np.asarray(contacts, float).reshape(-1, 2)
    L = np.asarray(directions, float).reshape(-1, 2)
    N = np.asarray(normals, float).reshape(-1, 2)
    R = part.radius
    turn = sigma / R  # the largest |theta| in the ball, every norm: |R theta| <= sigma
    for i in fitted:
        f = part.boundary[feats[i]]
        far = max(1.0, math.hypot(*(contacts[i] - part.centroid)) / R)
        reach = motion_bound(sigma, norm) * far
        phi0 = math.acos(min(1.0, abs(float(N[i] @ L[i]))))
        phi = _largest_incidence(phi0 + turn, reach / f.radius if f.kind == "arc" else 0.0)
        cos = math.cos(phi) if phi < math.pi / 2 else 0.0
        out[i] = float(eps) + float(dev[i]) / cos if cos > 0 else math.inf
    return out
