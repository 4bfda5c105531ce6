"""Spatial environments: API conformance, 6-D features and Gamma against oracles, baselines."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

import envs
from envs.baselines import MaskedRandomPolicy, PlannerGreedyPolicy, evaluate
from envs.errors import EnvArgumentError
from envs.spatial_active import SpatialActiveProbingEnv
from envs.spatial_episode import SPATIAL_FEATURES, resolve_mesh, sample_spatial_ball
from envs.spatial_placement import SpatialProbePlacementEnv
from planner.cover import solve
from planner.errors import PartError, PlanError
from planner.spatial.mesh import Mesh
from planner.testing import gamma_oracle as _gamma_oracle

PLACEMENT = "ProbeTestbed/SpatialProbePlacement-v0"
ACTIVE = "ProbeTestbed/SpatialActiveProbing-v0"
SMALL = {"parts": ["tetrahedron", "l-bracket"]}


def _oracle_gradients(mesh, contacts, normals, dirs) -> np.ndarray:
    """g = (n, (p x n) / R) / (n . l), from the probes' geometry alone."""
    p = contacts - mesh.centroid
    d = np.einsum("ij,ij->i", normals, dirs)[:, None]
    return np.hstack([normals, np.cross(p, normals) / mesh.radius]) / d


# -- API conformance -------------------------------------------------------------------


@pytest.mark.parametrize("env_id", envs.SPATIAL_ENV_IDS)
def test_sb3_check_env(env_id):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(env.unwrapped, warn=True)
    env.close()


def test_spatial_ids_are_registered_and_make_needs_no_prior_import():
    assert set(envs.SPATIAL_ENV_IDS) <= set(envs.ENV_IDS)
    assert envs.ENV_IDS[:3] == envs.PLANAR_ENV_IDS  # the planar ids keep their indices
    code = (
        "import gymnasium as gym\n"
        "for i in ('SpatialProbePlacement-v0', 'SpatialActiveProbing-v0'):\n"
        "    e = gym.make('envs:ProbeTestbed/' + i, parts=['tetrahedron'])\n"
        "    o, _ = e.reset(seed=0); assert e.observation_space.contains(o); e.close()\n"
        "print('ok')"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


@pytest.mark.parametrize("env_id", envs.SPATIAL_ENV_IDS)
def test_rgb_array_frames_in_3d(env_id):
    env = gym.make(env_id, render_mode="rgb_array", parts=["block-pocket"])
    env.reset(seed=0)
    blank = env.render()
    env.step(int(np.flatnonzero(env.unwrapped.action_masks())[0]))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (400, 400, 3)
    assert not np.array_equal(blank, frame)  # the beam shows
    env.close()


# -- arguments ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"budget": 5}, "budget"),
        ({"max_candidates": 5}, "max_candidates"),
        ({"sigma": -1.0}, "sigma"),
        ({"eps": float("nan")}, "eps"),
        ({"parts": "tetrahedron"}, "parts"),
        ({"beams": "swept"}, "beams"),
    ],
)
def test_out_of_range_arguments_are_refused_in_one_line(kwargs, name):
    cls = SpatialActiveProbingEnv if "beams" in kwargs else SpatialProbePlacementEnv
    with pytest.raises(EnvArgumentError, match=f"^{name} ") as exc:
        cls(**kwargs)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("spec", ["star", "random", "no-such.stl", "part.json"])
def test_specs_that_name_no_mesh_fail_at_construction(spec):
    with pytest.raises(PartError) as exc:
        SpatialProbePlacementEnv(parts=[spec])
    assert "\n" not in str(exc.value)


def test_mesh_files_mesh_prefix_and_mesh_objects_are_parts(tmp_path):
    path = tmp_path / "bracket.stl"
    Mesh.builtin("l-bracket").trimesh.export(path)
    env = SpatialProbePlacementEnv(parts=[str(path), "mesh:tetrahedron", Mesh.builtin("l-bracket")])
    names = set()
    for seed in range(12):
        names.add(env.reset(seed=seed)[1]["part"])
    assert names == {"bracket", "tetrahedron", "l-bracket"}
    _, info = env.reset(seed=0, options={"part": "block-pocket"})
    assert info["part"] == "block-pocket"
    assert resolve_mesh(str(path)).n_faces == Mesh.builtin("l-bracket").n_faces


