"""Candidate probes on a STEP solid's planes and cylinders, valid on the trimmed faces.

Planes: the facet probes of :func:`planner.spatial.probes.spatial_candidates` on the
tessellation, kept where the facet is one plane face, with the exact normal and contact.
They are placed for a ball enlarged by the tessellation's deflection (every part point
moves by ``h + deflection`` at least as far as that ball says), so the proof obligations
on the tessellation (the tube inside the facet and clear of its edges, no other face in
the corridor) hold on the exact faces too.

Cylinders: beams along the inward normal (toward the axis of a boss, away from it inside
a hole from a start on the axis), at a grid of points of each cylinder face. Every part
point moves by at most h over the sigma-ball (the beam is fixed, the part moves), so a
probe is valid when no triangle of another face comes within ``h + deflection`` of its
corridor from the start to ``reach`` beyond the contact: then the beam meets only its own
face, inside its trimmed boundary and clear of its edges, and it does meet it when
``sin(theta) + h / rho < 1`` (:mod:`planner.brep.drift`).

Validity: docs/theory/brep.md#theory-brep-validity

Examples
--------
>>> BrepProbe.__dataclass_fields__["surface"].default
-1
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import PlanError
from planner.spatial.patches import faces_near
from planner.spatial.probes import (
    SpatialCandidates,
    SpatialProbe,
    max_rotation,
    spatial_candidates,
    spatial_gradients,
    spatial_motion_bound,
)

__all__ = ["BrepProbe", "BrepCandidates", "brep_candidates", "ANGLES", "AXIAL"]

#: Beams per cylinder face: this many angles around it ...
ANGLES = 24
#: ... at this many axial positions between its ends.
AXIAL = 5


@dataclass(frozen=True, eq=False)
class BrepProbe(SpatialProbe):
    """A spatial probe that names the B-rep face it reads (``surface``).

    Examples
    --------
    >>> import numpy as np
    >>> z = np.zeros(3)
    >>> BrepProbe(z, z, 0, 0, z, z, np.zeros(6), surface=4).to_dict()["surface"]
    4
    """

    surface: int = -1

    def to_dict(self) -> dict:
        out = super().to_dict()
        out["surface"] = int(self.surface)
        return out


@dataclass(frozen=True, eq=False, init=False)
class BrepCandidates(SpatialCandidates):
    """Spatial candidates with the face each reads (``surface``, shape (k,)).

    Examples
    --------
    >>> [f.name for f in BrepCandidates.__dataclass_fields__.values()][-1]
    'surface'
    """

    surface: np.ndarray = None

    def __getitem__(self, i: int) -> BrepProbe:
        p = super().__getitem__(i)
        return BrepProbe(*(getattr(p, f) for f in SpatialProbe.__dataclass_fields__),
                         surface=int(self.surface[i]))  # fmt: skip


def brep_candidates(part, sigma: float, norm: str = "2", directions=None) -> BrepCandidates:
    """Valid probes on the planes and cylinders of a :class:`~planner.brep.part.BrepPart`.

    Parameters
    ----------
    part : BrepPart
    sigma : float
    norm : {"1", "2", "inf"}
    directions : optional
        As for meshes; cylinders are probed along their normals only, so other
        directions leave them unprobed.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from planner.brep.part import BrepPart
    >>> from planner.brep.samples import write_sample
    >>> p = BrepPart.from_file(write_sample(pathlib.Path(tempfile.mkdtemp()) / "b.step"))
    >>> c = brep_candidates(p, 0.5)
    >>> hole = c.surface == 6
    >>> int(hole.sum()), len(c) > 100, float(np.abs(c.normals[hole][:, 2]).max())  # radial
    (120, True, 0.0)
    """
    S = part.surfaces
    delta = part.deflection
    theta = max_rotation(sigma, part.radius, norm)
    h = spatial_motion_bound(sigma, norm) + delta
    # Planes: facet probes for the ball enlarged by the deflection (module docstring).
    fc = spatial_candidates(
        part, sigma + delta, norm, directions=directions, patches=False, check_rank=False
    )
    surf_of_facet = _facet_surface(part)
    fs = surf_of_facet[fc.facets] if len(fc) else np.zeros(0, np.int64)
    keep = np.flatnonzero((fs >= 0) & S.is_plane[np.maximum(fs, 0)])
    starts, dirs = fc.starts[keep], fc.directions[keep]
    surf = fs[keep]
    normals = S.vector[surf]
    t = S.ray_parameters(starts, dirs, surf, np.zeros(len(keep)))
    contacts = starts + t[:, None] * dirs
    facets, faces = fc.facets[keep], fc.faces[keep]
    cyl = []
    if directions is None or (isinstance(directions, str) and directions.strip() in ("normal",)):
        cyl = [_cylinder_probes(part, k, h, theta) for k in np.flatnonzero(S.is_cylinder)]
    cyl = [c for c in cyl if len(c[0])]
    if cyl:
        starts = np.vstack([starts, *(c[0] for c in cyl)])
        dirs = np.vstack([dirs, *(c[1] for c in cyl)])
        contacts = np.vstack([contacts, *(c[2] for c in cyl)])
        normals = np.vstack([normals, *(c[3] for c in cyl)])
        faces = np.concatenate([faces, *(c[4] for c in cyl)])
        surf = np.concatenate([surf, *(np.full(len(c[0]), c[5]) for c in cyl)])
        facets = part.facets.face_facet[faces]
    grads = spatial_gradients(part.centroid, part.radius, contacts, dirs, normals)
    skipped = {int(k): v for k, v in fc.skipped.items() if surf_of_facet[int(k)] >= 0
               and S.is_plane[surf_of_facet[int(k)]]}  # fmt: skip
    out = BrepCandidates(
        part, float(sigma), norm, starts, dirs, facets.astype(np.int64),
        faces.astype(np.int64), contacts, normals, grads, skipped,
    )  # fmt: skip
    object.__setattr__(out, "surface", surf.astype(np.int64))
    return out


def _facet_surface(part) -> np.ndarray:
    """The face of each facet (-1 where its triangles lie on several faces)."""
    fac = part.facets
    out = np.full(len(fac), -1, np.int64)
    for k, members in enumerate(fac.members):
        s = np.unique(part.triangle_surface[members])
        if len(s) == 1:
            out[k] = s[0]
    return out


def _cylinder_probes(part, k: int, h: float, theta: float):
    """Valid radial probes on cylinder face k: starts, dirs, contacts, normals, faces, k."""
    S = part.surfaces
    rho = float(S.radius[k])
    empty = (np.zeros((0, 3)),) * 4 + (np.zeros(0, np.int64), k)
    if not math.sin(theta) + h / rho < 1.0:
        return empty
    origin, a = S.point[k], S.vector[k]
    x = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    own = np.flatnonzero(part.triangle_surface == k)
    along = (part.vertices[np.unique(part.faces[own])] - origin) @ a
    v0, v1 = float(along.min()) + 1.5 * h, float(along.max()) - 1.5 * h
    if not v1 > v0:
        return empty
    u = np.linspace(0.0, 2 * np.pi, ANGLES, endpoint=False) + np.pi / ANGLES
    v = np.linspace(v0, v1, AXIAL)
    uu, vv = np.meshgrid(u, v)
    uu, vv = uu.ravel(), vv.ravel()
    radial = np.cos(uu)[:, None] * x + np.sin(uu)[:, None] * y
    contacts = origin + rho * radial + vv[:, None] * a
    sign = S.sign[k]
    normals = sign * radial
    dirs = -normals
    # Start outside a boss at twice the reach, on the axis inside a hole.
    sag = rho * (1.0 - math.sqrt(1.0 - (h / rho) ** 2))
    reach = (h + sag) * (1.0 + 1e-6)
    t0 = 2.0 * reach + h if sign > 0 else rho
    if sign < 0 and not rho > 1.5 * h:
        return empty
    starts = contacts - t0 * dirs
    ends = contacts + reach * dirs
    # On the face: some triangle of it within twice the deflection of the contact.
    tol = 2.0 * part.deflection + 1e-9 * part.radius
    ci, tj = faces_near(part, contacts, contacts, tol,
                        select=lambda ci, tj: part.triangle_surface[tj] == k)  # fmt: skip
    on = np.zeros(len(contacts), bool)
    on[ci] = True
    face = np.full(len(contacts), -1, np.int64)
    face[ci[::-1]] = tj[::-1]
    # Valid: no triangle of another face within h (+ deflection) of the corridor.
    ci, _ = faces_near(part, starts, ends, h,
                       select=lambda ci, tj: part.triangle_surface[tj] != k)  # fmt: skip
    ok = on.copy()
    ok[ci] = False
    idx = np.flatnonzero(ok)
    return starts[idx], dirs[idx], contacts[idx], normals[idx], face[idx], k


def check_constrained(cands: BrepCandidates) -> None:
    """Raise PlanError when no probe at all is valid (nothing to plan with)."""
    if not len(cands):
        raise PlanError("no plane or cylinder of the solid holds a valid probe at this sigma")
