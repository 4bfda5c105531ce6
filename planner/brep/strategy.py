"""Plan 6-DOF probing strategies for STEP solids: the spatial pipeline on exact faces.

:func:`plan_brep` is :func:`planner.spatial.strategy.plan_spatial` with the candidates of
:mod:`planner.brep.candidates` and the plan class :class:`BrepStrategy`, which certifies
cylinder probes with :func:`planner.brep.drift.cylinder_drift`, reads its probes through
:class:`planner.brep.reading_model.BrepReadingModel`, and writes ``probe-plan/2`` (dim 3)
with ``part.surfaces`` (one record per face), ``part.triangle_surface``, ``part.volume``,
``part.centroid`` (Open CASCADE's) and each probe's ``surface``.

A spin the surfaces leave unobservable is refused (naming its axis and the ``--dofs`` to
plan instead); a spin that only some faces observe (a shaft's flat) is said in a note.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.brep.candidates import BrepProbe, brep_candidates
from planner.brep.drift import cylinder_drift
from planner.brep.part import BrepPart
from planner.brep.reading_model import BrepReadingModel
from planner.certificate.bound import Drift
from planner.certificate.spatial import spatial_drift
from planner.defaults import (
    DEFAULT_EPS,
    DEFAULT_METHOD,
    DEFAULT_NORM,
    DEFAULT_SIGMA,
    DEFAULT_TIME_LIMIT,
)
from planner.errors import PlanError
from planner.plans.schema import common_fields, finish_gamma, malformed_fields, parse_plan_text
from planner.spatial.dofs import parse_spatial_dofs
from planner.spatial.probes import spatial_gradients
from planner.spatial.strategy import SCHEMA_V2, SpatialStrategy, plan_spatial

__all__ = ["BrepStrategy", "plan_brep", "spin_notes", "TESSELLATION_GAP", "FEW_FACES"]

#: The simulation's tessellation must read within this fraction of eps of the exact model.
TESSELLATION_GAP = 1.0 / 20.0


@dataclass
class BrepStrategy(SpatialStrategy):
    """A spatial plan on a STEP solid's exact faces (fields as :class:`SpatialStrategy`).

    Examples
    --------
    >>> BrepStrategy.__mro__[1].__name__, BrepStrategy.dim
    ('SpatialStrategy', 3)
    """

    def probe_drift(self, sigma: float) -> Drift:
        """The certificate's drift rows: the facet bound on planes, the cylinder bound
        (:mod:`planner.brep.drift`) on cylinders."""
        P, S = self.probes, self.part.surfaces
        starts, dirs, contacts, normals = (
            np.array([getattr(q, f) for q in P])
            for f in ("start", "direction", "contact", "normal")
        )
        surf = np.array([q.surface for q in P], np.int64)
        cyl = S.is_cylinder[surf]
        comps = np.zeros((len(P), 6))
        total = np.zeros(len(P))
        if (~cyl).any():
            d = spatial_drift(self.part, starts[~cyl], dirs[~cyl], contacts[~cyl],
                              normals[~cyl], sigma, self.norm)  # fmt: skip
            comps[~cyl], total[~cyl] = d.components, d.norm
        if cyl.any():
            k = surf[cyl]
            c, t = cylinder_drift(self.part.centroid, self.part.radius, contacts[cyl], dirs[cyl],
                                  normals[cyl], S.radius[k], sigma, self.norm, axes=S.vector[k],
                                  origins=S.point[k])  # fmt: skip
            comps[cyl], total[cyl] = c, t
        return Drift(comps, total)

    def summary_extras(self, acc, noise) -> dict:
        """A validation's keys for a STEP solid: how far the simulation's tessellation read
        from the exact model (measured over the trials) against eps / 20."""
        gap = acc.stats()["max_model_gap"]
        limit = self.eps * TESSELLATION_GAP
        if gap is None:
            note = "no reading to compare with the exact model"
        else:
            within = "within" if gap <= limit else "NOT within"
            note = (
                f"pybullet's tessellation ({self.part.n_faces} triangles) read {within} "
                f"{gap:.3g} {self.part.units} of the exact model (eps/20 = {limit:.3g})"
            )
        return {"tessellation_gap": gap, "tessellation_gap_limit": limit,
                "tessellation_note": note}  # fmt: skip

    def exact_model(self) -> BrepReadingModel:
        """The exact readings of the plan's probes (ray-plane, ray-cylinder)."""
        P = self.probes
        return BrepReadingModel(self.part, [p.start for p in P], [p.direction for p in P],
                                sigma=self.sigma, norm=self.norm)  # fmt: skip

    @classmethod
    def from_json(cls, data) -> BrepStrategy:
        """Rebuild a plan from ``probe-plan/2`` JSON whose part has ``surfaces``.

        Each probe's contact is re-derived exactly from its start, direction and face and
        must match the stored one.
        """
        data = parse_plan_text(data)
        if data.get("schema") != SCHEMA_V2 or data.get("dim") != 3:
            raise PlanError(f"plan: expected schema {SCHEMA_V2!r} with dim 3")
        with malformed_fields():
            part = BrepPart.from_dict(data["part"])
            if not isinstance(data["probes"], list) or not data["probes"]:
                raise PlanError("probes must be a non-empty list")
            probes = [_checked_probe(part, i, p) for i, p in enumerate(data["probes"])]
            fields = common_fields(data, parse_spatial_dofs)
            fields["skipped"] = {int(k): str(v) for k, v in dict(data.get("skipped", {})).items()}
            fields["timings"] = {str(k): float(v) for k, v in dict(data.get("timings", {})).items()}
        return cls(part=part, probes=probes, gamma=finish_gamma(probes, fields), **fields)


