"""Checks of plans and the independent oracles they use, as ``shapely.testing`` ships.

:func:`check_plan` accepts a plan of any kind (planar, arc, mesh or conveyor; an
object or a dict read from a plan file) and raises ``AssertionError`` naming the
property that fails and the probe; the ``check_*`` functions are its parts, one
property each (:mod:`planner.testing.checks`). The oracles
(:mod:`planner.testing.oracles`) cast rays exactly and compute Gamma from the dual,
independently of the planner's own code; tests use them directly.

Examples
--------
>>> from planner import Part, plan
>>> from planner.testing import check_plan
>>> check_plan(plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025))
"""

from planner.testing.checks import (
    check_contacts_and_gradients,
    check_drift_bound,
    check_gamma_primal_dual,
    check_json_round_trip,
    check_plan,
    check_probes_valid,
    check_stored_claims,
)
from planner.testing.oracles import (
    ball_extremes,
    beam_crossings,
    displaced_vertices,
    dual_gamma,
    feature_hits,
    first_hit_on_polygon,
    first_hits,
    gamma_oracle,
    sample_ball,
    worst_pair,
)
from planner.testing.plans import PlanView, load_any, plan_view

__all__ = [
    "check_plan",
    "check_probes_valid",
    "check_stored_claims",
    "check_contacts_and_gradients",
    "check_gamma_primal_dual",
    "check_json_round_trip",
    "check_drift_bound",
    "ball_extremes",
    "beam_crossings",
    "displaced_vertices",
    "dual_gamma",
    "feature_hits",
    "first_hit_on_polygon",
    "first_hits",
    "gamma_oracle",
    "sample_ball",
    "worst_pair",
    "PlanView",
    "plan_view",
    "load_any",
]
