"""Missed ranges without a hull: a vertex walk on S_C toward large norms.

A subset C misses a range iff S_C = {w : |G_C w| <= b} (b = 2 eps) has a point of
m-norm above the target T; the direction ``u = v / ||v||_m`` of such a point then has
``max_k |g_k . u| = b / ||v||_m < rho = b / T`` (homogeneity), which is exactly the
missed range the cover methods need. The hull finds the farthest vertex of S_C, but in
6-D it costs 2-20 ms for a net of 12-30 probes (hundreds of vertices); most nets of a
reweighting run miss a range by a wide margin, and a local search finds one far more
cheaply:

1. From a start direction, go to the boundary of S_C, then move inside the current
   face along the norm's (sub)gradient projected on it until d rows are tight (a
   vertex). The norm is convex, so it never decreases on the way.
2. Pivot like the simplex method: from a vertex, each of the d edges leaves one tight
   row; the adjacent vertex is found by a ratio test over every row; move to the
   farthest adjacent vertex while it is farther (strictly: no cycling). The walk stops
   at a vertex no neighbour of which is farther, a local maximum of the norm.

Only a point that lies in S_C and whose norm clears the hull's own acceptance slack by
a margin is reported, so the answer "C misses a range" is the hull's answer; when the
walk finds nothing, the caller falls back to the exact hull (a cover is only ever
certified by a hull). Each pivot is a d x d solve and one (k, d) x (d, d) product,
tens of microseconds in 6-D. Everything is generic in d.
"""

from __future__ import annotations

import numpy as np

from planner.core.displacement import norm_values

__all__ = ["WALK_MIN_DIM", "find_missed", "missed_by_walk", "walk"]

#: Dimensions from which the cover methods look for missed ranges by the walk before
#: any hull. Below it (planar poses, d = 3) a hull of a net costs ~0.1 ms, no more than
#: the walk, and the hull's farthest vertex keeps every planar cover as it was.
WALK_MIN_DIM = 5

# Relative slack when comparing Gamma against its target (floating-point hulls): the
# hull's acceptance in planner.cover.problem, which the walk's finds must clear. It lives
# in this module, which imports nothing of planner.cover, and problem imports it from
# here (it lived in problem, and this module's lazy imports of it closed a cycle).
_SLACK = 1e-9

# Pivots per walk at most (measured: 2-15 on the pybullet_data meshes' nets).
_MAX_PIVOTS = 64
# A row counts as tight within this relative distance of the slab's face.
_TIGHT = 1e-9
# A reported point must clear the target by this much beyond the hull's own slack, so
# that the walk and the hull never disagree on "missed" through rounding.
_MARGIN = 1e-7


def _grad(w: np.ndarray, norm: str) -> np.ndarray:
    """A (sub)gradient of the m-norm at w (any one; the walk only needs ascent)."""
    if norm == "2":
        return w
    if norm == "1":
        return np.sign(w)
    g = np.zeros_like(w)
    j = int(np.argmax(np.abs(w)))
    g[j] = 1.0 if w[j] >= 0 else -1.0
    return g


def _norms(x: np.ndarray, norm: str) -> np.ndarray:
    """m-norm along the last axis (the walk's hot path; same values as norm_values)."""
    if norm == "2":
        return np.sqrt((x * x).sum(axis=-1))
    return np.abs(x).sum(axis=-1) if norm == "1" else np.abs(x).max(axis=-1)


def _ratio(Gw: np.ndarray, Gp: np.ndarray, b: float, scale: np.ndarray) -> np.ndarray:
    """Step lengths along each column of Gp until each row's slab is left (inf if never).

    Row i leaves ``|g_i . w| <= b`` along p at ``t = (b - sgn(g_i.p) g_i.w) / |g_i.p|``;
    rows moving less than a relative 1e-12 of their size are parallel to p.
    """
    if Gp.ndim == 2:
        Gw = Gw[:, None]
    absp = np.abs(Gp)
    moving = absp > 1e-12 * scale
    t = (b - np.sign(Gp) * Gw) / np.where(moving, absp, 1.0)
    t[~moving] = np.inf
    return np.maximum(t, 0.0)