def test_a_sigma_too_large_for_every_part_is_refused_when_built():
    # The planner's own reason, in its one line, as probe plan gives it (issue 24).
    with pytest.raises(ValueError, match="far too large for pose refinement"):
        SpatialProbePlacementEnv(parts=["tetrahedron"], sigma=50.0)


# -- features, Gamma and the certificate --------------------------------------------------
def test_features_are_the_6d_gradients_contacts_and_normals():
    env = SpatialProbePlacementEnv(parts=["block-pocket", "stepped-shaft"], max_candidates=80)
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        ep = env.episode
        F = obs["candidates"].reshape(env.max_candidates, SPATIAL_FEATURES)
        c, idx, mesh = ep.cands, ep.index, ep.part
        g = _oracle_gradients(mesh, c.contacts[idx], c.normals[idx], c.directions[idx])
        n = ep.n
        # float32 features: relative rounding 2^-24 of entries of order 1.
        np.testing.assert_allclose(F[:n, :6], np.clip(g, -10, 10), atol=1e-6)
        rel = (c.contacts[idx] - mesh.centroid) / mesh.radius
        np.testing.assert_allclose(F[:n, 6:9], rel, atol=1e-6)
        np.testing.assert_allclose(F[:n, 9:12], c.normals[idx], atol=1e-6)
        assert (F[:n, 12] == 0).all() and (F[:n, 13] == 1).all() and (F[n:] == 0).all()
        assert np.abs(rel).max() <= 1 + 1e-6  # every contact is within R of the centroid


def test_gamma_in_info_matches_the_hull_oracle_and_the_certificate_bounds_it():
    env = SpatialProbePlacementEnv(parts=["l-bracket", "block-pocket", "tetrahedron"])
    policy = PlannerGreedyPolicy("greedy")
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert info["gamma_all"] == pytest.approx(
            _gamma_oracle(env.episode.gradients, env.eps), rel=1e-9
        )
        policy.reset(env)
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(policy(env, obs, info))
            done = term or trunc
            G = env.episode.gradients[env.chosen]
            if np.linalg.matrix_rank(G) == 6:
                assert info["gamma"] == pytest.approx(_gamma_oracle(G, env.eps), rel=1e-9)
            else:
                assert info["gamma"] == math.inf and obs["global"][0] == 10.0
        assert term and info["gamma"] <= info["target"] * (1 + 1e-9)
        cert = env.certified_gamma()
        # The certificate is at least Gamma; on these parts at sigma 0.3 it closes.
        assert info["gamma"] <= cert < 1.5 * info["gamma"]


def test_planner_greedy_reaches_the_target_with_the_planners_count_random_needs_more():
    env = gym.make(PLACEMENT)  # the four built-ins
    # greedy: bg is exact here too but takes 20 s on the tetrahedron, whose cover is all
    # 12 candidates (planner speed, issue 12).
    planner_rows = evaluate(env, PlannerGreedyPolicy("greedy"), episodes=8, seed=10)
    counts = []
    for i, row in enumerate(planner_rows):
        env.reset(seed=10 + i)
        ep = env.unwrapped.episode
        counts.append(solve(ep.problem, ep.target, "greedy").count)
        assert row["success"] and row["gamma"] <= row["target"] * (1 + 1e-9)
    assert [r["probes"] for r in planner_rows] == counts
    assert min(counts) >= 6  # six degrees of freedom
    random_rows = evaluate(env, MaskedRandomPolicy(0), episodes=8, seed=10)
    assert np.mean([r["probes"] for r in random_rows]) > np.mean(counts)
    env.close()


