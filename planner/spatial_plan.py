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
-> reason), ``timings`` (candidates, hull, cover, certificate seconds), ``elapsed_s``.
A plan is checked when read: each probe's contact is re-derived from its start,
direction and facet plane and must lie on its stored face.

Examples
--------
>>> from planner.mesh import Mesh
>>> s = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")
>>> s.count >= 6, s.gamma <= 1.1 * s.gamma_all * (1 + 1e-9), s.certified
(True, True, True)
>>> s2 = SpatialStrategy.from_json(s.to_json())
>>> s2.count == s.count and abs(s2.gamma - s.gamma) < 1e-12 * s.gamma
True
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.certificate import Certificate
from planner.cover import CoverProblem, best_with_k, solve
from planner.defaults import (
    DEFAULT_EPS,
    DEFAULT_METHOD,
    DEFAULT_NORM,
    DEFAULT_SIGMA,
    DEFAULT_TIME_LIMIT,
    DEFAULT_TOLERANCE,
)
from planner.displacement import Witness, gamma, parse_norm, witness
from planner.errors import PartError, PlanError
from planner.mesh import Mesh
from planner.spatial_certificate import certify_spatial
from planner.spatial_probes import (
    SpatialCandidates,
    SpatialProbe,
    spatial_candidates,
    spatial_gradients,
    spatial_motion_bound,
)

__all__ = ["SpatialStrategy", "plan_mesh", "SCHEMA_V2"]

SCHEMA_V2 = "probe-plan/2"


