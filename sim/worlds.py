"""What pybullet builds for each kind of part, in one registry keyed by the plan's kind.

A :class:`World` is what the simulation needs of one kind (:class:`planner.kinds.Kind`):
the pybullet scene of its part, its beams and exact reading model, the settler that
drops a part onto the table (``pose="settle"``), what the summary says of the mesh, the
bound of a subset of its probes, the beam modes it runs, and, for a world with a trial
function of its own (a conveyor's), that function. :func:`world_for` looks it up by the
plan's kind, so the trial runner, the campaign and the workers ask the world instead of
testing dimensions:

- planar parts: :class:`sim.physics.scene.Scene`, :class:`sim.physics.beams.Beams`,
  :class:`sim.physics.settle.Settler`;
- meshes: :class:`sim.physics.mesh_scene.MeshScene`,
  :class:`sim.physics.spatial_beams.SpatialBeams`,
  :class:`sim.physics.spatial_settle.MeshSettler` (one ray per probe: swept mode only);
- conveyor layouts: a table-less :class:`sim.physics.scene.Scene` scanned by
  :class:`sim.physics.conveyor.ConveyorRunner` (:class:`sim.physics.conveyor.ConveyorWorld`).

The mesh modules import pybullet's and trimesh's weight at their top, so they are
imported when a mesh world builds something, not with this module.

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
>>> w = world_for(s)
>>> w.kind.name, w.modes, w.runner is None
('planar', ('swept', 'binary'), True)
>>> sorted(k.name for k in WORLDS)
['conveyor', 'planar', 'spatial']
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.certificate.bound import certified_for_subsets, subset_gamma
from planner.kinds import CONVEYOR, PLANAR, SPATIAL, Kind, kind_of
from sim.defaults import thickness
from sim.errors import SimError
from sim.physics.beams import MODES, Beams
from sim.physics.conveyor import ConveyorWorld
from sim.physics.scene import Scene, prism_note
from sim.physics.settle import Settler
from sim.physics.spatial_beams import SpatialBeams

__all__ = ["World", "WORLDS", "world_for"]


@dataclass(frozen=True)
class World:
    """What the simulation builds for one kind of part.

    Parameters
    ----------
    kind : Kind
    scene : callable
        ``part -> scene``: the pybullet scene of the part (close it).
    beams : callable or None
        ``plan -> beams``: the plan's probes as rays in that scene (None: the world's
        own trial function casts them).
    settler : callable or None
        ``(part, scene or None) -> settler``: drops the part and settles it (None: the
        world draws no settled poses).
    note : callable
        ``part -> str``: what mesh the scene holds (``summary.json``'s ``mesh_note``),
        without building it.
    subset_bound : callable or None
        ``(plan, sets) -> bounds``: the finite-sigma certificate of each set of probes
        read (:func:`sim.campaigns.trial.held_to` of a certified plan).
    modes : tuple of str
        The beam modes it runs.
    mode_advice : str
        What a refused mode is told (``{mode}`` is the mode).
    runner : callable or None
        ``(plan, noise, mode, estimator, pose) -> runner``: a trial function of its
        own; None for the probe worlds, whose trials :class:`sim.campaigns.trial.TrialRunner`
        runs.

    Examples
    --------
    >>> WORLDS[SPATIAL].modes
    ('swept',)
    >>> WORLDS[SPATIAL].check_mode("binary")
    Traceback (most recent call last):
    ...
    sim.errors.SimError: mode 'binary' is for planar parts; a spatial probe is one ray: use swept
    """

    kind: Kind
    scene: Callable
    beams: Callable | None
    settler: Callable | None
    note: Callable[[object], str]
    subset_bound: Callable | None
    modes: tuple[str, ...]
    mode_advice: str = "mode must be one of {modes}, got {mode!r}"
    runner: Callable | None = None

    @property
    def model(self) -> Callable:
        """``plan -> reading model``: the exact numpy readings, the planner's own
        (:attr:`planner.kinds.Kind.reading_model`)."""
        return self.kind.reading_model

    def check_mode(self, mode: str) -> None:
        """Refuse a beam mode this world does not run, in one line."""
        if mode not in self.modes:
            raise SimError(self.mode_advice.format(mode=mode, modes=", ".join(self.modes)))


def _planar_settler(part, scene) -> Settler:
    # The settling world's part is as thick as the scene's (a numpy engine has none).
    h = scene.thickness if scene is not None else thickness(part.radius)
    return Settler(part, h)


def _mesh_scene(mesh):
    from sim.physics.mesh_scene import MeshScene

    return MeshScene(mesh)


def _mesh_settler(mesh, scene):
    from sim.physics.spatial_settle import MeshSettler

    return MeshSettler(mesh)


def _mesh_note(mesh) -> str:
    from sim.physics.mesh_scene import scene_mesh

    return scene_mesh(mesh)[2]


def _mesh_subset_bound(s, sets: np.ndarray) -> np.ndarray:
    """:func:`planner.certificate.bound.certified_for_subsets` for a spatial plan.

    The same proof, on the plan's gradients of the planned coordinates, the drift of
    the probes read and, for held unobservable coordinates, their slack.
    """
    sets = np.asarray(sets, bool).reshape(-1, s.count)
    G = s.dof_gradients
    d = G.shape[1]  # fewer readings than planned coordinates bound nothing
    drift, slack = s.certificate.drift, s.certificate.held_slack
    out = np.empty(len(sets))
    for j, mask in enumerate(sets):
        if mask.all():
            out[j] = s.gamma_certified
        elif mask.sum() < d:
            out[j] = np.inf
        else:
            out[j] = subset_gamma(G, drift, slack, mask, s.eps, s.sigma, s.norm)
    return out


def _belt_scene(part) -> Scene:
    # The part rides the belt: no table under it for the vertical beams to hit.
    return Scene(part, table=False)


def _conveyor_runner(plan, noise, mode, estimator, pose):
    # The layout's own trial function; its mode and pose are the only ones it runs.
    return ConveyorWorld(plan).runner(noise, estimator)


#: The world of each kind.
WORLDS: dict[Kind, World] = {
    PLANAR: World(
        PLANAR, Scene, Beams.of, _planar_settler, prism_note,
        certified_for_subsets, MODES,
    ),
    SPATIAL: World(
        SPATIAL, _mesh_scene, SpatialBeams.of, _mesh_settler, _mesh_note,
        _mesh_subset_bound, ("swept",),
        "mode {mode!r} is for planar parts; a spatial probe is one ray: use swept",
    ),
    CONVEYOR: World(
        CONVEYOR, _belt_scene, None, None, prism_note, None, ConveyorWorld.modes,
        runner=_conveyor_runner,
    ),
}  # fmt: skip


def world_for(plan) -> World:
    """The world of a plan's kind (a plan, a part, or a campaign world with a ``kind``).

    Raises
    ------
    SimError
        An object of no kind the simulation knows.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> world_for(Mesh.builtin("tetrahedron")).kind.name
    'spatial'
    >>> world_for(3.0)
    Traceback (most recent call last):
    ...
    sim.errors.SimError: not a part or plan of a known kind: float
    """
    kind = getattr(plan, "kind", None)
    if not isinstance(kind, Kind):
        try:
            kind = kind_of(plan)
        except TypeError as exc:
            raise SimError(str(exc)) from None
    return WORLDS[kind]
