"""Candidate line probes of planar parts and their reading gradients (thesis 4.2, 4.3).

A probe starts outside the part and travels along a unit direction; its reading is the
distance to the first break. Candidates sit near both ends of every edge (stepped inward
when another edge blocks them; arcs get radial probes), valid for every pose in the
sigma-ball, with their weighted gradients ``g`` (reading change ~ ``g . w``).

Gradient: docs/theory/concepts.md#theory-probe-gradient
Validity and placement: docs/theory/concepts.md#theory-planar-validity
Arc probes: docs/theory/arcs.md#theory-arc-probes

Examples
--------
>>> from planner.planar.part import Part
>>> from planner.planar.probes import candidates
>>> cands = candidates(Part.builtin("rectangle"), sigma=0.5)
>>> len(cands), cands[0].edge
(8, 0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from planner.core.displacement import motion_bound, parse_norm, rank
from planner.core.pose import PLANAR_POSE
from planner.errors import PlanError, UnobservableError
from planner.planar.arc_probes import arc_candidates
from planner.planar.part import Part
from planner.plans.candidates import CandidateSet
from planner.plans.schema import probe_eps_of

__all__ = ["Probe", "Candidates", "candidates", "gradients", "parse_directions", "AXIS_DIRECTIONS"]

AXIS_DIRECTIONS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


@dataclass(frozen=True, eq=False)
class Probe:
    """One line probe.

    Attributes
    ----------
    start : numpy.ndarray, shape (2,)
        Where the beam starts, in the part file's frame.
    direction : numpy.ndarray, shape (2,)
        Unit travel direction.
    edge : int
        Index of the target edge (from vertex ``edge`` to ``edge + 1``).
    contact : numpy.ndarray, shape (2,)
        Nominal point where the beam breaks.
    normal : numpy.ndarray, shape (2,)
        Outward unit normal of the target edge.
    gradient : numpy.ndarray, shape (3,)
        Weighted reading gradient g (reading change per (x, y, R theta)).
    feature : int
        Index of the target boundary feature (``Part.boundary``); -1: the feature of
        ``edge`` (a probe-plan/1 file, whose features are its edges).

    Examples
    --------
    The first candidate of the 40 x 25 rectangle travels up onto its bottom edge:

    >>> p = candidates(Part.builtin("rectangle"), sigma=0.5)[0]
    >>> p.edge, (p.direction + 0.0).tolist(), p.normal.tolist()
    (0, [0.0, 1.0], [0.0, -1.0])
    >>> np.round(p.contact, 4).tolist(), round(p.nominal_reading, 4)
    ([0.7071, 0.0], 1.4142)
    >>> (np.round(p.gradient, 4) + 0.0).tolist()  # reading change per (x, y, R theta)
    [0.0, 1.0, -0.818]
    >>> q = Probe.from_dict(p.to_dict())  # the probe-plan/1 JSON object round-trips
    >>> bool(np.array_equal(q.start, p.start) and np.array_equal(q.gradient, p.gradient))
    True
    """

    start: np.ndarray
    direction: np.ndarray
    edge: int
    contact: np.ndarray
    normal: np.ndarray
    gradient: np.ndarray
    feature: int = -1
    eps: float | None = None

    @property
    def nominal_reading(self) -> float:
        """The reading at the nominal pose: distance from start to contact."""
        return float(np.linalg.norm(self.contact - self.start))

    def to_dict(self) -> dict:
        """The probe as a ``probe-plan/1`` JSON object."""
        return {
            "start": self.start.tolist(),
            "direction": self.direction.tolist(),
            "edge": int(self.edge),
            "feature": int(self.feature),
            "contact": self.contact.tolist(),
            "normal": self.normal.tolist(),
            "gradient": self.gradient.tolist(),
            **({} if self.eps is None else {"eps": float(self.eps)}),
        }

    @classmethod
    def from_dict(cls, data: dict) -> Probe:
        """Inverse of :meth:`to_dict`.

        Raises
        ------
        PlanError
            A field missing, of the wrong shape, not finite, or a zero direction.
        """
        if not isinstance(data, dict):
            raise PlanError(f"a probe must be an object, got {type(data).__name__}")
        start = _vector(data, "start", 2)
        direction = _vector(data, "direction", 2)
        length = float(np.hypot(*direction))
        if not length > 1e-12:
            raise PlanError("a probe's direction is the zero vector")
        edge = data.get("edge")
        if isinstance(edge, bool) or not isinstance(edge, int):
            raise PlanError(f"a probe's edge must be an integer, got {edge!r}")
        feature = data.get("feature", -1)
        if isinstance(feature, bool) or not isinstance(feature, int):
            raise PlanError(f"a probe's feature must be an integer, got {feature!r}")
        return cls(
            start,
            direction / length,
            edge,
            _vector(data, "contact", 2),
            _vector(data, "normal", 2),
            _vector(data, "gradient", 3),
            feature,
            probe_eps_of(data),
        )


def _vector(data: dict, key: str, size: int) -> np.ndarray:
    value = data.get(key)
    ok = isinstance(value, list) and len(value) == size
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if not ok:
        raise PlanError(f"a probe's {key} must be {size} numbers, got {value!r}")
    out = np.asarray(value, float)
    if not np.isfinite(out).all() or (np.abs(out) > 1e150).any():
        raise PlanError(f"a probe's {key} must be finite numbers of a sane size, got {value!r}")
    return out


def gradients(
    part: Part, contacts: np.ndarray, directions: np.ndarray, normals: np.ndarray
) -> np.ndarray:
    """Weighted reading gradients ``(n_x, n_y, (p_perp . n)/R) / (n . l)``, shape (k, 3).

    Parameters
    ----------
    part : Part
        Gives the centroid (origin of rotations) and the radius R.
    contacts, directions, normals : numpy.ndarray, shape (k, 2)
        Nominal contact points (part frame), unit travel directions and the outward
        unit normals of the edges met there.

    Returns
    -------
    numpy.ndarray, shape (k, 3)
        Row k: the first-order change of probe k's reading per weighted displacement
        ``(x, y, R theta)`` (docs/theory/concepts.md#theory-probe-gradient).

    Examples
    --------
    On the rectangle (centroid (20, 12.5)): a beam up onto the bottom edge below the
    centroid reads y only; one onto the right edge level with it reads -x:

    >>> part = Part.builtin("rectangle")
    >>> g = gradients(part, np.array([[20.0, 0.0], [40.0, 12.5]]),
    ...               np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([[0.0, -1.0], [1.0, 0.0]]))
    >>> (np.round(g, 4) + 0.0).tolist()
    [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    """
    rel = np.asarray(contacts, float) - part.centroid
    n = np.asarray(normals, float)
    perp_dot_n = -rel[:, 1] * n[:, 0] + rel[:, 0] * n[:, 1]
    n_dot_l = np.einsum("ij,ij->i", n, np.asarray(directions, float))
    return np.column_stack([n[:, 0], n[:, 1], perp_dot_n / part.radius]) / n_dot_l[:, None]


def parse_directions(spec: str | Sequence[float] | np.ndarray | None) -> np.ndarray | None:
    """Allowed travel directions: None (each edge's inward normal) or a (d, 2) array.

    Parameters
    ----------
    spec : "normal", "axis", "DEG,DEG,...", a sequence of angles in degrees, or an
        array of direction vectors.

    Returns
    -------
    numpy.ndarray or None
        Unit direction vectors, one a row; None for ``"normal"`` (or None).

    Raises
    ------
    ValueError
        An unparseable spec.

    Examples
    --------
    >>> np.round(parse_directions("0,90"), 6).tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    >>> parse_directions("axis").tolist()
    [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]
    >>> parse_directions("normal") is None
    True
    >>> parse_directions([[3.0, 4.0]]).tolist()
    [[0.6, 0.8]]
    >>> parse_directions("up")
    Traceback (most recent call last):
    ...
    ValueError: directions must be 'normal', 'axis' or angles in degrees like '0,90,180', got 'up'
    """
    if spec is None:
        return None
    if isinstance(spec, str):
        text = spec.strip().lower()
        if text in ("normal", "normals", ""):
            return None
        if text == "axis":
            return AXIS_DIRECTIONS.copy()
        try:
            spec = [float(t) for t in text.split(",") if t.strip()]
        except ValueError:
            raise ValueError(
                "directions must be 'normal', 'axis' or angles in degrees "
                f"like '0,90,180', got {spec!r}"
            ) from None
    arr = np.asarray(spec, float)
    if arr.ndim == 1:
        if not arr.size or not np.isfinite(arr).all():
            raise ValueError(f"directions: need finite angles, got {spec!r}")
        rad = np.radians(arr)
        return np.column_stack([np.cos(rad), np.sin(rad)])
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.isfinite(arr).all():
        raise ValueError("directions: expected angles or an (d, 2) array of vectors")
    lengths = np.linalg.norm(arr, axis=1)
    if (lengths == 0).any():
        raise ValueError("directions: a zero direction vector")
    return arr / lengths[:, None]


@dataclass(frozen=True, eq=False)
class Candidates(CandidateSet):
    """The valid candidate probes of a part, as parallel arrays.

    The fields of :class:`~planner.plans.candidates.CandidateSet` (part, sigma, norm;
    starts, directions, contacts, normals of shape (k, 2); gradients (k, 3) over
    :data:`~planner.core.pose.PLANAR_POSE`), and:

    Attributes
    ----------
    edges : numpy.ndarray of int, shape (k,)
        Target edge of each candidate (from vertex ``edge`` to ``edge + 1``).
    interior : numpy.ndarray of bool, shape (k,)
        True for the optional edge-interior candidates.
    edges_long_enough : int
        Edges (and arcs) whose length admits the strip constraint for some direction.
    features : numpy.ndarray of int, shape (k,)
        Target boundary feature of each candidate (``Part.boundary``).

    Examples
    --------
    >>> c = candidates(Part.builtin("rectangle"), sigma=0.5)
    >>> len(c), c.edges.tolist(), c.edges_long_enough
    (8, [0, 0, 1, 1, 2, 2, 3, 3], 4)
    >>> c.gradients.shape, [p.edge for p in c.probes([0, 7])], c.pose.coordinates
    ((8, 3), [0, 3], ('x', 'y', 'theta'))
    >>> np.round(c.nominal_readings[:2], 4).tolist()
    [1.4142, 1.4142]
    """

    pose = PLANAR_POSE

    edges: np.ndarray
    interior: np.ndarray
    edges_long_enough: int
    features: np.ndarray | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.features is None:
            object.__setattr__(self, "features", self.part.edge_feature[self.edges])

    def __getitem__(self, i: int) -> Probe:
        return Probe(
            self.starts[i].copy(),
            self.directions[i].copy(),
            int(self.edges[i]),
            self.contacts[i].copy(),
            self.normals[i].copy(),
            self.gradients[i].copy(),
            int(self.features[i]),
        )

    def probes(self, indices: Sequence[int] | np.ndarray | None = None) -> list[Probe]:
        """Probe objects for the given indices (all when None)."""
        idx = range(len(self)) if indices is None else indices
        return [self[int(i)] for i in idx]


def _approach(part: Part, contacts: np.ndarray, dirs: np.ndarray, edges: np.ndarray, h: float):
    """Start points and corridor ends of probes (rule 4's farthest crossing point)."""
    c = -np.einsum("ij,ij->i", part.normals[edges], dirs)  # |n . l|, positive by rule 1
    slant = np.sqrt(np.clip(1.0 - c * c, 0.0, None)) / c
    # The displaced edge crosses the beam within h (1 + slant) of the nominal contact,
    # and the start must clear the part by more than h: twice that is a safe standoff.
    reach = h * (1.0 + slant)
    t0 = 2.0 * np.maximum(reach, h / c)
    starts = contacts - t0[:, None] * dirs
    ends = contacts + reach[:, None] * dirs * (1.0 + 1e-6)
    return starts, ends


def _validity(
    part: Part,
    contacts: np.ndarray,
    dirs: np.ndarray,
    edges: np.ndarray,
    h: float,
    sin_th: float,
    starts: np.ndarray | None = None,
):
    """Exact conservative validity test (rules 3 and 4 of theory-planar-validity).

    Returns the valid mask. Clearances grow by ``Part.boundary_slack``: arcs bulge out
    of their chords by at most that. ``starts`` default to the candidates' own (a
    plan read from a file passes its stored ones).
    """
    normals = part.normals
    standard, ends = _approach(part, contacts, dirs, edges, h + part.boundary_slack)
    starts = standard if starts is None else starts
    clear = h + part.boundary_slack
    ok = ~shapely.contains_xy(part.polygon, starts[:, 0], starts[:, 1])
    tree = part.edge_tree
    pi, _ = tree.query(shapely.points(starts), predicate="dwithin", distance=clear)
    ok[pi] = False
    corridors = shapely.linestrings(np.stack([starts, ends], axis=1))
    ci, cj = tree.query(corridors, predicate="dwithin", distance=clear)
    other = cj != edges[ci]
    facing = np.einsum("ij,ij->i", normals[cj], dirs[ci]) < sin_th + 1e-12
    ok[ci[other & facing]] = False
    return ok


_DOF = ("x", "y", "rotation (theta)")


def _null_motion(G: np.ndarray, dofs: list[int]) -> np.ndarray | None:
    """A weighted motion (x, y, R theta) no gradient sees, or None when G has full rank."""
    if rank(G) >= len(dofs):
        return None
    v = np.zeros(3)
    v[dofs] = np.linalg.svd(G)[2][-1]
    return v / np.abs(v).max()


def _boundary_invariant(part: Part, v: np.ndarray) -> bool:
    """True when the motion moves no boundary feature (each slides along itself)."""
    R = part.radius
    t, theta = v[:2], v[2] / R
    tol = 1e-9
    for f in part.boundary:
        if f.kind == "line":
            a, b = np.asarray(f.start), np.asarray(f.end)
            n = np.array([b[1] - a[1], a[0] - b[0]]) / max(float(np.hypot(*(b - a))), 1e-300)
            if abs(theta) * R > tol or abs(float(n @ t)) > tol:
                return False
        else:
            q = np.asarray(f.center) - part.centroid
            if np.hypot(*(t + theta * np.array([-q[1], q[0]]))) > tol * max(R, 1.0):
                return False
    return True


def _name_motion(v: np.ndarray) -> str:
    parts = [(d, c) for d, c in enumerate(v) if abs(c) > 1e-6]
    if len(parts) == 1:
        return _DOF[parts[0][0]]
    return "the motion " + " + ".join(f"{c:.3g} {_DOF[d]}" for d, c in parts)


def candidates(
    part: Part,
    sigma: float,
    norm: str = "2",
    directions: str | Sequence[float] | np.ndarray | None = None,
    interior: int = 0,
    steps: int = 8,
    dofs: Sequence[int] = (0, 1, 2),
) -> Candidates:
    """Valid candidate probes near both ends of every edge (thesis section 4.2).

    Parameters
    ----------
    part : Part
    sigma : float
        Pose uncertainty: radius of the ball of the weighted m-norm, in part units.
    norm : {"1", "2", "inf"}
    directions : optional
        Allowed travel directions (see :func:`parse_directions`); default: each
        edge's inward normal. With a set, every edge gets a probe pair per allowed
        direction that faces it robustly.
    interior : int
        Extra evenly spaced candidates per edge and direction between the two end ones.
    steps : int
        On non-convex parts, how many inward positions to try for a blocked end probe.
    dofs : sequence of int
        The pose coordinates (0 x, 1 y, 2 theta) the candidates must constrain.

    Raises
    ------
    PlanError
        When the valid candidates cannot constrain the DOFs; a motion that the
        exact boundary leaves unobservable (a disc's rotation) is named.

    Examples
    --------
    >>> part = Part.builtin("rectangle")
    >>> len(candidates(part, 0.5)), len(candidates(part, 0.5, directions="axis", interior=1))
    (8, 12)
    >>> candidates(part, 30.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: sigma=30 leaves 0 of 4 edges long enough for a probe: ...
    """
    sigma, norm, h, theta_max = _check_inputs(part, sigma, norm, interior, steps)
    sin_th = math.sin(theta_max)
    allowed = parse_directions(directions)
    pairs = _edge_pairs(part, h, sin_th, allowed)
    found = _end_candidates(part, pairs, h, sin_th, steps)
    if interior:
        found.append(_interior_candidates(part, pairs, h, sin_th, interior))
    c = _ordered(part, pairs, found, h)
    edges_long_enough = pairs.edges_long_enough
    if part.has_arcs:
        arcs = arc_candidates(part, h, theta_max, allowed, interior)
        c = {key: np.concatenate([c[key], arcs[key]]) for key in c}
        edges_long_enough += int(arcs["arcs_long_enough"])
    edges, dirs, feats = c["edges"], c["directions"], c["features"]
    grads = gradients(part, c["contacts"], dirs, c["normals"]) if len(edges) else np.zeros((0, 3))
    _check_constrained(part, sigma, grads, feats, list(dofs), edges_long_enough)
    return Candidates(
        part,
        sigma,
        norm,
        c["starts"],
        dirs,
        c["contacts"],
        c["normals"],
        grads,
        edges=edges,
        interior=c["interior"],
        edges_long_enough=edges_long_enough,
        features=feats,
    )


# -- the stages of candidates() ---------------------------------------------------------
def _check_inputs(part: Part, sigma, norm, interior: int, steps: int):
    """Range checks; the motion bound h of a contact over the ball, and the largest turn."""
    sigma = float(sigma)
    if not (math.isfinite(sigma) and sigma > 0):
        raise PlanError(f"sigma must be a positive number, got {sigma}")
    norm = parse_norm(norm)
    if interior < 0 or steps < 1:
        raise PlanError("interior must be >= 0 and steps >= 1")
    R = part.radius
    h = motion_bound(sigma, norm) * (1.0 + 1e-9) + 1e-12 * R
    theta_max = sigma / R
    if theta_max >= math.pi / 2:
        raise PlanError(
            f"sigma={sigma:g} allows rotations of {math.degrees(theta_max):.3g} degrees: "
            "far too large for pose refinement"
        )
    return sigma, norm, h, theta_max


@dataclass(frozen=True)
class _Pairs:
    """(edge, direction) pairs that may carry a probe, with the edge's clear span."""

    edge: np.ndarray
    direction: np.ndarray
    u_min: np.ndarray  # the nearest a contact may sit to either end
    length: np.ndarray
    edges_long_enough: int

    def contact_at(self, part: Part, pairs: np.ndarray, u: np.ndarray) -> np.ndarray:
        e = self.edge[pairs]
        return part.vertices[e] + u[:, None] * part.tangents[e]


def _edge_pairs(part: Part, h: float, sin_th: float, allowed) -> _Pairs:
    """Pair every exact edge with the directions that face it robustly over the ball."""
    normals, lengths = part.normals, part.edge_lengths
    # Only exact edges carry line probes: an arc's chords are not its boundary.
    exact = part.line_edges
    if allowed is None:
        pair_edge = exact
        pair_dir = -normals[exact]
    else:
        dots = normals[exact] @ allowed.T
        pe, pd = np.nonzero(dots < -sin_th - 1e-12)
        pair_edge, pair_dir = exact[pe], allowed[pd]
    c = -np.einsum("ij,ij->i", normals[pair_edge], pair_dir)
    keep = c > sin_th + 1e-12
    pair_edge, pair_dir, c = pair_edge[keep], pair_dir[keep], c[keep]
    # Place strictly outside the tested strip, so rounding cannot put a contact on its edge.
    u_min = h * (1.0 + 1e-6) / c
    L = lengths[pair_edge]
    ok = L > 2.0 * u_min
    return _Pairs(pair_edge[ok], pair_dir[ok], u_min[ok], L[ok], int(np.unique(pair_edge[ok]).size))


def _end_candidates(part: Part, pairs: _Pairs, h: float, sin_th: float, steps: int) -> list:
    """From each end of each pair's edge, step inward until the approach is clear."""
    found = []
    for end in (0, 1):
        pending = np.arange(len(pairs.edge))
        for k in range(steps):
            if not pending.size:
                break
            frac = k / steps
            u_min, L = pairs.u_min[pending], pairs.length[pending]
            u_end = u_min + frac * (L / 2.0 - u_min)
            u = u_end if end == 0 else L - u_end
            contacts = pairs.contact_at(part, pending, u)
            ok = _validity(part, contacts, pairs.direction[pending], pairs.edge[pending], h, sin_th)
            found.append((pending[ok], u[ok], np.zeros(int(ok.sum()), bool)))
            pending = pending[~ok]
            if part.is_convex and part.boundary_slack == 0:
                # Rules 3 and 4 cannot fail on a convex polygon: no need to step. With
                # arcs they can: the clearance grows by the slack, past the end offset.
                break
    return found


def _interior_candidates(part: Part, pairs: _Pairs, h: float, sin_th: float, interior: int):
    """``interior`` evenly spaced candidates between each pair's two end positions."""
    j = np.arange(1, interior + 1) / (interior + 1)
    n = len(pairs.edge)
    pidx = np.repeat(np.arange(n), interior)
    u = np.repeat(pairs.u_min, interior) + np.tile(j, n) * np.repeat(
        pairs.length - 2 * pairs.u_min, interior
    )
    contacts = pairs.contact_at(part, pidx, u)
    ok = _validity(part, contacts, pairs.direction[pidx], pairs.edge[pidx], h, sin_th)
    return pidx[ok], u[ok], np.ones(int(ok.sum()), bool)


def _ordered(part: Part, pairs: _Pairs, found: list, h: float) -> dict:
    """The line candidates by edge, then position along it (plans read naturally, stably)."""
    idx = np.concatenate([f[0] for f in found]) if found else np.zeros(0, int)
    u = np.concatenate([f[1] for f in found]) if found else np.zeros(0)
    interior_mask = np.concatenate([f[2] for f in found]) if found else np.zeros(0, bool)
    order = np.lexsort((u, pairs.edge[idx]))
    idx, u, interior_mask = idx[order], u[order], interior_mask[order]
    edges, dirs = pairs.edge[idx], pairs.direction[idx]
    contacts = pairs.contact_at(part, idx, u)
    return {
        "starts": _approach(part, contacts, dirs, edges, h + part.boundary_slack)[0],
        "directions": dirs,
        "contacts": contacts,
        "normals": part.normals[edges],
        "edges": edges,
        "features": part.edge_feature[edges],
        "interior": interior_mask,
    }


def _check_constrained(part: Part, sigma: float, grads, feats, dofs: list, long_enough: int):
    """Refuse candidates that cannot constrain ``dofs``, naming an unobservable motion."""
    null = _null_motion(grads[:, dofs], dofs) if len(grads) >= len(dofs) else None
    if null is not None and _boundary_invariant(part, null):
        # The rest is what a plan can still bound: drop the coordinate the motion moves most.
        moved = int(np.argmax(np.abs(null)))
        kept = tuple(PLANAR_POSE.coordinates[d] for d in dofs if d != moved)
        raise UnobservableError((f"{_name_motion(null)} (the boundary slides along itself)",), kept)
    if rank(grads[:, dofs]) < len(dofs):
        with_probe = int(np.unique(feats).size)
        detail = "" if with_probe == long_enough else f" ({with_probe} with a clear approach)"
        n = len(part.boundary) if part.has_arcs else part.n_edges
        what = f"{n} edges and arcs" if part.has_arcs else f"{n} edges"
        raise PlanError(
            f"sigma={sigma:g} leaves {long_enough} of {what} long enough for a "
            f"probe{detail}: the pose cannot be constrained"
        )
