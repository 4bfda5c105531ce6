"""Candidate line probes on meshes and their 6-D reading gradients.

A probe starts outside the mesh and travels along a unit direction; its reading is the
distance to the first hit. Candidates sit near the corners of every facet, valid for
every pose in the sigma-ball; where facets are too small (curved, tessellated regions)
smooth patches carry probes instead. Each has its weighted gradient
``g = (n, (p x n) / R) / (n . l)`` (reading change ~ ``g . w``, ``w = (x, y, z, R r)``).

Gradient: docs/theory/spatial.md#theory-spatial-gradient
Validity (rules 1-4, the first hit on the target): docs/theory/spatial.md#theory-spatial-validity
Placement: docs/theory/spatial.md#theory-spatial-candidates
Curved regions: docs/theory/spatial.md#theory-spatial-curved

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> c = spatial_candidates(Mesh.builtin("tetrahedron"), sigma=0.5)
>>> len(c), c.gradients.shape
(12, (12, 6))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from trimesh.triangles import closest_point

from planner.core.displacement import parse_norm, rank
from planner.core.pose import SPATIAL_POSE
from planner.errors import PlanError
from planner.plans.candidates import CandidateSet
from planner.spatial.facet_corners import polygon_corner_contacts, triangle_corner_contacts
from planner.spatial.patches import faces_near, mesh_spheres
from planner.spatial.patches import pairs_near as _pairs_near
from planner.spatial.segment_distance import segment_triangle_distance
from planner.spatial.surface_probes import patch_candidates

__all__ = [
    "SpatialProbe",
    "SpatialCandidates",
    "spatial_candidates",
    "spatial_gradients",
    "spatial_motion_bound",
    "max_rotation",
    "parse_spatial_directions",
    "AXIS_DIRECTIONS_3D",
]

AXIS_DIRECTIONS_3D = np.vstack([np.eye(3), -np.eye(3)])

# Placements keep this relative margin beyond the proven radius, so rounding cannot
# put a contact exactly on the limit of rule 2.
_MARGIN = 1e-6


def spatial_motion_bound(sigma: float, norm: str) -> float:
    """Largest motion of any part point over the 6-D sigma-ball of the weighted m-norm.

    A point at distance rho <= R from the centroid moves by at most
    ``|t| + rho |r| <= |t| + R |r|`` (the chord ``2 rho sin(|r|/2) <= rho |r|``).
    Over ``||(t, R r)||_m <= sigma``: m = 1 gives ``sigma``; m = 2 gives ``sqrt(2) sigma``
    (Cauchy-Schwarz on ``(|t|, R|r|)``); m = inf gives ``2 sqrt(3) sigma``
    (``|t|, R|r| <= sqrt(3) sigma``).

    Examples
    --------
    >>> round(spatial_motion_bound(1.0, "inf"), 12)
    3.464101615138
    """
    factor = {"1": 1.0, "2": math.sqrt(2.0), "inf": 2.0 * math.sqrt(3.0)}[parse_norm(norm)]
    return factor * float(sigma)


def max_rotation(sigma: float, radius: float, norm: str) -> float:
    """Largest rotation angle ``|r|`` over the sigma-ball (radians).

    Examples
    --------
    >>> round(max_rotation(0.5, 10.0, "inf"), 6)   # sqrt(3) sigma / R
    0.086603
    """
    factor = math.sqrt(3.0) if parse_norm(norm) == "inf" else 1.0
    return factor * float(sigma) / float(radius)


def spatial_gradients(
    centroid: np.ndarray,
    radius: float,
    contacts: np.ndarray,
    directions: np.ndarray,
    normals: np.ndarray,
) -> np.ndarray:
    """Weighted reading gradients ``(n, (p x n) / R) / (n . l)``, shape (k, 6).

    Examples
    --------
    >>> g = spatial_gradients(np.zeros(3), 10.0, [[0, 0, 5.0]], [[0, 0, -1.0]], [[0, 0, 1.0]])
    >>> (g + 0.0).tolist()   # a beam down onto a top face reads z only, with a minus sign
    [[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]]
    """
    p = np.asarray(contacts, float).reshape(-1, 3) - np.asarray(centroid, float)
    n = np.asarray(normals, float).reshape(-1, 3)
    nl = np.einsum("ij,ij->i", n, np.asarray(directions, float).reshape(-1, 3))
    return np.hstack([n, np.cross(p, n) / float(radius)]) / nl[:, None]


def parse_spatial_directions(spec) -> np.ndarray | None:
    """Allowed travel directions: None (each facet's inward normal) or a (d, 3) array.

    Parameters
    ----------
    spec : None, "normal", "axis" (the six axis directions), or an array of vectors.

    Raises
    ------
    ValueError
        Anything else, a zero vector, or non-finite numbers.

    Examples
    --------
    >>> parse_spatial_directions("axis").shape, parse_spatial_directions(None)
    ((6, 3), None)
    >>> parse_spatial_directions([0, 0, 2]).tolist()
    [[0.0, 0.0, 1.0]]
    """
    if spec is None:
        return None
    if isinstance(spec, str):
        text = spec.strip().lower()
        if text in ("normal", "normals", ""):
            return None
        if text == "axis":
            return AXIS_DIRECTIONS_3D.copy()
        raise ValueError(f"directions must be 'normal', 'axis' or (d, 3) vectors, got {spec!r}")
    arr = np.asarray(spec, float)
    if arr.ndim == 1 and arr.size == 3:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != 3 or not len(arr) or not np.isfinite(arr).all():
        raise ValueError("directions: expected a (d, 3) array of finite vectors")
    lengths = np.linalg.norm(arr, axis=1)
    if (lengths == 0).any():
        raise ValueError("directions: a zero direction vector")
    return arr / lengths[:, None]


@dataclass(frozen=True, eq=False)
class SpatialProbe:
    """One line probe in space (fields as in ``probe-plan/2``).

    Attributes
    ----------
    start, direction, contact, normal : numpy.ndarray, shape (3,)
    facet : int
        Target facet (:class:`planner.spatial.facets.Facets`).
    face : int
        The triangle holding the nominal contact.
    gradient : numpy.ndarray, shape (6,)
    patch : int
        The smooth patch (:mod:`planner.spatial.patches`) of a probe whose tube spans
        several triangles of it (:mod:`planner.spatial.surface_probes`); -1 for a probe whose
        tube stays on its planar facet.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> p = spatial_candidates(Mesh.builtin("block-pocket"), sigma=0.5)[0]
    >>> p.facet, round(p.nominal_reading, 6), sorted(p.to_dict())
    (0, 2.828553, ['contact', 'direction', 'face', 'facet', 'gradient', 'normal', 'start'])
    >>> from planner.spatial.strategy import plan_mesh
    >>> sorted(plan_mesh(Mesh.builtin("block-pocket")).probes[0].to_dict())[2]  # the plan's eps
    'eps'
    """

    start: np.ndarray
    direction: np.ndarray
    facet: int
    face: int
    contact: np.ndarray
    normal: np.ndarray
    gradient: np.ndarray
    patch: int = -1
    eps: float | None = None

    @property
    def nominal_reading(self) -> float:
        """Distance from start to contact."""
        return float(np.linalg.norm(self.contact - self.start))

    def to_dict(self) -> dict:
        """The probe as a ``probe-plan/2`` object (``patch`` only for patch probes)."""
        out = {
            "start": self.start.tolist(),
            "direction": self.direction.tolist(),
            "facet": int(self.facet),
            "face": int(self.face),
            "contact": self.contact.tolist(),
            "normal": self.normal.tolist(),
            "gradient": self.gradient.tolist(),
        }
        if self.patch >= 0:
            out["patch"] = int(self.patch)
        if self.eps is not None:
            out["eps"] = float(self.eps)
        return out


@dataclass(frozen=True, eq=False, init=False)
class SpatialCandidates(CandidateSet):
    """Valid candidate probes of a mesh, as parallel arrays.

    The fields of :class:`~planner.plans.candidates.CandidateSet` (``part``, also named
    ``mesh`` here; sigma, norm; starts, directions, contacts, normals of shape (k, 3);
    gradients (k, 6) over :data:`~planner.core.pose.SPATIAL_POSE`), and:

    Attributes
    ----------
    facets, faces : numpy.ndarray of int, shape (k,)
        Target facet and the triangle holding the nominal contact.
    skipped : dict
        Facet index -> one-line reason it holds no candidate (facets reached by patch
        probes are not listed).
    patches : numpy.ndarray of int, shape (k,)
        Patch of each patch probe, -1 for facet probes (:attr:`SpatialProbe.patch`).
    patch_skipped : dict
        Patch index -> one-line reason it holds no patch probe (patches tried only).

    The constructor takes ``(part, sigma, norm, starts, directions, facets, faces,
    contacts, normals, gradients, skipped, patches, patch_skipped)``, in that order.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> c = spatial_candidates(Mesh.builtin("block-pocket"), sigma=0.5)
    >>> len(c), c.skipped_summary(), c.pose.dim
    (88, 'every usable facet holds a candidate', 6)
    """

    pose = SPATIAL_POSE

    facets: np.ndarray
    faces: np.ndarray
    skipped: dict
    patches: np.ndarray
    patch_skipped: dict

    def __init__(
        self,
        part,
        sigma: float,
        norm: str,
        starts: np.ndarray,
        directions: np.ndarray,
        facets: np.ndarray,
        faces: np.ndarray,
        contacts: np.ndarray,
        normals: np.ndarray,
        gradients: np.ndarray,
        skipped: dict | None = None,
        patches: np.ndarray | None = None,
        patch_skipped: dict | None = None,
    ) -> None:
        # Written out to keep the positional order this class had before it shared
        # CandidateSet's fields (a generated one puts those first); the names are the
        # fields', so dataclasses.replace works.
        values = {
            "part": part,
            "sigma": sigma,
            "norm": norm,
            "starts": starts,
            "directions": directions,
            "contacts": contacts,
            "normals": normals,
            "gradients": gradients,
            "facets": facets,
            "faces": faces,
            "skipped": {} if skipped is None else skipped,
            "patches": np.full(len(facets), -1, np.int64) if patches is None else patches,
            "patch_skipped": {} if patch_skipped is None else patch_skipped,
        }
        for name, value in values.items():
            object.__setattr__(self, name, value)
        self.__post_init__()

    @property
    def mesh(self):
        """The mesh (:attr:`part`)."""
        return self.part

    def __getitem__(self, i: int) -> SpatialProbe:
        return SpatialProbe(
            self.starts[i].copy(),
            self.directions[i].copy(),
            int(self.facets[i]),
            int(self.faces[i]),
            self.contacts[i].copy(),
            self.normals[i].copy(),
            self.gradients[i].copy(),
            int(self.patches[i]),
        )

    def probes(self, indices=None) -> list[SpatialProbe]:
        """Probe objects for the given indices (all when None)."""
        idx = range(len(self)) if indices is None else indices
        return [self[int(i)] for i in idx]

    def skipped_summary(self) -> str:
        """One line: how many facets hold no candidate, and why (by reason)."""
        tail = ""
        if self.patch_skipped:
            tail = f"; {len(self.patch_skipped)} curved patches hold no probe"
        if (self.patches >= 0).any():
            n = len(np.unique(self.patches[self.patches >= 0]))
            tail = f"; {n} curved patches hold probes{tail}"
        if not self.skipped:
            return "every usable facet holds a candidate" + tail
        reasons: dict[str, int] = {}
        for text in self.skipped.values():
            key = text.split(":", 1)[0]
            reasons[key] = reasons.get(key, 0) + 1
        parts = ", ".join(f"{n} {k}" for k, n in sorted(reasons.items(), key=lambda kv: -kv[1]))
        n = len(self.skipped)
        return f"{n} of {len(self.mesh.facets)} facets hold no candidate: {parts}{tail}"


def _face_of(facets, facet: np.ndarray, contacts: np.ndarray, spheres) -> np.ndarray:
    """The member triangle of each contact's facet that it is deepest inside."""
    out = np.array([facets.members[int(k)][0] for k in facet], np.int64)
    multi = np.flatnonzero(facets.sizes[facet] > 1)
    if not multi.size:
        return out
    centers, radii = spheres
    ci, tj = _pairs_near(centers, radii, contacts[multi], np.zeros(len(multi)), 0.0)
    same = facets.face_facet[tj] == facet[multi][ci]
    ci, tj = ci[same], tj[same]
    depth = _min_barycentric(facets.mesh.triangles[tj], contacts[multi][ci])
    # Highest depth per candidate: sort by (candidate, -depth), keep each first row.
    order = np.lexsort((-depth, ci))
    ci, tj = ci[order], tj[order]
    first = np.flatnonzero(np.concatenate([[True], ci[1:] != ci[:-1]]))
    out[multi[ci[first]]] = tj[first]
    return out


def _min_barycentric(tri: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Smallest barycentric coordinate of each point in its triangle's plane (>= 0 inside)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    nn = np.einsum("ij,ij->i", n, n)
    la = np.einsum("ij,ij->i", np.cross(c - b, p - b), n) / nn
    lb = np.einsum("ij,ij->i", np.cross(a - c, p - c), n) / nn
    return np.minimum(np.minimum(la, lb), 1.0 - la - lb)


def _blocked(mesh, facets, starts, contacts, ends, dirs, target, h, sin_th):
    """Rules 3 and 4: True where a triangle outside the target facet breaks them.

    A triangle that could face the beam must stay farther than h from the corridor
    ``[start, end]``; any other must stay farther than h from the start and must not
    meet the segment ``[start, contact]`` (so the start is outside the part). Both
    conditions can fail only for a triangle within h of the corridor, so the search is
    :func:`planner.spatial.patches.faces_near` (every pair at exact distance <= h, its
    culling steps exact lower bounds), then the back-facing pairs are measured again.
    """
    tri = mesh.triangles

    def other_facet(ci, tj):
        return facets.face_facet[tj] != target[ci]

    ci, tj = faces_near(mesh, starts, ends, h, select=other_facet)
    out = np.zeros(len(starts), bool)
    facing = np.einsum("ij,ij->i", mesh.face_normals[tj], dirs[ci]) < sin_th + 1e-12
    facing |= mesh.degenerate[tj]
    # A facing triangle within h of the corridor breaks rule 3.
    out[ci[facing]] = True
    ci, tj = ci[~facing], tj[~facing]
    # A back-facing one matters only near the start or across [start, contact]: a start
    # more than h from its plane with the contact on the same side rules out both.
    n, a = mesh.face_normals[tj], tri[tj, 0]
    d0 = np.einsum("ij,ij->i", n, starts[ci] - a)
    dc = np.einsum("ij,ij->i", n, contacts[ci] - a)
    far = (np.abs(d0) > h) & (np.sign(d0) == np.sign(dc)) & (dc != 0)
    ci, tj = ci[~far], tj[~far]
    if len(ci):
        seg = np.stack([starts[ci], contacts[ci]], axis=1)
        dist = segment_triangle_distance(seg, tri[tj])
        near_start = np.full(len(ci), np.inf)
        back = (dist > 1e-12 * mesh.radius) & (dist <= h)
        if back.any():
            q = starts[ci[back]]
            near_start[back] = np.linalg.norm(closest_point(tri[tj[back]], q) - q, axis=1)
        hit = (dist <= 1e-12 * mesh.radius) | (near_start <= h)
        out[ci[hit]] = True
    return out


def spatial_candidates(
    mesh,
    sigma: float,
    norm: str = "2",
    directions=None,
    patches: bool = True,
    check_rank: bool = True,
) -> SpatialCandidates:
    """Valid candidate probes near the corners of every facet (theory-spatial-candidates).

    Parameters
    ----------
    mesh : Mesh
    sigma : float
        Radius of the 6-D ball of weighted displacements, in the mesh's units.
    norm : {"1", "2", "inf"}
    directions : optional
        None or "normal" (each facet's inward normal), "axis", or (d, 3) vectors.
    patches : bool
        Also place probes on smooth curved patches where the facets are too small
        (:mod:`planner.spatial.surface_probes`); False for facet probes only.
    check_rank : bool
        Refuse candidates that cannot constrain all six coordinates (False: a caller
        that adds probes of its own, as :mod:`planner.brep.candidates` does, checks).

    Raises
    ------
    PlanError
        Bad sigma, rotations too large, or candidates that cannot constrain 6 DOF.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> c = spatial_candidates(Mesh.builtin("tetrahedron"), sigma=0.5)
    >>> len(c), c.gradients.shape
    (12, (12, 6))
    """
    sigma, norm, h, theta = _check_inputs(mesh, sigma, norm)
    sin_th = math.sin(theta)
    allowed = parse_spatial_directions(directions)
    facets = mesh.facets
    skipped: dict[int, str] = {}
    usable = np.flatnonzero(facets.usable)
    for k in np.flatnonzero(~facets.usable):
        skipped[int(k)] = "sliver: zero area"
    pre = None
    if patches:
        usable, pre = _curved_facets(mesh, usable, theta, h, allowed, skipped)
    pairs = _facet_pairs(mesh, usable, allowed, theta, h, sin_th, skipped)
    pidx, contacts = _corner_contacts(mesh, pairs, usable, skipped)
    found = _clear_approach(mesh, pairs, pidx, contacts, h, sin_th, skipped)
    if patches:
        found = _with_patch_probes(mesh, found, skipped, theta, h, allowed, pre)
    target, patch = found["facets"], found["patches"]
    normals = facets.normals[target]
    grads = spatial_gradients(mesh.centroid, mesh.radius, found["contacts"], found["dirs"], normals)
    if check_rank:
        _check_constrained(sigma, grads, target, patch, len(skipped), len(facets))
    return SpatialCandidates(
        mesh,
        sigma,
        norm,
        found["starts"],
        found["dirs"],
        target,
        found["faces"],
        found["contacts"],
        normals,
        grads,
        {k: skipped[k] for k in sorted(skipped)},
        patch,
        {k: found["patch_skipped"][k] for k in sorted(found["patch_skipped"])},
    )


# -- the stages of spatial_candidates() -------------------------------------------------
def _check_inputs(mesh, sigma, norm):
    """Range checks; the motion bound h of a part point over the ball, the largest turn."""
    sigma = float(sigma)
    if not (math.isfinite(sigma) and sigma > 0):
        raise PlanError(f"sigma must be a positive number, got {sigma}")
    norm = parse_norm(norm)
    R = mesh.radius
    theta = max_rotation(sigma, R, norm)
    if theta >= math.pi / 4:
        raise PlanError(
            f"sigma={sigma:g} allows rotations of {math.degrees(theta):.3g} degrees: "
            "far too large for pose refinement"
        )
    h = spatial_motion_bound(sigma, norm) * (1.0 + 1e-9) + 1e-12 * R
    return sigma, norm, h, theta


def _curved_facets(mesh, usable: np.ndarray, theta: float, h: float, allowed, skipped: dict):
    """Take the one-triangle facets of curved patches that hold patch probes off ``usable``.

    Thinned per grid cell, patch probes replace three corner probes on each of thousands
    of tiny triangles. Returns the facets left and those patch probes.
    """
    facets = mesh.facets
    fp = mesh.patches.face_patch
    first = np.array([m[0] for m in facets.members], np.int64)
    pf_pairs = np.unique(np.stack([fp, facets.face_facet]), axis=1)
    n_facets_of = np.bincount(pf_pairs[0][pf_pairs[0] >= 0], minlength=len(mesh.patches))
    single_facet = facets.sizes[usable] == 1
    # A curved patch's triangles are not coplanar: it spans more than one facet.
    in_curved = (fp[first[usable]] >= 0) & (n_facets_of[np.maximum(fp[first[usable]], 0)] > 1)
    curved = usable[single_facet & in_curved]
    # Only where the patch holds a patch probe: elsewhere (thin brackets, tight
    # curvature) the corner probes of the facet rule stay.
    pre = patch_candidates(mesh, first[curved], theta, h, allowed)
    curved = curved[np.isin(fp[first[curved]], pre["patches"])]
    for k in curved:
        skipped[int(k)] = (
            f"curved: facet {k} is one triangle of curved patch {fp[first[k]]} "
            "(it takes patch probes only)"
        )
    return np.setdiff1d(usable, curved), pre


@dataclass(frozen=True)
class _Pairs:
    """(facet, direction) pairs that face robustly, with rule 2's radius and |n . l|."""

    facet: np.ndarray
    direction: np.ndarray
    c: np.ndarray  # -n . l
    u: np.ndarray  # radius of the disk that must fit inside the facet


def _facet_pairs(mesh, usable, allowed, theta: float, h: float, sin_th: float, skipped):
    """Pair every usable facet with the directions that face it in every pose (rule 1)."""
    fn = mesh.facets.normals
    if allowed is None:
        pair_facet, pair_dir = usable, -fn[usable]
    else:
        dots = fn[usable] @ allowed.T
        pf, pd = np.nonzero(dots < -sin_th - 1e-12)
        pair_facet, pair_dir = usable[pf], allowed[pd]
        for k in np.setdiff1d(usable, pair_facet):
            skipped[int(k)] = "no direction: no allowed direction faces it in every pose"
    c = -np.einsum("ij,ij->i", fn[pair_facet], pair_dir)
    keep = c > sin_th + 1e-12
    pair_facet, pair_dir, c = pair_facet[keep], pair_dir[keep], c[keep]
    c_min = np.sin(np.arcsin(np.clip(c, -1.0, 1.0)) - theta)
    return _Pairs(pair_facet, pair_dir, c, h / c_min * (1.0 + _MARGIN))


def _corner_contacts(mesh, pairs: _Pairs, usable: np.ndarray, skipped: dict):
    """Rule 2: contacts near each corner with their disk inside the facet.

    Returns the pair of each contact and the contacts; facets where no disk fits (or
    that no pair kept) are given their reason in ``skipped``.
    """
    facets, tri = mesh.facets, mesh.triangles
    single = facets.sizes[pairs.facet] == 1
    cand_pair, cand_contact = [], []
    if single.any():
        si = np.flatnonzero(single)
        faces = np.array([facets.members[k][0] for k in pairs.facet[si]], np.int64)
        pts, fits = triangle_corner_contacts(tri[faces], pairs.u[si])
        cand_pair.append(np.repeat(si[fits], 3))
        cand_contact.append(pts[fits].reshape(-1, 3))
    multi = np.flatnonzero(~single)
    owner, pts = polygon_corner_contacts(facets, pairs.facet[multi], pairs.u[multi])
    cand_pair.append(multi[owner])
    cand_contact.append(pts)
    pidx = np.concatenate(cand_pair) if cand_pair else np.zeros(0, np.int64)
    contacts = np.concatenate(cand_contact) if cand_contact else np.zeros((0, 3))
    fitted = set(np.unique(pairs.facet[pidx]).tolist())
    for i in np.setdiff1d(np.arange(len(pairs.facet)), pidx):
        k = int(pairs.facet[i])
        if k not in fitted and k not in skipped:
            skipped[k] = (
                f"too small: facet {k} has no point {pairs.u[i]:.3g} {mesh.units} from its "
                "edges (the sigma-tube does not fit)"
            )
    for k in np.setdiff1d(usable, pairs.facet):
        skipped.setdefault(int(k), "edge-on: it does not face its beam in every pose")
    return pidx, contacts


def _clear_approach(mesh, pairs: _Pairs, pidx, contacts, h: float, sin_th: float, skipped):
    """Rules 3 and 4: start each probe, keep those with a clear corridor, in order.

    Returns the kept probes (starts, dirs, facets, contacts, faces) sorted by facet,
    then contact, facets left without a probe marked blocked in ``skipped``.
    """
    facets = mesh.facets
    dirs = pairs.direction[pidx]
    reach = h + pairs.u[pidx]
    t0 = 2.0 * np.maximum(reach, h / pairs.c[pidx])
    starts = contacts - t0[:, None] * dirs
    ends = contacts + (reach * (1.0 + _MARGIN))[:, None] * dirs
    target = pairs.facet[pidx]
    spheres = mesh_spheres(mesh)
    ok = np.ones(len(pidx), bool)
    if len(pidx):
        ok = ~_blocked(mesh, facets, starts, contacts, ends, dirs, target, h, sin_th)
    for k in np.setdiff1d(np.unique(target), target[ok]):
        skipped[int(k)] = f"blocked: another face comes within the tube of every probe of {k}"
    starts, dirs, target, contacts = starts[ok], dirs[ok], target[ok], contacts[ok]
    # Contacts to 9 digits of R: coordinates that tie must not be ordered by rounding
    # (the same part drawn in another unit would list its candidates in another order).
    key = np.round(contacts / mesh.radius, 9)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0], target))
    starts, dirs, target, contacts = starts[order], dirs[order], target[order], contacts[order]
    return {
        "starts": starts,
        "dirs": dirs,
        "facets": target,
        "contacts": contacts,
        "faces": _face_of(facets, target, contacts, spheres),
        "patches": np.full(len(target), -1, np.int64),
        "patch_skipped": {},
    }


