"""The thesis's adversary: readings and a consistent estimate as far from the truth as allowed."""

from __future__ import annotations

import numpy as np
import pytest

from planner import Part, plan
from planner.errors import PlanError
from planner.estimation.adversary import adversary
from planner.estimation.chebyshev import ball_norms
from planner.estimation.estimate import estimate_many, weighted
from planner.planar.arc_model import reading_model_of
from planner.raycast import sample_ball

BUILTINS = ("triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12")


def in_ball(poses, sigma, radius, norm):
    return ball_norms(weighted(np.atleast_2d(poses), radius), norm) <= sigma


@pytest.mark.parametrize("name", BUILTINS)
def test_the_adversary_reaches_gamma_and_keeps_every_constraint(name):
    s = plan(Part.builtin(name))
    model = reading_model_of(s)
    rng = np.random.default_rng(2)
    # Random truths where the witness fits inside the ball on both sides, and the nominal.
    o = np.vstack([np.zeros(3), sample_ball(rng, 100, s.sigma - s.gamma, s.part.radius, s.norm)])
    r0 = model.readings(o)
    r, o_e = adversary(model, o, r0, s.eps, s.sigma, s.norm, s.witness().weighted)
    assert (np.abs(r - r0) <= s.eps).all()
    assert (np.abs(model.readings(o_e) - r) <= s.eps).all()
    assert in_ball(o_e, s.sigma, s.part.radius, s.norm).all()
    errors = ball_norms(weighted(o_e - o, s.part.radius), s.norm)
    assert errors.min() >= 0.95 * s.gamma
    assert errors.max() <= s.gamma * (1 + 1e-12)  # t <= 1: never beyond the witness
    # The estimator accepts the adversary's readings: they are consistent.
    ests = estimate_many(model, r, s.eps, s.norm, sigma=s.sigma)
    assert all(e.consistent for e in ests)


def test_the_adversary_rejects_readings_the_truth_does_not_explain():
    s = plan(Part.builtin("rectangle"), 0.3, 0.025)
    model = reading_model_of(s)
    r0 = model.readings(np.zeros(3)) + 2 * s.eps
    with pytest.raises(PlanError, match="exceed eps"):
        adversary(model, np.zeros(3), r0, s.eps, s.sigma, s.norm, s.witness().weighted)