def _checked_probe(part: BrepPart, i: int, data: dict) -> BrepProbe:
    if not isinstance(data, dict):
        raise PlanError(f"probe {i} must be an object")
    vec = {}
    for key in ("start", "direction", "contact"):
        v = data.get(key)
        ok = isinstance(v, list) and len(v) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in v)  # fmt: skip
        if not ok or not np.isfinite(np.asarray(v, float)).all():
            raise PlanError(f"probe {i}'s {key} must be 3 finite numbers, got {v!r:.60}")
        vec[key] = np.asarray(v, float)
    d = vec["direction"]
    if not np.linalg.norm(d) > 1e-12:
        raise PlanError(f"probe {i}'s direction is the zero vector")
    d = d / np.linalg.norm(d)
    S = part.surfaces
    k = data.get("surface")
    for name, value, limit in (("surface", k, len(S)), ("face", data.get("face"), part.n_faces),
                               ("facet", data.get("facet"), len(part.facets))):  # fmt: skip
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < limit:
            raise PlanError(f"probe {i}'s {name} must be an index below {limit}, got {value!r}")
    if not (S.is_plane[k] or S.is_cylinder[k]):
        raise PlanError(f"probe {i}: face {k} is a {S.kind[k]}, not a plane or cylinder")
    near = float(np.linalg.norm(vec["contact"] - vec["start"]))
    t = S.ray_parameters(vec["start"][None], d[None], np.array([k]), np.array([near]))[0]
    tol = 1e-6 * part.radius
    if not np.isfinite(t) or np.linalg.norm(vec["start"] + t * d - vec["contact"]) > tol:
        raise PlanError(f"probe {i} does not meet face {k} at its stored contact")
    contact = vec["start"] + t * d
    n = S.normals_at(contact[None], np.array([k]))[0]
    if not float(n @ d) < -1e-9:
        raise PlanError(f"probe {i} does not travel into face {k}")
    g = spatial_gradients(part.centroid, part.radius, contact[None], d[None], n[None])[0]
    return BrepProbe(vec["start"], d, int(data["facet"]), int(data["face"]), contact, n, g,
                     surface=int(k))  # fmt: skip


#: A spin seen by at most this many faces of all the candidates is said to be seen only
#: through them (a shaft's flat); more faces observe it as any prismatic part's do.
FEW_FACES = 2