def _with_patch_probes(mesh, found: dict, skipped: dict, theta: float, h: float, allowed, pre):
    """Append the patch probes (those of the curved facets and the fallback ones).

    Facets whose triangles a patch probe covers leave ``skipped``.
    """
    face_facet = mesh.facets.face_facet
    extra, patch_skipped = _patch_fallback(mesh, skipped, theta, h, allowed, pre)
    for k in np.unique(face_facet[extra["members"]]):
        skipped.pop(int(k), None)
    return {
        "starts": np.vstack([found["starts"], extra["starts"]]),
        "dirs": np.vstack([found["dirs"], extra["directions"]]),
        "facets": np.concatenate([found["facets"], face_facet[extra["faces"]]]),
        "contacts": np.vstack([found["contacts"], extra["contacts"]]),
        "faces": np.concatenate([found["faces"], extra["faces"]]),
        "patches": np.concatenate([found["patches"], extra["patches"]]),
        "patch_skipped": patch_skipped,
    }


def _check_constrained(sigma: float, grads, target, patch, n_skipped: int, n_facets: int):
    """Refuse candidates whose gradients cannot constrain every pose coordinate."""
    if rank(grads) < SpatialCandidates.pose.dim:
        n_patch = len(np.unique(patch[patch >= 0]))
        raise PlanError(
            f"sigma={sigma:g}: the {len(np.unique(target[patch < 0]))} facets and {n_patch} "
            "curved patches with valid probes cannot constrain all 6 degrees of freedom "
            f"({n_skipped} of {n_facets} facets skipped)"
        )