def walk(G: np.ndarray, b: float, norm: str, start: np.ndarray) -> np.ndarray | None:
    """A vertex of ``S = {w : |G w| <= b}`` reached from ``start``, locally farthest.

    Parameters
    ----------
    G : numpy.ndarray, shape (k, d)
        Rows of full rank d (S bounded).
    b : float
        Half-width of every slab (2 eps).
    norm : {"1", "2", "inf"}
    start : numpy.ndarray, shape (d,)
        Any nonzero direction.

    Returns
    -------
    numpy.ndarray of shape (d,), or None
        A vertex of S, or None when ``start`` is not usable (zero, or along an
        unbounded direction of S).

    Examples
    --------
    >>> import numpy as np
    >>> G = np.vstack([np.eye(3), [[1.0, 1.0, 1.0]]])   # the cube, cut by a slab
    >>> v = walk(G, 1.0, "2", np.array([1.0, 0.2, 0.1]))
    >>> bool(np.abs(G @ v).max() <= 1 + 1e-12), round(float(np.linalg.norm(v)), 6)
    (True, 1.732051)
    """
    k, d = G.shape
    scale = np.sqrt((G * G).sum(axis=1))
    u = np.asarray(start, float)
    Gw = G @ u
    reach = float(np.abs(Gw).max()) if k else 0.0
    if not reach > 0:
        return None
    w = u * (b / reach)
    Gw *= b / reach
    # Phase 1: climb inside faces, one tight row at a time (an explicit basis, so that
    # duplicate or antipodal rows never make it singular), until d rows fix a vertex.
    basis = [int(np.argmax(np.abs(Gw)))]
    Q = (G[basis[0]] / scale[basis[0]])[None, :]
    while len(basis) < d:
        grad = _grad(w, norm)
        p = grad - Q.T @ (Q @ grad)
        if not np.sqrt(p @ p) > 1e-12 * np.sqrt(grad @ grad):
            # The gradient is normal to the face: any direction in it ascends (convexity).
            resid = np.eye(d) - Q.T @ Q
            p = resid[int(np.argmax((resid * resid).sum(axis=1)))]
        p = p / np.sqrt(p @ p)  # unit: _ratio's parallel test is relative to |g|
        if grad @ p < 0:
            p = -p
        Gp = G @ p
        t = _ratio(Gw, Gp, b, scale)
        i = int(np.argmin(t))
        if not np.isfinite(t[i]):
            return None  # S unbounded along p
        w = w + t[i] * p
        Gw = Gw + t[i] * Gp
        q = G[i] - Q.T @ (Q @ G[i])
        qn = float(np.sqrt(q @ q))
        if not qn > 1e-12 * scale[i]:
            return w  # rounding left no new independent row: stop at this face point
        basis.append(i)
        Q = np.vstack([Q, q / qn])
    # Phase 2: pivot to the farthest adjacent vertex while it is strictly farther.
    best = float(_norms(w, norm))
    for _ in range(_MAX_PIVOTS):
        M = np.sign(Gw[basis])[:, None] * G[basis]
        try:
            E = -np.linalg.inv(M)  # column j leaves row basis[j], keeps the others tight
        except np.linalg.LinAlgError:
            break
        GE = G @ E
        # Parallel test relative to |g| |e_j|, as for unit directions.
        T = _ratio(Gw, GE, b, scale[:, None] * np.sqrt((E * E).sum(axis=0))[None, :])
        block = np.argmin(T, axis=0)
        t = T[block, np.arange(d)]
        ok = np.isfinite(t)
        if not ok.any():
            break
        cand = w[None, :] + np.where(ok, t, 0.0)[:, None] * E.T
        norms = np.where(ok, _norms(cand, norm), -np.inf)
        j = int(np.argmax(norms))
        if not norms[j] > best * (1.0 + 1e-12):
            break
        w, best = cand[j], float(norms[j])
        Gw = Gw + t[j] * GE[:, j]
        basis[j] = int(block[j])
    return w


