"""Spatial episodes: a mesh part, its 6-DOF candidate probes, and how a spec names a mesh.

The spatial environments run the planar ones' code with this :data:`SPATIAL`
:class:`envs.episode.EpisodeKind`: parts are :class:`planner.spatial.mesh.Mesh` objects (the
built-ins of :mod:`planner.spatial.shapes`, ``mesh:NAME``, or mesh files), candidates come
from :func:`planner.spatial.probes.spatial_candidates`, and a pose displacement is
``(x, y, z, rx, ry, rz)`` (a rotation vector about the volume centroid, then a
translation), weighted ``w = (x, y, z, R r)``.

Examples
--------
>>> import numpy as np
>>> from envs.episode import draw_episode
>>> ep = draw_episode(np.random.default_rng(0), [resolve_mesh("tetrahedron")], 16, 0.3,
...                   0.025, 0.1, kind=SPATIAL)
>>> ep.n, ep.gradients.shape[1], ep.features.shape
(12, 6, (16, 14))
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.episode import EpisodeKind
from planner.brep.part import BrepPart
from planner.certificate.bound import certified_gamma
from planner.certificate.spatial import spatial_drift
from planner.core.pose import SPATIAL_POSE
from planner.errors import PartError
from planner.io.step import STEP_SUFFIXES
from planner.kinds import SPATIAL as SPATIAL_KIND
from planner.spatial.mesh import MESH_SUFFIXES, Mesh
from planner.spatial.probes import SpatialCandidates
from planner.spatial.shapes import names

__all__ = [
    "SPATIAL",
    "certified_gamma_of",
    "DEFAULT_SPATIAL_PARTS",
    "SPATIAL_FEATURES",
    "resolve_mesh",
    "sample_spatial_ball",
]

#: Built-in meshes drawn from by default.
DEFAULT_SPATIAL_PARTS = ("block-pocket", "l-bracket", "stepped-shaft", "tetrahedron")
#: Per-candidate features: gradient (6), contact relative to the centroid over R (3),
#: outward normal (3), selected, valid.
SPATIAL_FEATURES = 14


def resolve_mesh(spec) -> Mesh:
    """The mesh a spec names: a ``Mesh``, a built-in name (or ``mesh:NAME``), or a file.

    Files are read with ``slivers="keep"`` (zero-area faces that close a tessellated
    surface, as in pybullet_data's differential, are kept and never targeted) and in the
    units the file states, else millimetres; a mesh in other units is passed as a
    ``Mesh`` object (``Mesh.from_file(path, units="m").converted("mm")``), so that
    sigma and eps are in its units.

    Raises
    ------
    PartError
        A spec that names no built-in and no mesh file, in one line.

    Examples
    --------
    >>> resolve_mesh("mesh:l-bracket").name, resolve_mesh("tetrahedron").n_faces
    ('l-bracket', 4)
    >>> resolve_mesh("star")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    planner.errors.PartError: 'star' is not a mesh: give a built-in (block-pocket, ...), ...
    """
    if isinstance(spec, Mesh):
        return spec
    text = str(spec)
    name = text[len("mesh:") :] if text.startswith("mesh:") else text
    if name in names():
        return Mesh.builtin(name)
    if Path(text).suffix.lower() in MESH_SUFFIXES:
        return Mesh.from_file(text, slivers="keep")
    if Path(text).suffix.lower() in STEP_SUFFIXES:
        return BrepPart.from_file(text)  # its exact faces: planner.brep
    raise PartError(
        f"{text!r} is not a mesh: give a built-in ({', '.join(names())}), mesh:NAME or a "
        f"mesh file ({', '.join(MESH_SUFFIXES + STEP_SUFFIXES)})"
    )


def sample_spatial_ball(
    rng: np.random.Generator, n: int, sigma: float, radius: float
) -> np.ndarray:
    """Displacements ``(x, y, z, rx, ry, rz)`` uniform in the weighted 2-norm sigma-ball.

    Uniform in the 6-D ball of ``w = (x, y, z, R r)``: a Gaussian direction and a radius
    ``sigma U^(1/6)``; the rotation vector is ``w[3:] / R`` (radians).

    Examples
    --------
    >>> o = sample_spatial_ball(np.random.default_rng(0), 100, 0.5, 10.0)
    >>> w = o * [1, 1, 1, 10, 10, 10]
    >>> o.shape, bool((np.linalg.norm(w, axis=1) <= 0.5).all())
    ((100, 6), True)
    """
    w = rng.normal(size=(n, 6))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    w *= (sigma * rng.random(n) ** (1.0 / 6.0))[:, None]
    w[:, 3:] /= radius
    return w


def certified_gamma_of(episode, chosen, eps: float, sigma: float) -> float:
    """The finite-sigma certificate (2-norm) of an episode's chosen candidates.

    :func:`planner.certificate.spatial.spatial_drift` bounds how far each chosen probe's
    gradient moves over the 6-D sigma-ball, and :func:`planner.certificate.bound.certified_gamma`
    turns it into a bound on the pose error of any pose explaining the exact readings
    within eps (``inf`` where the proof does not close, or below six probes).

    Parameters
    ----------
    episode : Episode
        A spatial episode.
    chosen : sequence of int
        Action indices (into the episode's kept candidates).
    eps, sigma : float

    Examples
    --------
    >>> from envs.episode import draw_episode
    >>> ep = draw_episode(np.random.default_rng(0), [resolve_mesh("tetrahedron")], 12, 0.3,
    ...                   0.025, 0.1, kind=SPATIAL)
    >>> g_cert = certified_gamma_of(ep, range(12), 0.025, 0.3)
    >>> bool(ep.problem.gamma_all <= g_cert < 1.5 * ep.problem.gamma_all)
    True
    """
    idx = episode.index[np.asarray(list(chosen), int)]
    if len(idx) == 0:
        return float("inf")
    c = episode.cands
    drift = spatial_drift(
        episode.part, c.starts[idx], c.directions[idx], c.contacts[idx], c.normals[idx], sigma
    )
    return float(certified_gamma(c.gradients[idx], drift, eps, sigma, "2"))


def _geometry(mesh: Mesh, cands: SpatialCandidates, index: np.ndarray) -> np.ndarray:
    rel = (cands.contacts[index] - mesh.centroid) / mesh.radius
    return np.hstack([cands.gradients[index], rel, cands.normals[index]])


def _draw(spec, rng: np.random.Generator) -> Mesh:
    # Meshes are resolved when the env is built; nothing is drawn at random here.
    return spec


#: Meshes and their 6-DOF candidates (``planner.spatial.probes``).
SPATIAL = EpisodeKind(
    name="spatial",
    pose=SPATIAL_POSE,
    n_features=SPATIAL_FEATURES,
    default_parts=DEFAULT_SPATIAL_PARTS,
    resolve_spec=resolve_mesh,
    draw_part=_draw,
    # A STEP solid's candidates are on its exact faces (planner.kinds dispatches).
    candidates=SPATIAL_KIND.candidates,
    geometry=_geometry,
)
