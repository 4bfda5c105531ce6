"""Gymnasium environments: API conformance, seeding, vectorization, masks, baselines."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.baselines import MaskedRandomPolicy, PlannerGreedyPolicy, evaluate
from planner.cover import solve

SMALL = {"parts": ["l-bracket", "star", "random"]}


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id, **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=False)
    env.close()
    env.close()  # twice is harmless


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_same_seed_same_episode(env_id):
    def run(seed):
        env = gym.make(env_id, **SMALL)
        obs, info = env.reset(seed=seed)
        out = [obs["candidates"].copy(), obs["global"].copy()]
        rng = np.random.default_rng(0)
        for _ in range(5):
            a = int(rng.choice(np.flatnonzero(info["action_mask"][: env.unwrapped.max_candidates])))
            obs, r, term, trunc, info = env.step(a)
            out += [obs["global"].copy(), r]
            if term or trunc:
                break
        env.close()
        return out

    a, b, c = run(3), run(3), run(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_make_with_module_prefix_needs_no_prior_import():
    code = (
        "import gymnasium as gym\n"
        "for i in ('ProbePlacement-v0', 'ActiveProbing-v0'):\n"
        "    e = gym.make('envs:ProbeTestbed/' + i); e.reset(seed=0); e.close()\n"
        "print('ok')"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_async_vector_env_steps(env_id):
    vec = gym.make_vec(env_id, 4, vectorization_mode="async", **SMALL)
    try:
        obs, info = vec.reset(seed=0)
        assert obs["candidates"].shape[0] == 4 and obs["candidates"].ndim == 2
        for _ in range(3):
            masks = info["action_mask"]
            actions = [int(np.flatnonzero(m[:-1] if len(m) > 64 else m)[0]) for m in masks]
            obs, rewards, term, trunc, info = vec.step(actions)
        assert rewards.shape == (4,)
    finally:
        vec.close()


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_sb3_check_env(env_id):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(env.unwrapped, warn=True)
    env.close()


def test_invalid_and_repeated_actions_are_penalized_not_fatal():
    env = gym.make(envs.ENV_IDS[0], **SMALL)
    obs, info = env.reset(seed=1)
    n = info["candidates"]
    _, r, *_ = env.step(env.unwrapped.max_candidates - 1 if n < 64 else 0)
    _, r1, *_ = env.step(0)
    _, r2, term, trunc, info = env.step(0)  # repeated
    assert r2 == env.unwrapped.invalid_penalty and info["probes_used"] <= 2
    assert info["action_mask"].dtype == np.int8 and info["action_mask"][0] == 0
    assert np.array_equal(env.unwrapped.action_masks(), info["action_mask"].astype(bool))
    env.close()


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_rgb_array_frames(env_id):
    env = gym.make(env_id, render_mode="rgb_array", **SMALL)
    env.reset(seed=0)
    env.step(int(np.flatnonzero(env.unwrapped.action_masks())[0]))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert env.metadata["render_fps"] > 0
    env.close()


def test_planner_greedy_reaches_the_target_with_the_planners_count_random_needs_more():
    env = gym.make(envs.ENV_IDS[0], **SMALL)
    planner_rows = evaluate(env, PlannerGreedyPolicy(), episodes=8, seed=10)
    counts = []
    for i, row in enumerate(planner_rows):
        env.reset(seed=10 + i)
        ep = env.unwrapped.episode
        counts.append(solve(ep.problem, ep.target, "auto").count)
        assert row["success"] and row["gamma"] <= row["target"] * (1 + 1e-9)
    assert [r["probes"] for r in planner_rows] == counts
    random_rows = evaluate(env, MaskedRandomPolicy(0), episodes=8, seed=10)
    assert np.mean([r["probes"] for r in random_rows]) > np.mean(counts)
    env.close()


def test_active_probing_reports_true_and_estimated_poses():
    env = gym.make(envs.ENV_IDS[1], **SMALL)
    rows = evaluate(env, PlannerGreedyPolicy(), episodes=3, seed=0)
    assert all(r["success"] and r["error"] < 0.3 for r in rows)
    obs, info = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(env.unwrapped.stop_action)
    assert term and "true_pose" in info and "estimated_pose" in info
    assert r < 0  # stopping blind costs the nominal pose's error
    env.close()
