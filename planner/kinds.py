"""The kinds of part the planner knows, and what differs between them, said once.

A :class:`Kind` carries what differs between planar parts (polygons with arcs), meshes
and conveyor layouts of a planar part: its pose space (coordinates, rotations), its
plan class and the plan files it reads. Code that works on any plan asks the plan's
kind (:func:`kind_of`, :func:`plan_kind`) instead of testing dimensions or types.

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025, method="exact")
>>> kind_of(s).name, kind_of(s).pose.coordinates
('planar', ('x', 'y', 'theta'))
>>> [k.name for k in KINDS], [k.name for k in ALL_KINDS][-1]
(['planar', 'spatial', 'conveyor'], 'global')
>>> type(load_plan(s.to_json())).__name__
'Strategy'
>>> len(PLANAR.candidates(Part.builtin("rectangle"), 0.5)), len(CONVEYOR.candidates(
...     Part.builtin("rectangle"), 0.3, direction_deg=30.0))
(8, 368)
>>> import numpy as np
>>> layout = CONVEYOR.planner(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
>>> CONVEYOR.reading_model(layout).readings(np.zeros(3)).round(3).tolist()
[12.359, 30.163, 3.341, 3.11]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from planner.brep.candidates import brep_candidates
from planner.brep.part import BrepPart
from planner.brep.strategy import BrepStrategy, plan_brep
from planner.conveyor.layout import layout_candidates
from planner.conveyor.model import BeamModel
from planner.conveyor.plan import SCHEMA as CONVEYOR_SCHEMA
from planner.conveyor.plan import ConveyorPlan, plan_conveyor
from planner.core.pose import PLANAR_POSE, SPATIAL_POSE, PoseSpace
from planner.errors import PlanError, PlanKindError
from planner.identify.beams import beam_candidates
from planner.identify.plan import SCHEMA as GLOBAL_SCHEMA
from planner.identify.plan import GlobalPlan, plan_global
from planner.planar.arc_model import reading_model_of
from planner.planar.part import Part
from planner.planar.probes import candidates
from planner.planar.strategy import Strategy, plan
from planner.plans.schema import parse_plan_text, read_plan_file
from planner.spatial.mesh import Mesh
from planner.spatial.probes import spatial_candidates
from planner.spatial.reading_model import MeshReadingModel
from planner.spatial.strategy import SpatialStrategy, plan_mesh

__all__ = [
    "Kind",
    "KINDS",
    "PLANAR",
    "SPATIAL",
    "CONVEYOR",
    "GLOBAL",
    "ALL_KINDS",
    "kind_of",
    "plan_kind",
    "load_plan",
]


@dataclass(frozen=True)
class Kind:
    """What one kind of part's plans are: pose space, classes and plan files.

    Parameters
    ----------
    name : str
        ``"planar"``, ``"spatial"`` or ``"conveyor"``.
    pose : PoseSpace
        The coordinates of the pose its plans bound.
    part_type : type
        The class of its parts (a conveyor's part is a planar :class:`Part`).
    plan_type : type
        The class of its plans.
    schemas : tuple of str
        The plan-file schemas it reads (the first is the one it writes).
    file_dim : int
        The ``"dim"`` its plan files carry (2 when a file has none: the first planar
        files had none).
    from_dict : callable
        ``dict -> plan``: read and check a parsed plan file.
    candidates : callable
        ``(part, sigma, norm, **options) -> CandidateSet``: the valid candidate probes
        (a conveyor's options name its belt: ``direction_deg``).
    planner : callable
        ``(part, **options) -> plan``: plan end to end.
    reading_model : callable
        ``plan -> model``: the exact readings of the plan's probes as a function of the
        pose (``model.readings(o)``, ``model.jacobian(o)``).

    Examples
    --------
    >>> SPATIAL.pose.dim, SPATIAL.schemas[0], SPATIAL.file_dim
    (6, 'probe-plan/2', 3)
    """

    name: str
    pose: PoseSpace
    part_type: type
    plan_type: type
    schemas: tuple[str, ...]
    file_dim: int
    from_dict: Callable[[dict], object]
    candidates: Callable
    planner: Callable
    reading_model: Callable

    def reads(self, data: dict) -> bool:
        """Whether a parsed plan file is one of this kind's.

        Examples
        --------
        >>> PLANAR.reads({"schema": "probe-plan/1"}), SPATIAL.reads({"schema": "probe-plan/1"})
        (True, False)
        """
        return data.get("schema") in self.schemas and data.get("dim", 2) == self.file_dim


def _spatial_from_dict(data: dict):
    # A STEP solid's plan is a spatial plan whose part has its faces (planner.brep).
    part = data.get("part") if isinstance(data, dict) else None
    if isinstance(part, dict) and "surfaces" in part:
        return BrepStrategy.from_json(data)
    return SpatialStrategy.from_json(data)


def _plan_spatial_part(part, **options):
    return (plan_brep if isinstance(part, BrepPart) else plan_mesh)(part, **options)


def _spatial_candidates(part, sigma, norm="2", **options):
    # A STEP solid's candidates are on its exact faces; a mesh's on its facets.
    return (brep_candidates if isinstance(part, BrepPart) else spatial_candidates)(
        part, sigma, norm, **options
    )


def _layout_candidates(part, sigma, norm="2", *, direction_deg, **options):
    return layout_candidates(part, direction_deg, sigma, norm, **options)


PLANAR = Kind(
    "planar",
    PLANAR_POSE,
    Part,
    Strategy,
    ("probe-plan/2", "probe-plan/1"),
    2,
    Strategy.from_json,
    candidates,
    plan,
    reading_model_of,
)
SPATIAL = Kind(
    "spatial",
    SPATIAL_POSE,
    Mesh,
    SpatialStrategy,
    ("probe-plan/2",),
    3,
    _spatial_from_dict,
    _spatial_candidates,
    _plan_spatial_part,
    MeshReadingModel.of,
)


def _beam_model(layout) -> BeamModel:
    # Each reading meets its edge's line, or its arc's circle (planner.conveyor.model).
    return BeamModel.of(layout)


CONVEYOR = Kind(
    "conveyor", PLANAR_POSE, Part, ConveyorPlan, (CONVEYOR_SCHEMA,), 2,
    ConveyorPlan.from_json, _layout_candidates, plan_conveyor, _beam_model,
)  # fmt: skip


def _global_candidates(part, sigma=None, norm="2", *, window, **options):
    # A global plan's candidates are world-fixed beams across the window.
    return beam_candidates(part, window, **options)


#: Planar parts under a prior (any rotation or +-DEG, a window of positions): beams fixed
#: in the world that identify the pose (planner.identify).
GLOBAL = Kind(
    "global", PLANAR_POSE, Part, GlobalPlan, (GLOBAL_SCHEMA,), 2,
    GlobalPlan.from_json, _global_candidates, plan_global, GlobalPlan.reading_model,
)  # fmt: skip
#: Every kind of part a command takes, in the order a part or plan is matched against them.
KINDS: tuple[Kind, ...] = (PLANAR, SPATIAL, CONVEYOR)
#: Every kind of plan: those, and plans with a prior (``probe-plan/3``).
ALL_KINDS: tuple[Kind, ...] = (*KINDS, GLOBAL)


def kind_of(obj) -> Kind:
    """The kind of a plan (by its class) or of a part (a planar part is planar).

    Examples
    --------
    >>> kind_of(Mesh.builtin("tetrahedron")).name
    'spatial'
    >>> kind_of(3.0)
    Traceback (most recent call last):
    ...
    TypeError: not a part or plan of a known kind: float
    """
    for kind in ALL_KINDS:
        if isinstance(obj, kind.plan_type):
            return kind
    for kind in KINDS:  # a planar part is planar, though conveyor layouts take one too
        if isinstance(obj, kind.part_type):
            return kind
    raise TypeError(f"not a part or plan of a known kind: {type(obj).__name__}")


def plan_kind(data: dict) -> Kind:
    """The kind of a parsed plan file, by its ``schema`` and ``dim``.

    Raises
    ------
    PlanError
        The schema or dim of no kind.

    Examples
    --------
    >>> plan_kind({"schema": "probe-plan-conveyor/1"}).name
    'conveyor'
    >>> plan_kind({"schema": "probe-plan/2", "dim": 4})
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: plan: dim must be 2 (planar) or 3 (spatial), got 4
    """
    for kind in ALL_KINDS:
        if kind.reads(data):
            return kind
    dim = data.get("dim", 2)
    if data.get("schema") in {s for k in ALL_KINDS for s in k.schemas}:
        known = " or ".join(
            f"{k.file_dim} ({k.name})" for k in ALL_KINDS if data.get("schema") in k.schemas
        )
        raise PlanError(f"plan: dim must be {known}, got {dim!r}")
    known = ", ".join(sorted({s for k in ALL_KINDS for s in k.schemas}))
    raise PlanError(f"plan: expected schema {known}, got {data.get('schema')!r:.60}")


def load_plan(source: str | Path | dict, kinds: Sequence[Kind] | None = None):
    """Read a plan of any kind: a file path, JSON text or a parsed dict.

    Parameters
    ----------
    source : str, Path or dict
        A path to a plan file, the JSON text itself (anything starting with ``{``), or
        the parsed object.
    kinds : sequence of Kind, optional
        The kinds the caller takes (default :data:`ALL_KINDS`); a plan of another
        raises :class:`PlanKindError`.

    Raises
    ------
    PlanError
        One line: the file cannot be read, is not a plan, or does not check (naming
        the file when ``source`` is a path).

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025, method="exact")
    >>> load_plan(s.to_dict()).count
    4
    >>> load_plan(s.to_dict(), kinds=[SPATIAL])
    Traceback (most recent call last):
    ...
    planner.errors.PlanKindError: plan: a planar plan (schema probe-plan/2), not spatial
    """
    kinds = ALL_KINDS if kinds is None else kinds
    where = None
    if isinstance(source, Path) or (
        isinstance(source, str) and not source.lstrip().startswith("{")
    ):
        where = str(source)
        source = read_plan_file(source)
    try:
        data = parse_plan_text(source)
        kind = plan_kind(data)
        if kind not in kinds:
            details = {
                k: v for k, v in (data.get("conveyor") or {}).items() if k == "direction_deg"
            }
            raise PlanKindError(kind.name, data["schema"], tuple(k.name for k in kinds), details)
        return kind.from_dict(data)
    except PlanError as exc:
        if where is None:
            raise
        if isinstance(exc, PlanKindError):  # keep its fields for the caller's advice
            exc.args = (f"{where}: {exc}",)
            raise
        raise PlanError(f"{where}: {exc}") from None
