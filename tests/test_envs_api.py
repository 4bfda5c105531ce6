"""One API suite for every registered environment, as gymnasium's ``test_all_env_api``.

The ids come from gymnasium's own registry (every ``ProbeTestbed/`` id that importing
``envs`` registers), so an environment added later is checked without a line here.
Behaviour particular to one environment stays in its own test module.
"""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs

IDS = sorted(i for i in gym.registry if i.startswith("ProbeTestbed/"))
#: Small part catalogues, so each check takes a second or two: planar parts (conveyor
#: layouts included) and meshes.
SMALL = {
    **{i: {"parts": ["l-bracket", "star", "random"]} for i in envs.PLANAR_ENV_IDS},
    **{i: {"parts": ["tetrahedron", "l-bracket"]} for i in envs.SPATIAL_ENV_IDS},
}


def test_every_registered_id_is_listed_and_has_small_arguments():
    assert IDS, "no ProbeTestbed environment is registered: the suite would check nothing"
    assert set(IDS) == set(envs.ENV_IDS) == set(SMALL)


def _valid_action(env) -> int:
    return int(np.flatnonzero(env.unwrapped.action_masks())[0])


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=False)
    env.close()
    env.close()  # twice is harmless


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode_another_seed_another(env_id):
    def run(seed):
        env = gym.make(env_id, **SMALL[env_id])
        obs, info = env.reset(seed=seed)
        out = [obs["candidates"].copy(), obs["global"].copy()]
        rng = np.random.default_rng(0)
        for _ in range(5):
            a = int(rng.choice(np.flatnonzero(env.unwrapped.action_masks())))
            obs, r, term, trunc, info = env.step(a)
            out += [obs["global"].copy(), r]
            if term or trunc:
                break
        env.close()
        return out

    a, b = run(3), run(3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    # Another seed draws another episode (lazily: the first that differs settles it).
    assert any(
        not all(np.array_equal(x, y) for x, y in zip(a, run(s), strict=False)) for s in (4, 5, 6)
    )


@pytest.mark.parametrize("env_id", IDS)
def test_observations_stay_in_their_space_over_an_episode(env_id):
    env = gym.make(env_id, **SMALL[env_id])
    obs, _ = env.reset(seed=7)
    assert env.observation_space.contains(obs)
    for _ in range(6):
        obs, r, term, trunc, _ = env.step(_valid_action(env))
        assert env.observation_space.contains(obs) and np.isfinite(r)
        if term or trunc:
            break
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_async_vector_env_steps(env_id):
    vec = gym.make_vec(env_id, 2, vectorization_mode="async", **SMALL[env_id])
    try:
        obs, info = vec.reset(seed=0)
        assert obs["candidates"].shape[0] == 2
        for _ in range(3):
            actions = [int(np.flatnonzero(m)[0]) for m in info["action_mask"]]
            obs, rewards, term, trunc, info = vec.step(actions)
        assert rewards.shape == (2,)
    finally:
        vec.close()


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_frames(env_id):
    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    env.reset(seed=0)
    env.step(_valid_action(env))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert env.metadata["render_fps"] > 0
    env.close()


def test_make_with_module_prefix_needs_no_prior_import():
    code = (
        "import gymnasium as gym\n"
        f"for i in {IDS!r}:\n"
        "    e = gym.make('envs:' + i); e.reset(seed=0); e.close()\n"
        "print('ok')"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