def spin_notes(s: BrepStrategy, candidates=None) -> list[str]:
    """What observes the spin about each cylinder axis, when only a few faces do.

    For each distinct cylinder axis, the twist about it (a rotation about the axis line,
    in weighted pose coordinates) is read by the probes whose gradient has a component
    along it. When no cylinder and at most :data:`FEW_FACES` faces among ``candidates``
    (default the plan's probes) see it, the note names them and the plan's probes that
    read it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from planner.brep.samples import write_sample
    >>> part = BrepPart.from_file(write_sample(pathlib.Path(tempfile.mkdtemp()) / "b.step"))
    >>> s = plan_brep(part, method="greedy")
    >>> spin_notes(s, s.candidates)  # the four sides see the spin about the hole's axis
    []
    """
    part, S = s.part, s.part.surfaces
    G = np.array([p.gradient for p in s.probes])
    surf = np.array([p.surface for p in s.probes])
    if candidates is None:
        Gc, surf_c = G, surf
    else:
        Gc, surf_c = candidates.gradients, candidates.surface
    out, seen = [], []
    for k in np.flatnonzero(S.is_cylinder):
        a, o = S.vector[k], S.point[k]
        tol = 1e-9 * part.radius
        if any(abs(abs(a @ b) - 1) < 1e-9 and np.linalg.norm(np.cross(o - q, a)) < tol
               for b, q in seen):  # fmt: skip
            continue
        seen.append((a, o))
        c = part.centroid
        # A turn about the axis line through o: translation a x (c - o), rotation a.
        w = np.concatenate([np.cross(a, c - o), part.radius * a])
        w /= np.linalg.norm(w)
        seen_by = np.abs(Gc @ w) > 1e-9 * np.abs(Gc).max()
        faces = sorted({int(f) for f in surf_c[seen_by]})
        if not faces or len(faces) > FEW_FACES or any(S.is_cylinder[f] for f in faces):
            continue
        read = np.abs(G @ w) > 1e-9 * np.abs(G).max()
        axis = ", ".join(f"{x:.4g}" for x in (a + 0.0))
        point = ", ".join(f"{x:.4g}" for x in (o + ((c - o) @ a) * a + 0.0))
        flats = [f for f in faces if abs(S.vector[f] @ a) < 1e-9]
        what = "the flat" if flats == faces and len(faces) == 1 else "the planes"
        out.append(
            f"the spin about the axis ({axis}) through ({point}) is seen only through {what} "
            f"(face{'s' if len(faces) > 1 else ''} {', '.join(map(str, faces))}, "
            f"{int(read.sum())} of {s.count} probes)"
        )
    return out


def plan_brep(
    part: BrepPart,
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
) -> BrepStrategy:
    """Plan a STEP solid (parameters as :func:`planner.spatial.strategy.plan_mesh`).

    Raises
    ------
    PlanError
        As :func:`plan_mesh`; an axisymmetric solid names the axis of the spin no probe
        observes and the ``--dofs`` to plan instead.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from planner.brep.samples import write_sample
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> s = plan_brep(BrepPart.from_file(write_sample(d / "b.step")), method="greedy")
    >>> s.certified, s.count >= 6, sorted(s.to_dict()["part"])[-4:]
    (True, True, ['triangle_surface', 'units', 'vertices', 'volume'])
    >>> plan_brep(BrepPart.from_file(write_sample(d / "p.step", "pin")))
    Traceback (most recent call last):
    ...
    planner.errors.UnobservableError: rotation about the axis (0, 0, 1) through the centroid \
is not observable by any probe; plan the other coordinates with dofs='x,y,z,rx,ry'
    """
    out = plan_spatial(
        part, sigma, eps, norm, tolerance, target_gamma, max_probes, method, directions,
        groups, costs, seed, time_limit, dofs, candidates=brep_candidates, plan_type=BrepStrategy,
    )  # fmt: skip
    kinds = part.surfaces.kind[[p.surface for p in out.probes]]
    n_cyl = int((kinds == "cylinder").sum())
    out.notes.insert(
        0,
        f"STEP solid: {part.kinds_summary()}; {out.count - n_cyl} probes on planes, {n_cyl} on "
        f"cylinders, read exactly (tessellated within {part.deflection:.2g} {part.units} "
        "for validity and the simulation)",
    )
    out.notes.extend(spin_notes(out, out.candidates))
    return out
