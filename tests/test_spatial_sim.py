"""Spatial plans in pybullet (issue 14): readings, trials, campaigns, the command line.

Readings are checked against exact ray casting of the displaced mesh
(:func:`planner.testing.first_hits`, Moller-Trumbore over every triangle), which
shares no code with the scene, the beams or the planner's reading model.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner.core.displacement import norm_values
from planner.core.pose import SPATIAL_POSE
from planner.spatial.mesh import Mesh
from planner.spatial.strategy import SpatialStrategy, plan_mesh
from planner.testing import first_hits
from probe_cli import main
from sim.campaigns.campaign import run_campaign
from sim.campaigns.executors import trial_rngs
from sim.campaigns.integrity import simulate_kill
from sim.campaigns.records import read_block
from sim.campaigns.rows import trial_fields
from sim.campaigns.trial import TrialRunner, uniform_poses
from sim.physics.beams import NoiseModel
from sim.physics.mesh_scene import MeshScene
from sim.physics.spatial_beams import SpatialBeams

ROOT = Path(__file__).resolve().parents[1]
#: The columns of a spatial plan's trials.csv.
SPATIAL_FIELDS = trial_fields(SPATIAL_POSE)
#: The columns issue 14 asks for, first and in this order.
ISSUE_COLUMNS = (
    "trial, x_true, y_true, z_true, rx_true, ry_true, rz_true, x_est, y_est, z_est, "
    "rx_est, ry_est, rz_est, error, gamma, ratio, consistent"
).split(", ")


@pytest.fixture(scope="module")
def block():
    return plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")


def _weights(mesh) -> np.ndarray:
    R = mesh.radius
    return np.array([1.0, 1.0, 1.0, R, R, R])


def _oracle(mesh, beams: SpatialBeams, poses: np.ndarray) -> np.ndarray:
    out = np.empty((len(poses), len(beams)))
    for i, o in enumerate(poses):
        d, _ = first_hits(mesh.transformed(o), mesh.faces, beams.starts, beams.dirs)
        out[i] = np.where(d <= beams.travel, d, np.nan)
    return out


def _tolerance(beams: SpatialBeams) -> float:
    # pybullet returns a hit fraction of the ray in double precision: a few ulps of the
    # longest travel, far below eps.
    return 64 * np.finfo(float).eps * float(beams.travel.max())


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_pybullet_reads_what_exact_ray_casting_reads(block, norm):
    beams = SpatialBeams.of(block)
    rngs = trial_rngs(5, range(40))
    # The plan is valid over its 2-norm ball, which holds the inf-ball of radius
    # sigma / sqrt(6) and the 1-ball of radius sigma.
    radius = block.sigma / np.sqrt(6) if norm == "inf" else block.sigma
    poses = uniform_poses(rngs, radius, block.part.radius, norm, SPATIAL_POSE)
    with MeshScene(block.part) as scene:
        got = beams.read_many(scene, poses)
    want = _oracle(block.part, beams, poses)
    assert np.isfinite(want).all()  # every probe meets the part at every pose of the ball
    assert np.abs(got - want).max() <= _tolerance(beams)


def test_moving_the_beams_reads_what_moving_the_part_reads(block):
    beams = SpatialBeams.of(block)
    poses = uniform_poses(
        trial_rngs(1, range(5)), block.sigma, block.part.radius, pose=SPATIAL_POSE
    )
    with MeshScene(block.part) as scene:
        batched = beams.read_many(scene, poses)
        one_by_one = []
        for o in poses:
            scene.set_pose(o)
            assert np.allclose(scene.pose(), o, rtol=0, atol=1e-12)
            one_by_one.append(beams.read(scene))
    assert np.abs(batched - np.array(one_by_one)).max() <= _tolerance(beams)


def test_a_concave_pocket_is_read_as_a_pocket_not_its_hull():
    mesh = Mesh.builtin("block-pocket")
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    # Vertical rays over a grid of the top: where the hull would stop every ray at the
    # top face, the pocket lets some of them in deeper.
    xs, ys = np.meshgrid(np.linspace(lo[0], hi[0], 15)[1:-1], np.linspace(lo[1], hi[1], 15)[1:-1])
    starts = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, hi[2] + 5.0)])
    dirs = np.tile([0.0, 0.0, -1.0], (len(starts), 1))
    beams = SpatialBeams(starts, dirs, hi[2] - lo[2] + 10.0)
    with MeshScene(mesh) as scene:
        got = beams.read_many(scene, np.zeros((1, 6)))[0]
    want = _oracle(mesh, beams, np.zeros((1, 6)))[0]
    assert np.nanmax(want) > 5.0 + 1e-6 * mesh.radius  # the oracle sees the pocket
    assert np.allclose(got, want, rtol=0, atol=_tolerance(beams), equal_nan=True)


def test_crossings_enter_and_leave_where_the_oracle_does(block):
    mesh = block.part
    c = mesh.centroid
    beams = SpatialBeams([c - [3 * mesh.radius, 0.0, 0.0]], [[1.0, 0.0, 0.0]], 6 * mesh.radius)
    with MeshScene(mesh) as scene:
        crossings = beams.read_crossings(scene)[0]
    d, _ = first_hits(mesh.vertices, mesh.faces, beams.starts, beams.dirs)
    assert len(crossings) >= 2 and len(crossings) % 2 == 0  # a closed body: in, out
    assert abs(crossings[0] - d[0]) <= _tolerance(beams)


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_uniform_poses_fill_the_6d_ball(norm):
    R, sigma, n = 12.0, 0.5, 4000
    w = uniform_poses(trial_rngs(0, range(n)), sigma, R, norm, SPATIAL_POSE) * [1, 1, 1, R, R, R]
    size = norm_values(w, norm)
    assert size.max() <= sigma * (1 + 1e-12)
    # Uniform in a 6-D ball: the fraction within half the radius is 2^-6 in every norm.
    inner = float((size <= sigma / 2).mean())
    p = 2.0**-6
    assert abs(inner - p) <= 5 * np.sqrt(p * (1 - p) / n)


def test_trials_hold_the_certified_bound_and_rederive_their_errors(block):
    runner = TrialRunner(block, NoiseModel(block.eps))
    try:
        b = runner.run_block(list(range(64)), trial_rngs(0, range(64)))
    finally:
        runner.close()
    assert b.fields == SPATIAL_FIELDS and len(b) == 64
    true = np.stack([b[f"{k}_true"] for k in ("x", "y", "z", "rx", "ry", "rz")], axis=1)
    est = np.stack([b[f"{k}_est"] for k in ("x", "y", "z", "rx", "ry", "rz")], axis=1)
    errors = norm_values((est - true) * _weights(block.part), block.norm)
    assert np.allclose(errors, b["error"], rtol=1e-12, atol=0)
    assert b["consistent"].all() and not b["violation"].any()
    assert (b["error"] <= block.gamma_certified).all()
    assert (b["gamma"] == block.gamma).all() and (
        b["gamma_certified"] == block.gamma_certified
    ).all()
    # pybullet's readings are the exact model's (the column is their largest gap).
    assert b["model_gap"].max() <= 1e-9 * block.eps


def test_the_numpy_engine_gives_the_pybullet_rows(block):
    rows = {}
    for engine in ("pybullet", "model"):
        runner = TrialRunner(block, NoiseModel(block.eps), engine=engine)
        try:
            rows[engine] = runner.run_block([0, 1, 2], trial_rngs(4, range(3)))
        finally:
            runner.close()
    for k in ("x_true", "rz_true", "error"):
        assert np.allclose(rows["pybullet"][k], rows["model"][k], rtol=1e-9, atol=1e-12)


def test_a_bumped_part_is_flagged(block):
    """A part knocked half a sigma outside the ball (tilted 1.5 sigma / R about each axis,
    both ways): every beam still meets it, no pose of the ball explains the readings, and
    the estimate, which stays in the ball, breaks the certified bound."""
    runner = TrialRunner(block, NoiseModel(block.eps))
    bumped = np.zeros((6, 6))
    for i in range(6):
        bumped[i, 3 + i % 3] = (1.5 if i < 3 else -1.5) * block.sigma / block.part.radius
    try:
        assert not np.isnan(runner.readings(bumped)).any()
        b = runner.run_block(list(range(6)), trial_rngs(0, range(6)), poses=bumped)
    finally:
        runner.close()
    assert not b["consistent"].any() and (b["missing"] == 0).all()
    assert b["violation"].all()  # whatever the cause, the error breaks the bound
    assert (b["error"] >= 0.5 * block.sigma - block.gamma_certified).all()


def test_settled_poses_rest_on_the_face_the_plan_was_made_on(block):
    runner = TrialRunner(block, NoiseModel(block.eps), pose="settle")
    try:
        b = runner.run_block(list(range(6)), trial_rngs(2, range(6)))
    finally:
        runner.close()
    R = block.part.radius
    o = np.stack([b[f"{k}_true"] for k in ("x", "y", "z", "rx", "ry", "rz")], axis=1)
    w = o * _weights(block.part)
    assert (norm_values(w, block.norm) <= block.sigma).all()
    # Slid and spun on the table (x, y, rz) but resting as planned: z, rx, ry stay at
    # the contact margin (1e-6 R), far below sigma.
    assert np.abs(w[:, [2, 3, 4]]).max() <= 1e-5 * R
    assert np.abs(w[:, [0, 1, 5]]).max() > 1e-2 * block.sigma
    assert not b["violation"].any()


def test_settle_refuses_a_part_that_does_not_rest_at_its_nominal_pose():
    import trimesh

    from sim.physics.spatial_settle import MeshSettler

    box = trimesh.creation.box([10.0, 10.0, 40.0])
    box.apply_transform(trimesh.transformations.rotation_matrix(0.6, [1, 0, 0]))
    with MeshSettler(Mesh(box.vertices, box.faces, name="tilted")) as settler:
        with pytest.raises(ValueError, match="not a resting pose"):
            settler.settled_pose(np.random.default_rng(0), 0.5, tries=3)


def test_campaign_columns_summary_and_resume(block, tmp_path):
    out = tmp_path / "run"
    s = run_campaign(block, 40, out, seed=3, progress=False, chunk=16)
    header = (out / "trials.csv").read_text().splitlines()[0].split(",")
    assert header[: len(ISSUE_COLUMNS)] == ISSUE_COLUMNS and header == SPATIAL_FIELDS
    assert s["dim"] == 3 and s["trials"] == 40 and s["violations"] == 0
    assert "triangles" in s["mesh_note"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(s))
    whole = read_block(out / "trials.csv")
    # Kill it mid-row: keep 25 rows and half of the 26th; the rerun ends the same.
    lines = (out / "trials.csv").read_bytes().split(b"\r\n")
    torn = b"\r\n".join(lines[:26]) + b"\r\n" + lines[26][:20]
    simulate_kill(out, len(torn))  # the file cut there, campaign.json as a kill leaves it
    again = run_campaign(block, 40, out, seed=3, progress=False, chunk=16)
    assert again["violations"] == s["violations"] and again["max_ratio"] == s["max_ratio"]
    resumed = read_block(out / "trials.csv")
    for k in SPATIAL_FIELDS:
        assert np.array_equal(resumed[k], whole[k], equal_nan=True), k
    with pytest.raises(ValueError, match="seed"):
        run_campaign(block, 40, out, seed=4, progress=False)


@pytest.mark.parametrize("executor", ["local", pytest.param("dask", marks=pytest.mark.slow)])
def test_rows_do_not_depend_on_workers_or_executor(block, tmp_path, executor):
    if executor == "dask":
        import distributed  # noqa: F401  (declared in [test])
    one = run_campaign(block, 24, tmp_path / "one", seed=1, progress=False, chunk=8)
    two = run_campaign(
        block, 24, tmp_path / "two", seed=1, progress=False, chunk=8, workers=2, executor=executor
    )
    assert one["violations"] == two["violations"] == 0
    a, b = read_block(tmp_path / "one" / "trials.csv"), read_block(tmp_path / "two" / "trials.csv")
    for k in SPATIAL_FIELDS:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_a_planar_directory_is_not_resumed_with_a_spatial_plan(block, tmp_path):
    from planner import Part, plan

    out = tmp_path / "run"
    run_campaign(plan(Part.builtin("rectangle"), 0.3, 0.025), 5, out, progress=False)
    with pytest.raises(ValueError, match="use another --out"):
        run_campaign(block, 5, out, progress=False)


def test_spatial_plans_refuse_planar_only_modes(block, tmp_path):
    with pytest.raises(ValueError, match="use swept"):
        run_campaign(block, 5, tmp_path / "a", mode="binary", progress=False)


def test_the_adversary_reaches_gamma_in_6d_within_the_certificate(block):
    # The thesis's adversary along the 6-D witness: readings within eps of pybullet's,
    # an estimate that explains them as far from the truth as S allows.
    runner = TrialRunner(block, NoiseModel(block.eps, "adversarial"))
    try:
        b = runner.run_block(list(range(40)), trial_rngs(0, range(40)))
    finally:
        runner.close()
    assert b["consistent"].all() and not b["violation"].any()
    assert (b["error"] <= block.gamma_certified).all()
    # Tight: near the ball's centre the whole witness fits (error = Gamma).
    assert b["error"].max() >= 0.95 * block.gamma


def _cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "probe_cli", "validate", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


@pytest.mark.slow
def test_cli_exit_codes(block, tmp_path):
    plan = tmp_path / "block.json"
    block.save(plan)
    ok = _cli("--plan", str(plan), "--trials", "20", "--out", str(tmp_path / "ok"))
    assert ok.returncode == 0, ok.stderr
    s = json.loads((tmp_path / "ok" / "summary.json").read_text())
    assert s["dim"] == 3 and s["violations"] == 0 and s["trials"] == 20
    # A bias of 4 eps on every reading is outside the noise model: caught, exit 1.
    bias = _cli(
        "mesh:block-pocket",
        "--method",
        "greedy",
        "--bias",
        str(4 * block.eps),
        "--trials",
        "20",
        "--out",
        str(tmp_path / "bias"),
    )
    assert bias.returncode == 1, bias.stderr
    s = json.loads((tmp_path / "bias" / "summary.json").read_text())
    assert s["violations"] > 0 and s["outside_noise_model"] == 20
    bad = _cli("--plan", str(plan), "--mode", "binary", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "swept" in bad.stderr
    other = _cli("mesh:tetrahedron", "--plan", str(plan), "--out", str(tmp_path / "o"))
    assert other.returncode == 2 and "the plan was made for mesh" in other.stderr


def test_cli_in_process_reads_a_plan_without_its_part(block, tmp_path, capsys):
    plan = tmp_path / "block.json"
    block.save(plan)
    assert (
        main(["validate", "--plan", str(plan), "--trials", "8", "--out", str(tmp_path / "v")]) == 0
    )
    assert SpatialStrategy.load(tmp_path / "v" / "plan.json").count == block.count
    assert (tmp_path / "v" / "ratio_hist.png").exists()
