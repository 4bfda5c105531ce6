"""probe-testbed planner: near-optimal break-beam probing strategies for planar parts and meshes.

Pure numpy / scipy / shapely math, after E. Paulos, *Fast Construction of Near Optimal
Probing Strategies* (Berkeley, 1999): parts, candidate probes, the displacement
polytope S and its quality Gamma(S), covers that select near-minimal probe sets,
and pose estimation. Never imports pybullet or gymnasium (the command line is ``probe_cli``).

Examples
--------
>>> from planner import Part, plan
>>> strategy = plan(Part.builtin("triangle"), sigma=0.5, eps=0.025)
>>> strategy.count <= len(strategy.candidates)
True
"""

from planner.errors import PartError, PlanError
from planner.planar.part import Part, builtin_names
from planner.planar.probes import Candidates, Probe, candidates
from planner.planar.strategy import Strategy, plan

__all__ = [
    "Part",
    "PartError",
    "PlanError",
    "Probe",
    "Candidates",
    "Strategy",
    "builtin_names",
    "candidates",
    "plan",
]
