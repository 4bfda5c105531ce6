"""ConveyorPlacement-v0: API conformance, seeding, masks and spacing, Gamma, baselines."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

import envs
from envs.baselines import (
    ConveyorGreedyPolicy,
    MaskedRandomPolicy,
    PlannerGreedyPolicy,
    evaluate,
)
from envs.conveyor import ConveyorPlacementEnv
from envs.conveyor_episode import BEAM_FEATURES, READINGS_SCALE
from envs.episode import LOG_GAMMA_CAP, log_gamma
from envs.errors import EnvArgumentError, ResetNeeded
from planner.conveyor.beams import beam_readings, belt_axes, lateral_extent, timing_eps
from planner.conveyor.plan import plan_conveyor
from planner.core.displacement import gamma_dual
from planner.errors import PlanError

ENV_ID = "ProbeTestbed/ConveyorPlacement-v0"
SMALL = {"parts": ["l-bracket", "star", "random"]}


def _run_policy(env, policy, obs, info):
    policy.reset(env)
    rewards, term, trunc = [], False, False
    while not (term or trunc):
        obs, r, term, trunc, info = env.step(policy(env, obs, info))
        rewards.append(r)
    return rewards, term, info


@pytest.mark.parametrize("direction_deg", [None, 30.0])
def test_check_env_passes_without_warnings(direction_deg):
    env = gym.make(ENV_ID, direction_deg=direction_deg, render_mode="rgb_array", **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=False)
    env.close()
    assert ENV_ID in envs.ENV_IDS


def test_same_seed_same_episode_and_directions_are_drawn():
    def run(seed):
        env = ConveyorPlacementEnv(**SMALL)
        obs, info = env.reset(seed=seed)
        out = [obs["candidates"].copy(), obs["global"].copy()]
        rng = np.random.default_rng(0)
        for _ in range(4):
            obs, r, term, trunc, info = env.step(
                int(rng.choice(np.flatnonzero(env.action_masks())))
            )
            out += [obs["global"].copy(), r]
            if term or trunc:
                break
        env.close()
        return out, info["direction_deg"]

    (a, deg_a), (b, deg_b), (c, _) = run(3), run(3), run(4)
    assert deg_a == deg_b
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=False))
    env = ConveyorPlacementEnv(**SMALL)
    degs = {env.reset(seed=s)[1]["direction_deg"] for s in range(6)}
    assert len(degs) == 6 and all(0.0 <= d < 360.0 for d in degs)
    fixed = ConveyorPlacementEnv(direction_deg=-75.0, **SMALL)
    assert {fixed.reset(seed=s)[1]["direction_deg"] for s in range(3)} == {-75.0}


@pytest.mark.parametrize(("part", "deg"), [("star", 20.0), ("l-bracket", 30.0), ("t-slot", 77.0)])
def test_candidates_are_the_planners_beams_and_gamma_is_exact(part, deg):
    env = ConveyorPlacementEnv(parts=[part], direction_deg=deg)
    obs, info = env.reset(seed=0)
    ep = env.episode
    assert ep.n == ep.layout.n_elements  # all kept: the planner below sees the same beams
    lo, hi = lateral_extent(ep.part, belt_axes(deg)[1])
    plan = plan_conveyor(
        ep.part, deg, env.sigma, eps=env.eps, resolution=(hi - lo) / env.max_candidates
    )
    assert plan.n_candidates == ep.n
    assert info["gamma_all"] == pytest.approx(plan.gamma_all, rel=1e-9)
    feats = obs["candidates"].reshape(env.max_candidates, BEAM_FEATURES)
    assert np.all(np.diff(ep.offsets) > 0)  # candidates sorted by offset
    np.testing.assert_allclose(feats[: ep.n, 0], 2 * (ep.offsets - lo) / (hi - lo) - 1, atol=1e-6)
    assert (feats[ep.n :] == 0).all() and (feats[: ep.n, 9] == 1).all()
    # Each beam's readings, re-derived from beam_readings at its offset (an oracle of the
    # group the env took), and Gamma from the dual (the inradius of conv(+-g)).
    rng = np.random.default_rng(1)
    for a in rng.permutation(ep.n)[:5]:
        obs, r, term, trunc, info = env.step(int(a))
        bm = beam_readings(ep.part, ep.offsets[a], deg, env.sigma)
        assert bm.valid and feats[a, 1] == pytest.approx(len(bm.probes) / READINGS_SCALE)
        want = np.array([p.gradient for b in sorted(env.chosen) for p in _beam(ep, deg, env, b)])
        np.testing.assert_allclose(ep.problem.G[ep.readings_of(env.chosen)], want, atol=1e-12)
        assert info["readings"] == len(want)
        g_dual = gamma_dual(want, env.eps)
        if math.isfinite(g_dual):
            assert info["gamma"] == pytest.approx(g_dual, rel=1e-7)
        else:
            assert info["gamma"] == math.inf
        if term or trunc:
            break


def _beam(ep, deg, env, b):
    return beam_readings(ep.part, ep.offsets[b], deg, env.sigma).probes


def test_rewards_are_the_drop_in_log_gamma_minus_the_beam_cost():
    env = ConveyorPlacementEnv(parts=["star"], direction_deg=20.0, beam_cost=0.2)
    obs, info = env.reset(seed=0)
    rewards, term, info = _run_policy(env, ConveyorGreedyPolicy(), obs, info)
    assert term and info["gamma"] <= info["target"] * (1 + 1e-9)
    final = log_gamma(info["gamma"], info["gamma_all"])
    assert sum(rewards) == pytest.approx(LOG_GAMMA_CAP - final - 0.2 * len(rewards), abs=1e-9)
    with pytest.raises(ResetNeeded, match="ended: call reset"):
        env.step(int(np.flatnonzero(env.action_masks())[0]))


def test_conveyor_greedy_reaches_the_target_with_the_planners_count_random_needs_more():
    env = gym.make(ENV_ID, parts=["l-bracket", "star", "t-slot", "gear:12"])
    policy = ConveyorGreedyPolicy()
    rows, counts = [], []
    for i in range(8):
        obs, info = env.reset(seed=20 + i)
        ep = env.unwrapped.episode
        _, term, info = _run_policy(env, policy, obs, info)
        assert term and info["gamma"] <= info["target"] * (1 + 1e-9)
        rows.append(info["beams_used"])
        assert info["beams_used"] == len(policy.cover)
        if ep.n == ep.layout.n_elements:  # every beam kept: plan_conveyor sees the same ones
            lo, hi = lateral_extent(ep.part, belt_axes(ep.direction_deg)[1])
            res = (hi - lo) / env.unwrapped.max_candidates
            plan = plan_conveyor(ep.part, ep.direction_deg, 0.3, eps=0.025, resolution=res)
            counts.append(plan.count)
            assert info["beams_used"] == plan.count
    assert len(counts) >= 4
    random_rows = evaluate(env, MaskedRandomPolicy(0), episodes=8, seed=20)
    assert np.mean([r["probes"] for r in random_rows]) > np.mean(rows)
    env.close()


def test_masked_actions_are_penalized_and_change_nothing():
    env = ConveyorPlacementEnv(parts=["gear:12"], direction_deg=0.0, invalid_penalty=-0.5)
    obs, info = env.reset(seed=0)
    n = env.episode.n
    assert n < env.max_candidates
    obs1, r, *_, info = env.step(env.max_candidates - 1)  # padding
    assert r == -0.5 and env.chosen == [] and info["beams_used"] == 0
    assert np.array_equal(obs1["candidates"], obs["candidates"])
    env.step(0)
    obs2, r, term, trunc, info = env.step(0)  # repeated
    assert r == -0.5 and env.chosen == [0] and info["action_mask"][0] == 0
    assert np.array_equal(env.action_masks(), info["action_mask"].astype(bool))
    assert info["action_mask"].dtype == np.int8
    assert obs2["candidates"].reshape(-1, BEAM_FEATURES)[0, 8] == 1.0


@pytest.mark.parametrize("spacing", [0.7, 2.5])
def test_min_spacing_masks_beams_closer_than_it_and_the_greedy_respects_it(spacing):
    env = ConveyorPlacementEnv(parts=["l-bracket"], direction_deg=30.0, min_spacing=spacing)
    obs, info = env.reset(seed=0)
    ep = env.episode
    a = ep.n // 2
    obs, r, term, trunc, info = env.step(a)
    gap = np.abs(ep.offsets - ep.offsets[a])
    mask = info["action_mask"][: ep.n].astype(bool)
    # Masked exactly where the planner's conflict cliques would forbid the pair.
    assert np.array_equal(mask, gap >= spacing * (1 - 1e-9))
    obs, info = env.reset(seed=0)
    policy = ConveyorGreedyPolicy()
    try:
        _, term, info = _run_policy(env, policy, obs, info)
    except PlanError:  # the target is unreachable with beams this far apart
        pytest.skip("target unreachable under this spacing")
    offs = np.sort(info["offsets"])
    assert term and (np.diff(offs) >= spacing * (1 - 1e-9)).all()


def test_no_beam_left_truncates():
    # A spacing wider than the part leaves nothing to add after the first beam.
    env = ConveyorPlacementEnv(parts=["rectangle"], direction_deg=30.0, min_spacing=1e3)
    env.reset(seed=0)
    obs, r, term, trunc, info = env.step(0)
    assert not term and trunc and not info["action_mask"].any()
    with pytest.raises(ResetNeeded):
        env.step(1)


def test_timing_sets_eps():
    env = ConveyorPlacementEnv(parts=["star"], speed=200.0, scan_rate=2000.0)
    assert env.eps == timing_eps(200.0, 2000.0) and env.step_length > 0
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_state_exists_before_reset_and_step_needs_reset():
    env = ConveyorPlacementEnv(parts=["triangle"])
    assert env.episode is None and env.chosen == [] and not env.action_masks().any()
    assert env.render() is None
    with pytest.raises(ResetNeeded, match="call reset"):
        env.step(0)
    env.reset(seed=0)
    env.close()
    with pytest.raises(ResetNeeded):
        env.step(0)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"direction_deg": float("nan")}, "direction_deg"),
        ({"min_spacing": -1.0}, "min_spacing"),
        ({"beam_cost": -0.1}, "probe_cost"),
        ({"tolerance": float("inf")}, "tolerance"),
        ({"speed": 200.0}, "speed and scan_rate"),
        ({"speed": 0.0, "scan_rate": 100.0}, "speed"),
        ({"eps": 0.1, "speed": 1.0, "scan_rate": 100.0}, "eps or the timing"),
        ({"max_candidates": 2}, "max_candidates"),
    ],
)
def test_out_of_range_arguments_are_refused_in_one_line(kwargs, name):
    with pytest.raises(EnvArgumentError, match=name) as exc:
        ConveyorPlacementEnv(**kwargs)
    assert "\n" not in str(exc.value)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(["triangle", "star", "t-slot", "random"]),
    st.one_of(st.none(), st.floats(-720.0, 720.0)),
    st.floats(0.05, 0.6),
    st.floats(1e-3, 0.99),  # eps / sigma: eps not below sigma is refused
    st.floats(0.0, 4.0),
    st.lists(st.integers(0, 200), max_size=15),
    st.integers(0, 2**16),
)
def test_observations_stay_in_the_space(part, deg, sigma, eps_ratio, spacing, actions, seed):
    env = ConveyorPlacementEnv(
        parts=[part], direction_deg=deg, sigma=sigma, eps=eps_ratio * sigma, min_spacing=spacing,
        max_candidates=24, budget=6,
    )  # fmt: skip
    try:
        obs, info = env.reset(seed=seed)
    except PlanError:
        reject()  # no beam valid at this sigma and direction
    assert env.observation_space.contains(obs)
    for k in actions:
        obs, reward, term, trunc, info = env.step(k % env.max_candidates)
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        if term or trunc:
            break


def test_cached_layouts_give_the_episodes_a_fresh_env_draws():
    kwargs = dict(parts=["l-bracket", "gear:12", "random"], direction_deg=40.0, max_candidates=16)
    used = ConveyorPlacementEnv(**kwargs)
    for s in range(6):
        used.reset(seed=s)
    assert used._layouts  # the named parts' layouts were kept
    for s in (2, 5):
        obs_a, info_a = used.reset(seed=s)
        obs_b, info_b = ConveyorPlacementEnv(**kwargs).reset(seed=s)
        assert info_a["part"] == info_b["part"] and info_a["gamma_all"] == info_b["gamma_all"]
        assert all(np.array_equal(obs_a[k], obs_b[k]) for k in obs_a)


def test_planner_greedy_plays_the_conveyor_cover_too():
    # scripts/evaluate_agents.py runs PlannerGreedyPolicy on every registered env.
    env = gym.make(ENV_ID, parts=["t-slot", "star"], direction_deg=60.0)
    a = evaluate(env, PlannerGreedyPolicy(), episodes=3, seed=5)
    b = evaluate(env, ConveyorGreedyPolicy(), episodes=3, seed=5)
    assert all(r["success"] for r in a) and a == b
    env.close()