def missed_by_walk(
    G: np.ndarray, b: float, norm: str, target: float, starts: np.ndarray, most: int = 1
) -> np.ndarray:
    """Unit directions (m-norm) that the rows G leave unhit at ``target``, found by walks.

    Walks from each start in turn (callers pass the most promising first) and stops
    after ``most`` finds; returns shape (0, d) when no walk clears the target. Every
    direction returned is checked directly: ``max_k |g_k . u| < b / target``.

    Examples
    --------
    >>> import numpy as np
    >>> G = np.eye(3)                               # S is the cube, Gamma_2 = sqrt(3) b
    >>> u = missed_by_walk(G, 1.0, "2", 1.5, np.array([[1.0, 0.0, 0.0]]))
    >>> np.round(u * np.sqrt(3), 6).tolist()
    [[1.0, 1.0, 1.0]]
    >>> missed_by_walk(G, 1.0, "2", 1.8, np.eye(3)).shape   # sqrt(3) < 1.8: none
    (0, 3)
    """
    d = G.shape[1]
    limit = target * (1.0 + _SLACK) * (1.0 + _MARGIN)
    found: list[np.ndarray] = []
    for u in np.atleast_2d(starts):
        v = walk(G, b, norm, u)
        if v is None:
            continue
        nv = float(norm_values(v, norm))
        # Inside S (to rounding) and beyond the hull's slack: a genuine missed range.
        if nv > limit and float(np.abs(G @ v).max()) <= b * (1.0 + 1e-12):
            u = v / nv
            # Walks from different starts often end at the same vertex (or its mirror).
            if any(min(np.abs(u - f).max(), np.abs(u + f).max()) <= 1e-9 for f in found):
                continue
            found.append(u)
            if len(found) >= most:
                break
    return np.array(found) if found else np.zeros((0, d))


# Walks per search at most: the known directions the rows reach least, then the rows'
# two weakest singular directions (where |G u| is smallest in the mean-square sense).
_STARTS = 4


def find_missed(
    problem,
    elements: np.ndarray,
    target: float,
    known: np.ndarray | None = None,
    most: int = 1,
) -> tuple[np.ndarray, float | None]:
    """Ranges ``elements`` miss at ``target``: known ones, then walks, then the hull.

    The same verdict as :meth:`planner.cover.problem.CoverProblem.violations` (a range
    is reported only where the hull would report one; "none" comes from the hull
    itself), found without a hull where it can. Below :data:`WALK_MIN_DIM` dimensions it
    *is* ``violations`` (hull-first, so planar covers stay exactly as they were).

    Parameters
    ----------
    problem : CoverProblem
    elements : array_like of int
    target : float
    known : array_like, shape (m, d), optional
        Unit directions (ranges found before): a clearly missed one is returned first,
        and the least reached ones start the walks.
    most : int
        Directions wanted at most.

    Returns
    -------
    directions : numpy.ndarray, shape (j, d)
        Missed ranges (unit in the m-norm); empty when the cover is certified.
    gamma : float or None
        Gamma of the elements where a hull computed it, None where the walk answered.

    Examples
    --------
    >>> import numpy as np
    >>> from planner.cover.problem import CoverProblem
    >>> p = CoverProblem(np.eye(6), eps=0.5)        # S is the cube, Gamma_2 = sqrt(6)
    >>> dirs, g = find_missed(p, np.arange(6), 2.0)
    >>> dirs.shape, g                               # found by a walk: no hull
    ((1, 6), None)
    >>> find_missed(p, np.arange(6), 2.5)[0].shape  # sqrt(6) < 2.5: certified by hull
    (0, 6)
    """
    d = problem.dim
    elements = np.asarray(elements, int)
    rows = problem.G[problem.probes_of(elements)]
    if d >= WALK_MIN_DIM and len(rows) >= d:
        b = 2.0 * problem.eps
        starts = []
        if known is not None and len(known):
            known = np.atleast_2d(known)
            reach = np.abs(rows @ known.T).max(axis=0)
            order = np.argsort(reach, kind="stable")
            clear = b / (target * (1.0 + _SLACK) * (1.0 + _MARGIN))
            hit = order[reach[order] < clear][:most]
            if len(hit):
                return known[hit], None
            starts.append(known[order[: _STARTS - 2]])
        _, _, Vt = np.linalg.svd(rows, full_matrices=False)
        starts.append(Vt[::-1][:2])
        dirs = missed_by_walk(rows, b, problem.norm, target, np.vstack(starts), most)
        if len(dirs):
            return dirs, None
    return problem.violations(elements, target, most=most)
