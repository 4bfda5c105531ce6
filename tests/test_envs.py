"""Gymnasium environments: API conformance, seeding, vectorization, masks, baselines."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

import envs
from envs.active import ActiveProbingEnv
from envs.baselines import MaskedRandomPolicy, PlannerGreedyPolicy, evaluate
from envs.errors import EnvArgumentError, ResetNeeded
from envs.placement import ProbePlacementEnv
from planner.certificate.bound import certify_probes
from planner.cover import solve
from planner.errors import PartError, PlanError
from planner.estimation.estimate import ReadingModel, pose_error

SMALL = {"parts": ["l-bracket", "star", "random"]}


@pytest.mark.parametrize("env_id", envs.PLANAR_ENV_IDS)
def test_sb3_check_env(env_id):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", envs.PLANAR_ENV_IDS)
def test_padded_and_repeated_actions_are_penalized_and_change_nothing(env_id):
    env = gym.make(env_id, parts=["triangle"], max_candidates=64)
    u = env.unwrapped
    obs, info = env.reset(seed=1)
    n = u.episode.n
    assert n < u.max_candidates  # the triangle's candidates leave padded slots
    _, r_pad, *_, info = env.step(u.max_candidates - 1)
    assert r_pad == u.invalid_penalty and u.chosen == [] and info["probes_used"] == 0
    _, r1, *_ = env.step(0)
    assert r1 != u.invalid_penalty and u.chosen == [0]
    obs0 = obs
    obs, r2, term, trunc, info = env.step(0)  # repeated
    assert r2 == u.invalid_penalty and u.chosen == [0] and info["probes_used"] == 1
    assert info["action_mask"].dtype == np.int8 and info["action_mask"][0] == 0
    assert np.array_equal(u.action_masks(), info["action_mask"].astype(bool))
    assert not np.array_equal(obs0["candidates"], obs["candidates"])  # the first read shows
    env.close()


def test_planner_greedy_reaches_the_target_with_the_planners_count_random_needs_more():
    env = gym.make(envs.ENV_IDS[0], **SMALL)
    # bg, seeded: auto's exact step has a time budget, so its count depends on load.
    planner_rows = evaluate(env, PlannerGreedyPolicy("bg"), episodes=8, seed=10)
    counts = []
    for i, row in enumerate(planner_rows):
        env.reset(seed=10 + i)
        ep = env.unwrapped.episode
        counts.append(solve(ep.problem, ep.target, "bg").count)
        assert row["success"] and row["gamma"] <= row["target"] * (1 + 1e-9)
    assert [r["probes"] for r in planner_rows] == counts
    random_rows = evaluate(env, MaskedRandomPolicy(0), episodes=8, seed=10)
    assert np.mean([r["probes"] for r in random_rows]) > np.mean(counts)
    env.close()


def _read_model(u) -> ReadingModel:
    ep = u.episode
    idx = ep.index[u.chosen]
    c = ep.cands
    return ReadingModel(ep.part, c.starts[idx], c.directions[idx], c.edges[idx])


def test_active_probing_estimate_error_is_within_the_certified_gamma():
    env = gym.make(envs.ENV_IDS[1], **SMALL)
    u = env.unwrapped
    policy = PlannerGreedyPolicy()
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        policy.reset(env)
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(policy(env, obs, info))
            done = term or trunc
        assert term and info["consistent"]
        g = info["gamma"]
        # Gamma of the probes read, at the estimate, is finite and near the planner's.
        assert np.isfinite(g) and g <= 1.2 * u.episode.target
        m = _read_model(u)
        bound = certify_probes(m.part, m.starts, m.dirs, m.edges, u.eps, u.sigma, "2")
        assert g <= bound < 1.1 * g  # the exact model adds a few percent at most
        assert info["error"] <= bound
        radius = u.episode.part.radius
        assert info["error"] == pytest.approx(
            pose_error(info["estimated_pose"], info["true_pose"], radius)
        )
    env.close()


def test_stopping_blind_costs_the_nominal_pose_error():
    env = gym.make(envs.ENV_IDS[1], **SMALL)
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(u.stop_action)
    assert term and not trunc and info["consistent"] is None
    assert np.array_equal(info["estimated_pose"], np.zeros(3))
    err = pose_error(np.zeros(3), info["true_pose"], u.episode.part.radius)
    assert 0 < err <= u.sigma * (1 + 1e-12)  # the true pose lies in the sigma-ball
    assert r == pytest.approx(-err / u.episode.problem.gamma_all)
    env.close()


# -- observations stay in their Box --------------------------------------------------------
def _env_arguments():
    sigma = st.floats(0.05, 1.0)
    return st.fixed_dictionaries(
        {
            "parts": st.lists(
                st.sampled_from(["triangle", "l-bracket", "star", "t-slot", "random"]),
                min_size=1,
                max_size=3,
            ),
            "max_candidates": st.integers(3, 80),
            "sigma": sigma,
            # eps relative to sigma, below it: the envs refuse readings that know less
            # than the prior (as probe plan does)
            "eps_ratio": st.floats(1e-3, 0.99),
            "probe_cost": st.floats(0.0, 2.0),
            "budget": st.integers(3, 14),
            "invalid_penalty": st.floats(-5.0, 0.0),
        }
    )


def _check_observations_inside(cls, kwargs, actions, seed):
    kwargs = dict(kwargs)
    kwargs["eps"] = kwargs.pop("eps_ratio") * kwargs["sigma"]
    env = cls(**kwargs)
    try:
        try:
            obs, info = env.reset(seed=seed)
        except PlanError:
            reject()  # no listed part admits a constraining candidate set at this sigma
        assert env.observation_space.contains(obs)
        for raw, k in actions:
            # Mostly unread candidates (the estimate moves), sometimes any action at all.
            free = np.flatnonzero(env.action_masks()[: env.max_candidates])
            a = k % env.action_space.n if raw or not len(free) else int(free[k % len(free)])
            obs, reward, term, trunc, info = env.step(a)
            assert env.observation_space.contains(obs), {
                k: (float(v.min()), float(v.max())) for k, v in obs.items()
            }
            assert np.isfinite(reward)
            if term or trunc:
                break
    finally:
        env.close()


_ACTIONS = st.lists(st.tuples(st.booleans(), st.integers(0, 200)), max_size=30)
_HYPOTHESIS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.slow
@_HYPOTHESIS
@given(
    _env_arguments(),
    st.floats(0.0, 5.0),
    _ACTIONS,
    st.integers(0, 2**16),
)
def test_placement_observations_stay_in_the_space(kwargs, tolerance, actions, seed):
    _check_observations_inside(ProbePlacementEnv, {**kwargs, "tolerance": tolerance}, actions, seed)


@pytest.mark.slow
@_HYPOTHESIS
@given(_env_arguments(), _ACTIONS, st.integers(0, 2**16))
def test_active_probing_observations_stay_in_the_space(kwargs, actions, seed):
    _check_observations_inside(ActiveProbingEnv, kwargs, actions, seed)


def test_active_probing_estimates_stay_in_the_prior_and_the_box():
    # eps = 2 gave observations up to 3079: estimates from readings far noisier than
    # sigma wandered outside the sigma-ball. They are now constrained to it (the clip
    # to the Box stays as a safeguard). eps is kept below sigma: the envs refuse readings
    # that know less than the prior, as the planner does.
    env = ActiveProbingEnv(sigma=2.5, eps=2.0)
    bound = envs.episode.FEATURE_BOUND
    top = 0.0
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        for a in range(env.budget):
            obs, r, term, trunc, info = env.step(a)
            assert env.observation_space.contains(obs)
            w = info["estimated_pose"] * [1.0, 1.0, env.episode.part.radius] / env.sigma
            np.testing.assert_allclose(obs["global"][2:], np.clip(w, -bound, bound), rtol=1e-6)
            top = max(top, float(np.abs(w).max()))
            if term or trunc:
                break
    assert 0.1 < top <= 1.0 + 1e-9  # the weighted 2-norm ball has radius sigma
    env.close()


# -- the episode protocol ------------------------------------------------------------------
@pytest.mark.parametrize("cls", [ProbePlacementEnv, ActiveProbingEnv])
def test_state_exists_before_reset_and_step_needs_reset(cls):
    env = cls(parts=["triangle"])
    assert env.episode is None and env.chosen == [] and env.render() is None
    assert env.action_masks().sum() == (0 if env.stop_action is None else 1)
    with pytest.raises(ResetNeeded, match="call reset"):
        env.step(0)
    env.close()


def test_placement_step_after_the_target_is_reached_raises():
    env = ProbePlacementEnv(parts=["l-bracket"])
    policy = PlannerGreedyPolicy()
    obs, info = env.reset(seed=0)
    policy.reset(env)
    term = trunc = False
    while not (term or trunc):
        obs, r, term, trunc, info = env.step(policy(env, obs, info))
    assert term
    taken = env.chosen
    unused = int(np.flatnonzero(env.action_masks())[0])
    with pytest.raises(ResetNeeded, match="ended: call reset"):
        env.step(unused)
    assert env.chosen == taken
    env.reset(seed=1)
    env.step(unused)  # a new episode steps again
    env.close()


def test_active_probing_step_after_the_budget_or_stop_raises():
    env = ActiveProbingEnv(parts=["star"], budget=3)
    env.reset(seed=0)
    for a in range(2):
        assert env.step(a)[3] is False
    *_, term, trunc, info = env.step(2)
    assert trunc and not term and info["probes_used"] == 3
    with pytest.raises(ResetNeeded):
        env.step(3)  # a fourth probe past the budget
    assert env.chosen == [0, 1, 2]
    env.reset(seed=0)
    assert env.step(env.stop_action)[2]
    with pytest.raises(ResetNeeded):
        env.step(0)  # a beam read after stopping
    assert env.chosen == []
    env.close()


@pytest.mark.parametrize("cls", [ProbePlacementEnv, ActiveProbingEnv])
def test_step_after_close_raises_and_reset_reopens(cls):
    env = cls(parts=["triangle"])
    env.reset(seed=0)
    env.close()
    with pytest.raises(ResetNeeded, match="call reset"):
        env.step(0)
    obs, info = env.reset(seed=0)
    obs, *_ = env.step(0)
    assert env.observation_space.contains(obs) and env.chosen == [0]
    env.close()


@pytest.mark.parametrize("cls", [ProbePlacementEnv, ActiveProbingEnv])
@pytest.mark.parametrize("action", [3.7, 1.0, "2", True, np.bool_(True), -1, 10**6, None, [1]])
def test_actions_outside_the_action_space_raise_and_change_nothing(cls, action):
    env = cls(parts=["triangle"])
    env.reset(seed=0)
    env.step(0)
    with pytest.raises(EnvArgumentError, match="action must be an integer"):
        env.step(action)
    assert env.chosen == [0] and env._steps == 1
    env.close()


@pytest.mark.parametrize("cls", [ProbePlacementEnv, ActiveProbingEnv])
@pytest.mark.parametrize("action", [np.int64(1), np.int8(1), np.array(1), 1])
def test_integer_actions_of_any_kind_are_accepted(cls, action):
    env = cls(parts=["triangle"])
    env.reset(seed=0)
    env.step(action)
    assert env.chosen == [1]
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tolerance": -0.5}, "tolerance"),
        ({"tolerance": float("nan")}, "tolerance"),
        ({"tolerance": float("inf")}, "tolerance"),
        ({"probe_cost": float("nan")}, "probe_cost"),
        ({"probe_cost": -1.0}, "probe_cost"),
        ({"invalid_penalty": float("nan")}, "invalid_penalty"),
        ({"invalid_penalty": 1.0}, "invalid_penalty"),
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": float("inf")}, "sigma"),
        ({"eps": float("nan")}, "eps"),
        ({"eps": -0.1}, "eps"),
        ({"eps": "0.1"}, "eps"),
        ({"max_candidates": 2}, "max_candidates"),
        ({"max_candidates": 3.5}, "max_candidates"),
        ({"max_candidates": True}, "max_candidates"),
        ({"max_candidates": 10**9}, "max_candidates"),  # was numpy's MemoryError
        ({"budget": 0}, "budget"),
        ({"parts": "t-slot"}, "parts"),
        ({"parts": []}, "parts"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_out_of_range_arguments_are_refused_in_one_line(kwargs, name):
    cls = ProbePlacementEnv if "tolerance" in kwargs else ActiveProbingEnv
    with pytest.raises(EnvArgumentError, match=f"^{name} ") as exc:
        cls(**kwargs)
    assert "\n" not in str(exc.value)


def test_unknown_part_names_fail_at_construction():
    with pytest.raises(PartError):
        ProbePlacementEnv(parts=["no-such-part"])


def test_chosen_is_a_copy_that_policies_can_read():
    env = ProbePlacementEnv(parts=["star"])
    env.reset(seed=0)
    env.step(2)
    taken = env.chosen
    taken.append(5)
    assert env.chosen == env.selected == [2]


def test_active_probing_t_slot_large_sigma_estimates_without_crashing():
    # Found by masked random actions (default_rng(0)) at seed 22: the estimator's exact
    # Chebyshev fit raised "argmin of an empty sequence" (fixed in planner.estimation.chebyshev).
    env = gym.make(envs.ENV_IDS[1], parts=["t-slot"], sigma=2, eps=0.25)
    u = env.unwrapped
    obs, info = env.reset(seed=22)
    for a in (7, 5, 3, 1):
        obs, r, term, trunc, info = env.step(a)
        assert env.observation_space.contains(obs)
    obs, r, term, trunc, info = env.step(u.stop_action)
    assert term and np.isfinite(r)
    env.close()


# -- parts with arcs: the exact arc model ---------------------------------------------------
def _slot(length=30.0, r=8.0, sag=0.02) -> np.ndarray:
    """A slot: two lines and two half circles, as chord chains sagging ``sag``."""
    n = max(4, int(np.ceil(np.pi / (2 * np.arccos(1 - sag / r)))))
    t = np.arange(n) / n * np.pi
    right = np.column_stack([length / 2 + r * np.sin(t), -r * np.cos(t)])
    left = np.column_stack([-length / 2 - r * np.sin(t), r * np.cos(t)])
    return np.vstack([right, left])


def test_active_probing_estimates_arc_probes_on_the_arc_model():
    from planner.planar.arc_model import PlanModel
    from planner.planar.part import Part

    part = Part(_slot(), name="slot", curves=0.05)
    assert part.has_arcs
    env = ActiveProbingEnv(parts=[part], eps=0.025)
    policy = PlannerGreedyPolicy("greedy")
    arcs_read = 0
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        assert isinstance(env._model, PlanModel)
        policy.reset(env)
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(policy(env, obs, info))
            done = term or trunc
        feats = env.episode.cands.features[env.episode.index[env.chosen]]
        arcs_read += sum(part.boundary[int(k)].kind == "arc" for k in feats)
        # pybullet reads the meshed arcs within eps / 1000 of the arc model (sim tests), so
        # the uniform noise keeps the readings consistent and the error within about Gamma
        # (plus the model's few-percent curvature slack).
        assert info["consistent"] and info["error"] <= 1.1 * info["gamma"]
        # pybullet's beams agree with the arc model; the chord lines' model misses them by
        # most of eps (the outline's chords sag 0.02), which would eat the noise budget.
        o, read = info["true_pose"], env.chosen
        clean = np.array([env._clean_reading(a) for a in read])
        arc_model = env._model.subset(np.array(read)).readings(o)
        assert np.abs(clean - arc_model).max() < env.eps / 20
        c, idx = env.episode.cands, env.episode.index[read]
        line = ReadingModel(part, c.starts[idx], c.directions[idx], c.edges[idx]).readings(o)
        on_arc = np.array([part.boundary[int(k)].kind == "arc" for k in feats])
        assert (np.abs(line - clean)[on_arc] > env.eps / 2).all()
    assert arcs_read > 0
    env.close()