@dataclass
class SpatialStrategy:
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
    """

    part: Mesh
    sigma: float
    eps: float
    norm: str
    target: dict
    method: str
    seed: int | None
    n_candidates: int
    probes: list[SpatialProbe]
    gamma: float
    gamma_all: float
    lower_bound: int | None
    elapsed_s: float
    candidates: SpatialCandidates | None = field(default=None, repr=False)
    notes: list[str] = field(default_factory=list)
    skipped: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    certificate: Certificate | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.certificate is None:
            t0 = time.perf_counter()
            self.certificate = certify_spatial(self)
            self.timings["certificate"] = time.perf_counter() - t0

    dim = 3

    @property
    def gamma_certified(self) -> float:
        """The finite-sigma bound on the pose error (``inf`` when it does not close)."""
        return self.certificate.gamma_certified

    @property
    def certified(self) -> bool:
        """True when the finite-sigma certificate closed."""
        return self.certificate.certified

    @property
    def count(self) -> int:
        """Number of probes."""
        return len(self.probes)

    @property
    def gradients(self) -> np.ndarray:
        """The chosen probes' weighted gradients, shape (count, 6)."""
        return np.array([p.gradient for p in self.probes]).reshape(-1, 6)

    @property
    def strip_half_width(self) -> float:
        """Largest motion of any part point over the sigma-ball (the tube's radius)."""
        return spatial_motion_bound(self.sigma, self.norm)

    def witness(self) -> Witness:
        """The adversarial vertex of S: ``(x, y, z, R rx, R ry, R rz)`` and readings."""
        return witness(self.gradients, self.eps, self.part.radius, self.norm)

    def nominal_readings(self) -> np.ndarray:
        """Each probe's reading at the nominal pose."""
        return np.array([p.nominal_reading for p in self.probes])

    # -- JSON ------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The ``probe-plan/2`` object."""
        return {
            "schema": SCHEMA_V2,
            "dim": 3,
            "part": self.part.to_dict(),
            "sigma": self.sigma,
            "eps": self.eps,
            "norm": self.norm,
            "target": dict(self.target),
            "method": self.method,
            "seed": self.seed,
            "candidates": self.n_candidates,
            "probes": [p.to_dict() for p in self.probes],
            "gamma": _json_float(self.gamma),
            "gamma_all": _json_float(self.gamma_all),
            "gamma_certified": _json_float(self.gamma_certified),
            "certified": self.certified,
            "certificate_note": self.certificate.note,
            "lower_bound": self.lower_bound,
            "skipped": {str(k): v for k, v in self.skipped.items()},
            "timings": dict(self.timings),
            "elapsed_s": self.elapsed_s,
            "notes": list(self.notes),
        }

    def to_json(self, indent: int | None = 1) -> str:
        """Serialize as ``probe-plan/2`` JSON text."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def save(self, path: str | Path) -> None:
        """Write ``to_json()`` to a file."""
        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")

    @classmethod
    def from_json(cls, data: str | dict) -> SpatialStrategy:
        """Rebuild a strategy from ``probe-plan/2`` JSON text or its parsed object.

        Raises
        ------
        PlanError
            Not a ``probe-plan/2`` document with ``"dim": 3``, fields missing, or a
            probe that does not meet its stored face.
        """
        if isinstance(data, str):
            try:
                data = json.loads(data)
            except json.JSONDecodeError as exc:
                raise PlanError(f"plan: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        if not isinstance(data, dict) or data.get("schema") != SCHEMA_V2 or data.get("dim") != 3:
            raise PlanError(f"plan: expected schema {SCHEMA_V2!r} with dim 3")
        try:
            pd = data["part"]
            slivers = "keep"  # a stored mesh was checked when planned; slivers stay
            mesh = Mesh(
                pd["vertices"],
                pd["faces"],
                name=pd.get("name", "part"),
                units=pd.get("units", "mm"),
                source=pd.get("source", "plan"),
                slivers=slivers,
            )
            if not isinstance(data["probes"], list) or not data["probes"]:
                raise PlanError("probes must be a non-empty list")
            probes = [_checked_probe(mesh, i, p) for i, p in enumerate(data["probes"])]
            sigma = _positive("sigma", data["sigma"])
            eps = _positive("eps", data["eps"])
            norm = parse_norm(data["norm"])
            fields = {
                "target": dict(data["target"]),
                "method": str(data["method"]),
                "seed": data.get("seed"),
                "n_candidates": int(data["candidates"]),
                "lower_bound": data.get("lower_bound"),
                "elapsed_s": float(data["elapsed_s"]),
                "notes": [str(n) for n in data.get("notes", [])],
                "skipped": {int(k): str(v) for k, v in dict(data.get("skipped", {})).items()},
                "timings": {str(k): float(v) for k, v in dict(data.get("timings", {})).items()},
            }
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, PartError | PlanError):
                raise PlanError(f"plan: {exc}") from None
            raise PlanError(f"plan: missing or malformed field ({exc})") from None
        G = np.array([p.gradient for p in probes])
        g_all = data.get("gamma_all")
        return cls(
            part=mesh,
            sigma=sigma,
            eps=eps,
            norm=norm,
            probes=probes,
            gamma=gamma(G, eps, norm),
            gamma_all=float(g_all) if g_all is not None else math.inf,
            **fields,
        )

    @classmethod
    def load(cls, path: str | Path) -> SpatialStrategy:
        """Read a ``probe-plan/2`` file."""
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise PlanError(f"{path}: cannot read plan ({exc.strerror})") from None
        try:
            return cls.from_json(text)
        except PlanError as exc:
            raise PlanError(f"{path}: {exc}") from None

    def plot(self, path: str | Path | None = None):
        """A 3-D picture of the part, its beams and contacts (PNG when ``path`` is given)."""
        from planner.spatial_plot import plot_spatial_strategy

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
    return SpatialProbe(start, direction, int(facet), int(face), contact, n.copy(), g)


def _json_float(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def _positive(name: str, value) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise PlanError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise PlanError(f"{name} must be positive, got {value:g}")
    return value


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

    Raises
    ------
    PlanError
        Bad parameters, candidates that cannot constrain 6 DOF, or an unreachable target.
    """
    t0 = time.perf_counter()
    sigma, eps = _positive("sigma", sigma), _positive("eps", eps)
    time_limit = _positive("time_limit", time_limit)
    norm = parse_norm(norm)
    chosen = [t for t in (tolerance, target_gamma, max_probes) if t is not None]
    if len(chosen) > 1:
        raise PlanError("give at most one of tolerance, target_gamma and max_probes")
    if not chosen:
        tolerance = DEFAULT_TOLERANCE
    if tolerance is not None:
        tolerance = float(tolerance)
        if not (math.isfinite(tolerance) and tolerance >= 0):
            raise PlanError(f"tolerance must be >= 0, got {tolerance:g}")
    if target_gamma is not None:
        target_gamma = _positive("target_gamma", target_gamma)
    if max_probes is not None:
        if isinstance(max_probes, bool) or int(max_probes) != max_probes or max_probes < 1:
            raise PlanError(f"max_probes must be a positive integer, got {max_probes}")
        max_probes = int(max_probes)
    try:
        cands = spatial_candidates(part, sigma, norm, directions=directions)
    except ValueError as exc:
        raise PlanError(str(exc)) from None
    t_cands = time.perf_counter()
    problem = CoverProblem(cands.gradients, eps, norm, groups=groups, costs=costs)
    g_all = problem.gamma_all
    t_hull = time.perf_counter()
    if max_probes is not None:
        result = best_with_k(problem, max_probes, method, seed, time_limit)
    else:
        target = target_gamma if target_gamma is not None else (1.0 + tolerance) * g_all
        result = solve(problem, target, method, seed, time_limit)
    t_cover = time.perf_counter()
    lower = result.lower_bound
    lower_count = None
    if lower is not None and problem.unit_costs and groups is None and max_probes is None:
        lower_count = int(lower)
    out = SpatialStrategy(
        part=part,
        sigma=sigma,
        eps=eps,
        norm=norm,
        target={"tolerance": tolerance, "target_gamma": target_gamma, "max_probes": max_probes},
        method=result.method,
        seed=seed,
        n_candidates=len(cands),
        probes=cands.probes(result.probes),
        gamma=gamma(cands.gradients[result.probes], eps, norm),
        gamma_all=g_all,
        lower_bound=lower_count,
        elapsed_s=0.0,
        candidates=cands,
        notes=[*part.notes, *result.notes, cands.skipped_summary()],
        skipped=dict(cands.skipped),
        timings={
            "candidates": t_cands - t0,
            "hull": t_hull - t_cands,
            "cover": t_cover - t_hull,
        },
    )
    out.elapsed_s = time.perf_counter() - t0
    out.notes.append(out.certificate.note)
    return out