def test_sample_spatial_ball_is_uniform_in_the_weighted_ball():
    R = 12.0
    o = sample_spatial_ball(np.random.default_rng(1), 20000, 0.5, R)
    w = o * [1, 1, 1, R, R, R]
    r = np.linalg.norm(w, axis=1)
    assert r.max() <= 0.5
    # Uniform in 6-D: P(r <= 0.5 s) = s^6; with 20000 draws the binomial sd is ~0.0035.
    for s in (0.7, 0.9):
        assert abs(np.mean(r <= 0.5 * s) - s**6) < 0.015
    assert np.abs(w.mean(axis=0)).max() < 0.02  # centred (sd of a mean ~ 0.0015)


# -- observations stay in their Box -------------------------------------------------------
def _arguments():
    return st.fixed_dictionaries(
        {
            "parts": st.lists(
                st.sampled_from(["tetrahedron", "l-bracket", "block-pocket", "stepped-shaft"]),
                min_size=1,
                max_size=2,
            ),
            "max_candidates": st.integers(6, 70),
            "sigma": st.floats(0.05, 1.5),
            "eps_ratio": st.floats(1e-3, 0.99),  # eps not below sigma is refused
            "probe_cost": st.floats(0.0, 2.0),
            "budget": st.integers(6, 20),
            "invalid_penalty": st.floats(-5.0, 0.0),
        }
    )


_ACTIONS = st.lists(st.tuples(st.booleans(), st.integers(0, 200)), max_size=24)


def _check_inside(cls, kwargs, actions, seed):
    kwargs = dict(kwargs)
    kwargs["eps"] = kwargs.pop("eps_ratio") * kwargs["sigma"]
    try:
        env = cls(**kwargs)
    except EnvArgumentError as exc:
        assert "pose refinement" in str(exc) or "candidate" in str(exc), exc
        reject()  # no listed part admits candidates at this sigma (the planner's reason)
    try:
        try:
            obs, info = env.reset(seed=seed)
        except PlanError:
            reject()  # no listed part keeps a constraining candidate set at this sigma
        assert env.observation_space.contains(obs)
        for raw, k in actions:
            free = np.flatnonzero(env.action_masks()[: env.max_candidates])
            a = k % env.action_space.n if raw or not len(free) else int(free[k % len(free)])
            obs, reward, term, trunc, info = env.step(a)
            assert env.observation_space.contains(obs)
            assert np.isfinite(reward)
            if term or trunc:
                break
    finally:
        env.close()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_arguments(), st.floats(0.0, 5.0), _ACTIONS, st.integers(0, 2**16))
def test_placement_observations_stay_in_the_space(kwargs, tolerance, actions, seed):
    _check_inside(SpatialProbePlacementEnv, {**kwargs, "tolerance": tolerance}, actions, seed)


# -- active probing ------------------------------------------------------------------------
@pytest.mark.parametrize("beams", ["pybullet", "exact"])
def test_active_readings_are_exact_ray_casts_at_the_hidden_pose_within_eps(beams):
    from planner.testing import displaced_vertices, first_hits

    env = SpatialActiveProbingEnv(parts=["block-pocket", "l-bracket"], budget=10, beams=beams)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        ep, o = env.episode, info["true_pose"]
        R = ep.part.radius
        w = o * [1, 1, 1, R, R, R]
        assert np.linalg.norm(w) <= env.sigma * (1 + 1e-12)
        for a in range(env.budget):
            obs, r, term, trunc, info = env.step(a)
        j = ep.index[env.chosen]
        c = ep.cands
        verts = displaced_vertices(ep.part, w)
        dist, face = first_hits(verts, ep.part.faces, c.starts[j], c.directions[j])
        assert (face >= 0).all()
        # Readings carry uniform noise within eps; the clean ones are the exact first hits
        # (both Moller-Trumbore in float64 on coordinates of size R).
        assert np.abs(np.array(env.readings) - dist).max() <= env.eps * (1 + 1e-9)
        clean = [env._clean_reading(a) for a in env.chosen]
        np.testing.assert_allclose(clean, dist, rtol=0, atol=1e-9 * R)
        # The observed offsets are the readings minus the nominal ones, over sigma.
        F = obs["candidates"].reshape(env.max_candidates, SPATIAL_FEATURES + 1)
        nominal = np.linalg.norm(c.contacts[j] - c.starts[j], axis=1)
        offsets = (np.array(env.readings) - nominal) / env.sigma
        np.testing.assert_allclose(F[env.chosen, -1], np.clip(offsets, -10, 10), atol=1e-5)
        assert (F[env.chosen, 12] == 1).all()
    env.close()


