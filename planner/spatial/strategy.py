"""Plan 6-DOF probing strategies for meshes, and the ``probe-plan/2`` JSON contract.

Entry point: :func:`plan_mesh` (the command line's ``probe plan part.stl`` should call
``plan_mesh(Mesh.from_file(path, units=...), sigma, eps, ...)``). It returns a
:class:`SpatialStrategy` with the same fields as :class:`planner.Strategy` (probes,
gamma, gamma_all, gamma_certified, lower_bound, count, to_dict / to_json / from_json),
built on the dimension-generic cover code with d = 6.

``probe-plan/2`` with ``"dim": 3``: ``part`` {name, units, source, centroid, radius,
vertices, faces}; ``probes`` [{start, direction, facet, face, contact, normal,
gradient}]; ``gamma``, ``gamma_all``, ``gamma_certified`` (null when infinite),
``certified``, ``certificate_note``, ``lower_bound``, ``candidates``, ``skipped`` (facet
-> reason), ``timings`` (candidates, pool, hull, cover, certificate seconds), ``elapsed_s``.
Above :data:`planner.spatial.pool.POOL_ABOVE` candidates the cover chooses among the
extreme lever arms of each beam class (Gamma_all unchanged; said in the notes).
A plan is checked when read: each probe's contact is re-derived from its start,
direction and facet plane and must lie on its stored face.

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> s = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")
>>> s.count >= 6, s.gamma <= 1.1 * s.gamma_all * (1 + 1e-9), s.certified
(True, True, True)
>>> s2 = SpatialStrategy.from_json(s.to_json())
>>> s2.count == s.count and abs(s2.gamma - s.gamma) < 1e-12 * s.gamma
True
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.certificate.dispatch import certify
from planner.core.displacement import gamma, parse_norm, rank
from planner.core.pose import SPATIAL_POSE
from planner.core.units import convert, likely_unit
from planner.defaults import (
    DEFAULT_EPS,
    DEFAULT_METHOD,
    DEFAULT_NORM,
    DEFAULT_SIGMA,
    DEFAULT_TIME_LIMIT,
)
from planner.errors import AssumedUnitsError, ParameterAdvice, PlanError
from planner.plans.base import PlanBase
from planner.plans.checks import (
    check_targets,
    informative_eps,
    positive,
    resolvable_eps,
    resolvable_sigma,
)
from planner.plans.run import run_cover
from planner.plans.schema import (
    common_fields,
    finish_gamma,
    malformed_fields,
    parse_plan_text,
    probe_eps_of,
)
from planner.progress import stage
from planner.spatial.dofs import (
    parse_spatial_dofs,
    unobservable_error,
)
from planner.spatial.mesh import Mesh
from planner.spatial.pool import POOL_ABOVE, class_hull_pool
from planner.spatial.probes import (
    SpatialProbe,
    spatial_candidates,
    spatial_gradients,
    spatial_motion_bound,
)

__all__ = ["SpatialStrategy", "plan_mesh", "plan_spatial", "SCHEMA_V2"]

SCHEMA_V2 = "probe-plan/2"


@dataclass
class SpatialStrategy(PlanBase):
    """A chosen set of spatial probes and how good it is (fields as :class:`Strategy`).

    Attributes
    ----------
    part : Mesh
    sigma, eps : float
    norm : str
    target : dict
    method : str
    seed : int or None
    n_candidates : int
    probes : list of SpatialProbe
    gamma, gamma_all : float
    lower_bound : int or None
    elapsed_s : float
    candidates : SpatialCandidates or None
    notes : list of str
    skipped : dict
        Facet -> why it holds no candidate.
    timings : dict
        Seconds spent on candidates, the hull (Gamma of all candidates), the cover and
        the certificate.
    dofs : tuple of int
        The pose coordinates planned for (0-5: x, y, z, rx, ry, rz); Gamma and the
        certificate are over these. All six unless ``--dofs`` said otherwise.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> s = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")
    >>> s.dim, s.GRADIENT_DIM, SpatialStrategy.from_json(s.to_json()).count == s.count
    (3, 6, True)
    """

    skipped: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    dofs: tuple[int, ...] = (0, 1, 2, 3, 4, 5)

    def __post_init__(self) -> None:
        self._fill_probe_eps()
        if self.certificate is None:
            t0 = time.perf_counter()
            self.certificate = certify(self)
            self.timings["certificate"] = time.perf_counter() - t0

    dim = 3
    POSE = SPATIAL_POSE

    @property
    def strip_half_width(self) -> float:
        """Largest motion of any part point over the sigma-ball (the tube's radius)."""
        return spatial_motion_bound(self.sigma, self.norm)

    # -- JSON ------------------------------------------------------------------------
    def _dict_head(self) -> dict:
        return {"dim": 3, "part": self.part.to_dict()}

    def _dict_tail(self) -> dict:
        return {"skipped": {str(k): v for k, v in self.skipped.items()}, "timings": self.timings}

    @classmethod
    def from_json(cls, data: str | dict) -> SpatialStrategy:
        """Rebuild a strategy from ``probe-plan/2`` JSON text or its parsed object.

        Raises
        ------
        PlanError
            Not a ``probe-plan/2`` document with ``"dim": 3``, fields missing, or a
            probe that does not meet its stored face.
        """
        data = parse_plan_text(data)
        if data.get("schema") != SCHEMA_V2 or data.get("dim") != 3:
            raise PlanError(f"plan: expected schema {SCHEMA_V2!r} with dim 3")
        with malformed_fields():
            pd = data["part"]
            mesh = Mesh(
                pd["vertices"],
                pd["faces"],
                name=pd.get("name", "part"),
                units=pd.get("units", "mm"),
                source=pd.get("source", "plan"),
                slivers="keep",  # a stored mesh was checked when planned; slivers stay
            )
            if not isinstance(data["probes"], list) or not data["probes"]:
                raise PlanError("probes must be a non-empty list")
            probes = [_checked_probe(mesh, i, p) for i, p in enumerate(data["probes"])]
            fields = common_fields(data, parse_spatial_dofs)
            fields["skipped"] = {int(k): str(v) for k, v in dict(data.get("skipped", {})).items()}
            fields["timings"] = {str(k): float(v) for k, v in dict(data.get("timings", {})).items()}
        s = cls(part=mesh, probes=probes, gamma=finish_gamma(probes, fields), **fields)
        s.notes.append(s.certificate.note)  # re-derived; the file's notes are marked its own
        return s.check_held_claim(data)

    def check_matches(self, mesh: Mesh, rtol: float = 1e-9) -> None:
        """Raise PlanError unless ``mesh`` is the mesh this plan was made for (same faces,
        vertices within ``rtol`` R)."""
        a, b = self.part, mesh
        same = a.vertices.shape == b.vertices.shape and a.faces.shape == b.faces.shape
        same = same and bool((a.faces == b.faces).all())
        same = same and bool(np.abs(a.vertices - b.vertices).max() <= rtol * a.radius)
        if not same:
            units = ("", "") if a.units == b.units else (f" in {a.units}", f" in {b.units}")
            why = "" if a.units == b.units else f": the units differ ({a.units}, not {b.units})"
            raise PlanError(
                f"the plan was made for mesh {a.name!r} ({a.n_faces} faces){units[0]}, "
                f"not for {b.name!r} ({b.n_faces} faces){units[1]}{why}"
            )

    def plot(self, path: str | Path | None = None):
        """A 3-D picture of the part, its beams and contacts (PNG when ``path`` is given)."""
        from planner.spatial.plot import plot_spatial_strategy

        return plot_spatial_strategy(self, path)


def _vector(data: dict, key: str, i: int) -> np.ndarray:
    value = data.get(key)
    ok = isinstance(value, list) and len(value) == 3
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if not ok or not np.isfinite(np.asarray(value, float)).all():
        raise PlanError(f"probe {i}'s {key} must be 3 finite numbers, got {value!r}")
    return np.asarray(value, float)


def _checked_probe(mesh: Mesh, i: int, data: dict) -> SpatialProbe:
    """The probe with contact and gradient re-derived from start, direction and facet."""
    if not isinstance(data, dict):
        raise PlanError(f"probe {i} must be an object")
    start, direction = _vector(data, "start", i), _vector(data, "direction", i)
    length = float(np.linalg.norm(direction))
    if not length > 1e-12:
        raise PlanError(f"probe {i}'s direction is the zero vector")
    direction = direction / length
    facets = mesh.facets
    facet, face = data.get("facet"), data.get("face")
    for name, value, limit in (("facet", facet, len(facets)), ("face", face, mesh.n_faces)):
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < limit:
            raise PlanError(f"probe {i}'s {name} must be an index below {limit}, got {value!r}")
    if facets.face_facet[face] != facet:
        raise PlanError(f"probe {i}: face {face} is not part of facet {facet}")
    n = facets.normals[facet]
    denom = float(n @ direction)
    if not denom < -1e-9:
        raise PlanError(f"probe {i} does not travel into facet {facet}")
    contact = start + (facets.offsets[facet] - float(n @ start)) / denom * direction
    tri = mesh.triangles[face]
    tol = 1e-6 * mesh.radius
    from trimesh.triangles import closest_point

    gap = float(np.linalg.norm(closest_point(tri[None], contact[None])[0] - contact))
    stored = _vector(data, "contact", i)
    if gap > tol or np.linalg.norm(stored - contact) > tol:
        raise PlanError(
            f"probe {i} does not meet face {face} at its stored contact "
            f"(the beam meets facet {facet}'s plane at {contact.round(6).tolist()})"
        )
    g = spatial_gradients(mesh.centroid, mesh.radius, contact[None], direction[None], n[None])[0]
    own = probe_eps_of(data)  # the file's own bound per probe (None: the plan's eps)
    return SpatialProbe(start, direction, int(facet), int(face), contact, n.copy(), g, eps=own)


def plan_mesh(
    part: Mesh,
    sigma: float = DEFAULT_SIGMA,
    eps: float = DEFAULT_EPS,
    norm: str = DEFAULT_NORM,
    tolerance: float | None = None,
    target_gamma: float | None = None,
    max_probes: int | None = None,
    method: str = DEFAULT_METHOD,
    directions=None,
    groups=None,
    costs=None,
    seed: int | None = 0,
    time_limit: float = DEFAULT_TIME_LIMIT,
    dofs=None,
) -> SpatialStrategy:
    """Compute a near-minimal 6-DOF probing strategy for a mesh.

    Parameters
    ----------
    part : Mesh
    sigma, eps : float
        Pose uncertainty (radius of the 6-D weighted ball) and reading error, in the
        mesh's units (convert a mesh in metres with ``Mesh.converted("mm")``).
    norm : {"1", "2", "inf"}
    tolerance, target_gamma, max_probes : optional
        At most one target, as for :func:`planner.plan` (default tolerance 0.1).
    method : {"auto", "bg", "greedy", "exact"}
    directions : optional
        "normal" (default), "axis", or (d, 3) direction vectors.
    groups, costs : optional
        Candidates chosen all-or-none, and costs per element (see CoverProblem).
    seed : int, optional
    time_limit : float
    dofs : str or sequence, optional
        Plan for these coordinates only (``"x,y,z,rx,ry"``, names or indices 0-5; see
        :func:`planner.spatial.dofs.parse_spatial_dofs`): for a part whose candidates
        leave a motion unobservable. Gamma and the certificate are over these.

    Raises
    ------
    PlanError
        Bad parameters, candidates that cannot constrain the planned coordinates (the
        message names the unobservable motion and the ``--dofs`` to plan instead), or
        an unreachable target.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> s = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")
    >>> s.count >= 6, s.certified, sorted(s.timings)
    (True, True, ['candidates', 'certificate', 'cover', 'hull', 'pool'])
    """
    return plan_spatial(
        part, sigma, eps, norm, tolerance, target_gamma, max_probes, method, directions,
        groups, costs, seed, time_limit, dofs,
    )  # fmt: skip


def plan_spatial(
    part,
    sigma: float,
    eps: float,
    norm: str,
    tolerance,
    target_gamma,
    max_probes,
    method: str,
    directions,
    groups,
    costs,
    seed,
    time_limit: float,
    dofs,
    candidates=None,
    plan_type=None,
):
    """:func:`plan_mesh` with the candidates and the plan class given: the one 6-DOF
    pipeline, for meshes and for the STEP solids of :mod:`planner.brep` (their own
    candidates on exact faces, their own plan class).

    Parameters
    ----------
    part, sigma, eps, norm, tolerance, target_gamma, max_probes, method, directions,
    groups, costs, seed, time_limit, dofs
        As for :func:`plan_mesh`, all given.
    candidates : callable, optional
        ``(part, sigma, norm, directions=...) -> SpatialCandidates`` (default the mesh's).
    plan_type : type, optional
        The plan class built (default :class:`SpatialStrategy`).

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> s = plan_spatial(Mesh.builtin("tetrahedron"), 0.5, 0.025, "2", None, None, None,
    ...                  "greedy", None, None, None, 0, 10.0, None)
    >>> type(s).__name__, s.count
    ('SpatialStrategy', 12)
    """
    plan_type = SpatialStrategy if plan_type is None else plan_type
    # Looked up when called (not bound as a default), so the mesh's is the module's own.
    candidates = spatial_candidates if candidates is None else candidates
    t0 = time.perf_counter()
    sigma, eps = positive("sigma", sigma), positive("eps", eps)
    time_limit = positive("time_limit", time_limit)
    norm = parse_norm(norm)
    targets = check_targets(tolerance, target_gamma, max_probes)
    dof_idx = parse_spatial_dofs(dofs)
    stage("plan", "candidates")  # planner.progress: a listener's bar, if any
    try:
        eps = resolvable_eps(eps, part.radius, part.units)
        sigma = resolvable_sigma(sigma, part.radius, part.units)
        eps = informative_eps(eps, sigma, part.units)
        cands = candidates(part, sigma, norm, directions=directions)
    except ValueError as exc:
        raise _with_size(exc, part, sigma) from None
    t_cands = time.perf_counter()
    G_all = cands.gradients[:, list(dof_idx)]
    if rank(G_all) < len(dof_idx):
        raise unobservable_error(cands.gradients, part.centroid, part.radius, dof_idx)
    # Large parts cover the pool of extreme lever arms per beam class (Gamma_all is the
    # whole set's: planner.spatial.pool); groups and costs index every candidate.
    pool = np.arange(len(cands))
    pool_notes = []
    if len(cands) > POOL_ABOVE and groups is None and costs is None:
        pool = class_hull_pool(cands)
        pool_notes.append(
            f"pool: the cover chose among {len(pool)} of {len(cands)} candidates, the extreme "
            f"lever arms of each beam class ({len(cands) - len(pool)} left out; Gamma_all is "
            "the whole set's)"
        )
    t_pool = time.perf_counter()
    stage("plan", "cover")
    run = run_cover(G_all[pool], eps, norm, targets, method, seed, time_limit, groups, costs)
    result = run.result
    chosen = pool[np.asarray(result.probes, np.int64)]
    tolerance, target_gamma, max_probes = targets
    out = plan_type(
        part=part,
        sigma=sigma,
        eps=eps,
        norm=norm,
        target={"tolerance": tolerance, "target_gamma": target_gamma, "max_probes": max_probes},
        method=result.method,
        seed=seed,
        n_candidates=len(cands),
        probes=cands.probes(chosen),
        gamma=gamma(G_all[chosen], eps, norm),
        gamma_all=run.gamma_all,
        # A count proven for the pool is no bound for the whole set; the rank is: fewer
        # probes than pose coordinates leave a motion unseen (Gamma = inf).
        lower_bound=run.lower_count if len(pool) == len(cands) else G_all.shape[1],
        elapsed_s=0.0,
        candidates=cands,
        notes=[*part.notes, *result.notes, cands.skipped_summary(), *pool_notes],
        skipped=dict(cands.skipped),
        timings={
            "candidates": t_cands - t0,
            "pool": t_pool - t_cands,
            "hull": run.hull_s,
            "cover": run.cover_s,
        },
        dofs=dof_idx,
    )
    out.elapsed_s = time.perf_counter() - t0
    stage("plan", "certificate")
    out.notes.append(out.certificate.note)
    return out


#: A part whose radius is below this many sigma is implausible in its assumed unit.
IMPLAUSIBLE_RADII = 10.0


def _with_size(exc: ValueError, part: Mesh, sigma: float) -> PlanError:
    """The refusal, and when the file gave no units and the part is small or large
    beside sigma or for a part, how big it is and which ``units`` would fit (5 of 9 real
    meshes were refused with messages about facets or rotations, never about units)."""
    plain = exc if isinstance(exc, PlanError) else PlanError(str(exc))
    if not part.units_assumed or isinstance(exc, ParameterAdvice):
        return plain
    size = float(np.ptp(part.vertices, axis=0).max())
    size_mm = convert(size, part.units, "mm")
    if part.radius >= IMPLAUSIBLE_RADII * sigma and 2.0 <= size_mm <= 2000.0:
        return plain  # a plausible size: the refusal is not about units
    unit = likely_unit(size, part.units)
    mm = convert(size, unit, "mm") if unit is not None else None
    return AssumedUnitsError(str(exc), size, part.units, unit, mm)