def _patch_fallback(mesh, skipped: dict, theta: float, h: float, allowed, pre=None):
    """Patch probes on the triangles of facets too small (or blocked) for a facet probe.

    Returns the probes (:func:`planner.spatial.surface_probes.patch_candidates`, with those of
    ``pre`` on the curved facets, plus ``members``: the triangles of every patch that
    holds one) and, per patch tried in vain, the reason.
    """
    facets, patches = mesh.facets, mesh.patches
    small = [k for k, why in skipped.items() if why.startswith(("too small", "blocked"))]
    faces = np.concatenate([facets.members[k] for k in small]) if small else np.zeros(0, int)
    faces = faces[patches.sizes[patches.face_patch[faces]] >= 2] if len(faces) else faces
    out = patch_candidates(mesh, faces, theta, h, allowed)
    if pre is not None:
        for key in ("starts", "directions", "contacts"):
            out[key] = np.vstack([pre[key], out[key]])
        for key in ("faces", "patches", "tried"):
            out[key] = np.concatenate([pre[key], out[key]])
        out["tried"] = np.unique(out["tried"])
    held = np.unique(out["patches"])
    out["members"] = (
        np.concatenate([patches.members[p] for p in held]) if len(held) else np.zeros(0, int)
    )
    reasons = {}
    sizes = patches.sizes
    for p in np.setdiff1d(out["tried"], held):
        reasons[int(p)] = (
            f"too curved or small: patch {p} ({sizes[p]} triangles) has no point whose "
            "sigma-tube stays on it, facing the beam"
        )
    return out, reasons
