"""probe-testbed planner: near-optimal line-probing strategies for planar parts, meshes
and conveyor layouts.

Pure numpy / scipy / shapely math, after E. Paulos, *Fast Construction of Near Optimal
Probing Strategies* (Berkeley, 1999): parts, candidate probes, the displacement
polytope S and its quality Gamma(S), covers that select near-minimal probe sets, the
finite-sigma certificate, and pose estimation. Never imports pybullet or gymnasium (the
command line is ``probe_cli``). The names below are the public API, flat as shapely's;
the subpackages (``planner.core``, ``planner.cover``, ``planner.planar``, ...) hold the
rest by concept. The spatial names load trimesh on first use, not with ``planner``.

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025, method="bg")
>>> s.count, round(s.gamma, 4), s.POSE.coordinates
(4, 0.0756, ('x', 'y', 'theta'))
>>> from planner import Mesh, kind_of, plan_mesh
>>> m = plan_mesh(Mesh.builtin("l-bracket"), sigma=0.5, eps=0.025, method="bg")
>>> kind_of(m).name, m.POSE.dim
('spatial', 6)
"""

from planner.certificate.dispatch import certify, largest_closing_sigma
from planner.conveyor.plan import ConveyorPlan, plan_conveyor
from planner.core.pose import PLANAR_POSE, SPATIAL_POSE, PoseSpace
from planner.errors import (
    MissingUnitsError,
    PartError,
    PlanError,
    PlanKindError,
    UnobservableError,
)
from planner.estimation.locate import Located, locate
from planner.planar.part import Part, builtin_names
from planner.planar.probes import Candidates, Probe, candidates
from planner.planar.strategy import Strategy, plan
from planner.plans.base import Plan

__all__ = [
    "Part",
    "Mesh",
    "PartError",
    "PlanError",
    "PlanKindError",
    "MissingUnitsError",
    "UnobservableError",
    "Probe",
    "Candidates",
    "Plan",
    "Strategy",
    "SpatialStrategy",
    "ConveyorPlan",
    "PoseSpace",
    "PLANAR_POSE",
    "SPATIAL_POSE",
    "Kind",
    "KINDS",
    "builtin_names",
    "candidates",
    "plan",
    "plan_mesh",
    "plan_conveyor",
    "certify",
    "largest_closing_sigma",
    "kind_of",
    "load_plan",
    "locate",
    "Located",
]

# Names whose modules import trimesh (about half a second) load when first used, so
# planar work and ``probe --help`` do not pay for meshes.


def __getattr__(name: str):
    if name == "Mesh":
        from planner.spatial.mesh import Mesh

        return Mesh
    if name in ("SpatialStrategy", "plan_mesh"):
        import planner.spatial.strategy as spatial

        return getattr(spatial, name)
    if name in ("Kind", "KINDS", "kind_of", "load_plan"):
        import planner.kinds as kinds

        return getattr(kinds, name)
    raise AttributeError(f"module 'planner' has no attribute {name!r}")


def __dir__() -> list[str]:
    # The module's own attributes too (__file__, loaded subpackages), and the lazy names.
    return sorted(set(globals()) | set(__all__))