def test_active_planner_cover_then_stop_is_consistent_and_within_the_certificate():
    env = gym.make(ACTIVE, parts=["l-bracket", "block-pocket", "tetrahedron"])
    u = env.unwrapped
    policy = PlannerGreedyPolicy("greedy")
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        policy.reset(env)
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(policy(env, obs, info))
            done = term or trunc
        assert term and info["consistent"] and info["probes_used"] == len(policy.cover)
        G = u.episode.gradients[u.chosen]
        assert info["gamma"] == pytest.approx(_gamma_oracle(G, u.eps), rel=1e-9)
        assert info["gamma"] <= u.episode.target * (1 + 1e-9)
        # Every consistent estimate is within the finite-sigma certificate of the truth.
        assert info["gamma"] <= info["gamma_certified"] < 1.5 * info["gamma"]
        R = u.episode.part.radius
        d = (info["estimated_pose"] - info["true_pose"]) * [1, 1, 1, R, R, R]
        assert info["error"] == pytest.approx(float(np.linalg.norm(d)), rel=1e-12)
        assert info["error"] <= info["gamma_certified"]
        assert r == pytest.approx(-info["error"] / u.episode.problem.gamma_all)
        est = np.clip(info["estimated_pose"] * [1, 1, 1, R, R, R] / u.sigma, -10, 10)
        np.testing.assert_allclose(obs["global"][2:], est, rtol=1e-6, atol=1e-7)
    env.close()


def test_active_stopping_blind_costs_the_nominal_pose_error():
    env = SpatialActiveProbingEnv(parts=["tetrahedron"])
    obs, info = env.reset(seed=0)
    for a in range(5):  # five readings: still below six degrees of freedom
        obs, r, term, trunc, info = env.step(a)
        assert not (term or trunc) and (obs["global"][2:] == 0).all()
    obs, r, term, trunc, info = env.step(env.stop_action)
    assert term and info["consistent"] is None and info["gamma_certified"] == math.inf
    R = env.episode.part.radius
    err = float(np.linalg.norm(info["true_pose"] * [1, 1, 1, R, R, R]))
    assert 0 < err <= env.sigma * (1 + 1e-12)
    assert info["error"] == pytest.approx(err)
    assert r == pytest.approx(-err / env.episode.problem.gamma_all)
    env.close()


def test_active_budget_truncates_and_pays_the_final_reward():
    env = SpatialActiveProbingEnv(parts=["l-bracket"], budget=6)
    env.reset(seed=1)
    for a in range(5):
        assert env.step(a)[3] is False
    *_, term, trunc, info = env.step(5)
    assert trunc and not term and np.isfinite(info["error"]) and "gamma_certified" in info
    env.close()


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_arguments(), _ACTIONS, st.integers(0, 2**16))
def test_active_observations_stay_in_the_space(kwargs, actions, seed):
    _check_inside(SpatialActiveProbingEnv, kwargs, actions, seed)


def test_a_pybullet_data_part_by_its_path_plans_to_its_target():
    import pybullet_data

    path = Path(pybullet_data.getDataPath()) / "differential" / "diff_carrier.stl"
    env = SpatialProbePlacementEnv(parts=[str(path)], sigma=0.5)  # millimetres
    rows = evaluate(env, PlannerGreedyPolicy("greedy"), episodes=2, seed=0)
    assert all(r["success"] and r["part"] == "diff_carrier" for r in rows)
    assert all(6 <= r["probes"] <= env.budget for r in rows)
    # Kept slivers close the surface; no candidate targets one.
    mesh = env.episode.part
    assert mesh.degenerate.any()
    assert not mesh.degenerate[env.episode.cands.faces].any()
    env.close()
