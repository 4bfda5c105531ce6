"""One view of a plan of any kind, for the checks: its part, raw probes and reading model.

A plan object (:class:`planner.planar.strategy.Strategy`,
:class:`planner.spatial.strategy.SpatialStrategy`,
:class:`planner.conveyor.plan.ConveyorPlan`) is read through its ``to_dict()``; a plan
dict (schemas ``probe-plan/1``, ``probe-plan/2``, ``probe-plan-conveyor/1``) is read as
stored, its part built from the file itself and its probes taken as written (not
re-derived, as the loaders do: the checks are what re-derives them).

Examples
--------
>>> from planner import Part, plan
>>> v = plan_view(plan(Part.builtin("rectangle"), 0.3, 0.025).to_dict())
>>> v.kind, v.dim, len(v.probes), v.dofs
('planar', 3, 4, (0, 1, 2))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.conveyor.io import conveyor_plan_from_json
from planner.core.pose import PoseSpace
from planner.kinds import KINDS
from planner.planar.features import feature_from_dict
from planner.planar.part import Part
from planner.planar.strategy import Strategy, parse_dofs
from planner.spatial.dofs import parse_spatial_dofs
from planner.spatial.mesh import Mesh
from planner.spatial.strategy import SpatialStrategy

__all__ = ["PlanView", "plan_view", "load_any"]


@dataclass
class PlanView:
    """What the checks need of a plan, whatever its kind.

    Attributes
    ----------
    kind : {"planar", "spatial", "conveyor"}
    data : dict
        The plan document (``to_dict()`` of an object).
    part : Part or Mesh
    probes : list of dict
        The stored probes, as written.
    sigma, eps : float
    norm : str
    dofs : tuple of int
        The planned pose coordinates.
    obj : object or None
        The plan object, when one was given (or built by :func:`load_any`).

    Examples
    --------
    >>> from planner.conveyor.plan import plan_conveyor
    >>> from planner.planar.part import Part
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> v = plan_view(p)
    >>> v.kind, v.rotations, v.beam_position(1), v.obj is p
    ('conveyor', (2,), 1, True)
    """

    kind: str
    data: dict
    part: object
    probes: list
    sigma: float
    eps: float
    norm: str
    dofs: tuple
    obj: object = None
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def pose(self) -> PoseSpace:
        """The pose space of the plan's kind."""
        return next(k.pose for k in KINDS if k.name == self.kind)

    @property
    def dim(self) -> int:
        """Pose dimension: 6 for meshes, 3 otherwise."""
        return self.pose.dim

    @property
    def rotations(self) -> tuple:
        """The rotation coordinates (weighted by R)."""
        return tuple(range(self.pose.dim))[self.pose.rotations]

    def vectors(self, key: str) -> np.ndarray:
        """Every probe's ``key`` (start, direction, contact, gradient) as rows."""
        return np.array([p[key] for p in self.probes], float)

    def unweighted(self, w: np.ndarray) -> np.ndarray:
        """Displacements with rotations in radians, from weighted ones."""
        o = np.array(w, float)
        o[..., list(self.rotations)] /= self.part.radius
        return o

    def beam_position(self, i: int) -> int:
        """Index of conveyor reading ``i`` among its beam's readings."""
        if "beam_position" not in self._cache:
            pos = {}
            for b in self.data.get("beams", []):
                for j, k in enumerate(b.get("readings", [])):
                    pos[int(k)] = j
            self._cache["beam_position"] = pos
        return self._cache["beam_position"].get(i, 0)

    @property
    def stored_gamma(self) -> float:
        """The plan's Gamma as stored (``inf`` for null)."""
        g = self.data.get("gamma")
        return math.inf if g is None else float(g)


def _kind_of(data: dict) -> str:
    if data.get("schema") == "probe-plan-conveyor/1":
        return "conveyor"
    return "spatial" if data.get("dim", 2) == 3 else "planar"


def _part_of(kind: str, data: dict):
    pd = data["part"]
    if kind == "spatial":
        return Mesh(
            pd["vertices"],
            pd["faces"],
            name=pd.get("name", "part"),
            units=pd.get("units", "mm"),
            source=pd.get("source", "plan"),
            slivers="keep",  # as the loader: a stored mesh keeps its slivers
        )
    # A conveyor layout stores its boundary too: its beams cross arcs on their circles.
    with_boundary = data.get("schema") in ("probe-plan/2", "probe-plan-conveyor/1")
    boundary = pd.get("boundary") if with_boundary else None
    return Part(
        pd["vertices"],
        name=pd.get("name", "part"),
        units=pd.get("units", "mm"),
        boundary=None if boundary is None else [feature_from_dict(f) for f in boundary],
    )


def _dofs_of(kind: str, data: dict) -> tuple:
    if kind == "conveyor":
        return (0, 1, 2)
    if kind == "spatial":
        return parse_spatial_dofs(data.get("dofs"))
    return parse_dofs(data.get("dofs"))


def plan_view(plan) -> PlanView:
    """The :class:`PlanView` of a plan object or plan dict (a view is returned as is).

    Raises
    ------
    AssertionError
        Not a plan, or a plan whose part or fields cannot be read.

    Examples
    --------
    >>> plan_view({"schema": "probe-plan/2"})
    Traceback (most recent call last):
    ...
    AssertionError: check_plan: not a readable plan (missing field 'part')
    """
    if isinstance(plan, PlanView):
        return plan
    obj = None
    if isinstance(plan, dict):
        data = plan
    elif hasattr(plan, "to_dict"):
        obj, data = plan, plan.to_dict()
    else:
        raise AssertionError(f"check_plan: {type(plan).__name__} is not a plan")
    kind = _kind_of(data)
    try:
        part = obj.part if obj is not None else _part_of(kind, data)
        probes = data["probes"]
        if not isinstance(probes, list) or not probes:
            raise ValueError("probes must be a non-empty list")
        view = PlanView(
            kind,
            data,
            part,
            probes,
            float(data["sigma"]),
            float(data["eps"]),
            str(data["norm"]),
            _dofs_of(kind, data),
            obj,
        )
    except KeyError as exc:
        raise AssertionError(f"check_plan: not a readable plan (missing field {exc})") from None
    except Exception as exc:  # a PartError, PlanError, TypeError of a malformed file
        raise AssertionError(f"check_plan: not a readable plan ({exc})") from None
    return view


def load_any(data: str | dict, kind: str):
    """The plan object of a plan document, by its kind's own loader.

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
    >>> type(load_any(s.to_json(), "planar")).__name__
    'Strategy'
    """
    if kind == "conveyor":
        return conveyor_plan_from_json(data)
    if kind == "spatial":
        return SpatialStrategy.from_json(data)
    return Strategy.from_json(data)
