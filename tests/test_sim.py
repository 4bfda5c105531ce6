"""Headless pybullet tests: readings, the Gamma bound, tightness, flags, resumption."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planner import Part, plan
from planner.estimate import ReadingModel, estimate, pose_error
from planner.raycast import first_hit, sample_ball
from sim.beams import Beams, NoiseModel
from sim.campaign import read_trials, run_campaign
from sim.scene import MAX_RAYS_PER_BATCH, Scene
from sim.trial import TrialRunner


@pytest.fixture(scope="module")
def strategies():
    return {
        n: plan(Part.builtin(n), 0.3, 0.025) for n in ("rectangle", "l-bracket", "t-slot", "star")
    }


@pytest.mark.parametrize("name", ["rectangle", "l-bracket", "t-slot", "star"])
def test_pybullet_readings_match_the_exact_model(strategies, name, rng):
    s = strategies[name]
    model = ReadingModel.of(s)
    beams = Beams.of(s)
    with Scene(s.part) as scene:
        for o in sample_ball(rng, 40, s.sigma, s.part.radius):
            scene.set_pose(o)
            r = beams.read(scene)
            assert_allclose(r, model.readings(o), rtol=0, atol=1e-9 * s.part.radius)
            # And against an independent exact ray cast of the displaced outline.
            t, _ = first_hit(s.part.transformed(o), beams.starts, beams.dirs)
            assert_allclose(r, t, rtol=0, atol=1e-9 * s.part.radius)


def test_binary_beams_agree_within_bullet_edge_tolerance(strategies, rng):
    s = strategies["l-bracket"]
    model = ReadingModel.of(s)
    beams = Beams.of(s)
    with Scene(s.part) as scene:
        for o in sample_ball(rng, 10, s.sigma, s.part.radius):
            scene.set_pose(o)
            # Bullet accepts triangle hits up to ~1e-4 of the triangle size past its edges.
            assert_allclose(
                beams.read(scene, "binary"), model.readings(o), atol=1e-4 * s.part.radius
            )


def test_pose_round_trip_and_close_twice():
    scene = Scene(Part.builtin("star"))
    other = Scene(Part.builtin("rectangle"))
    scene.set_pose([0.2, -0.1, 0.01])
    other.set_pose([0.0, 0.0, 0.0])
    assert_allclose(scene.pose(), [0.2, -0.1, 0.01], atol=1e-12)
    assert_allclose(other.pose(), [0, 0, 0], atol=1e-12)
    scene.close()
    scene.close()
    other.close()


def test_ray_batches_straddle_the_pybullet_limit():
    with Scene(Part.builtin("rectangle")) as scene:
        k = MAX_RAYS_PER_BATCH + 1  # 16384 rays: one batch would silently return nothing
        froms = np.column_stack([np.full(k, -10.0), np.linspace(1, 24, k), np.full(k, 1.0)])
        tos = froms + [60.0, 0, 0]
        frac, ids = scene.ray_test(froms, tos)
        assert (ids == scene.part_id).all()
        assert_allclose(frac * 60.0, 10.0, atol=1e-9)


def test_missing_readings_are_nan_and_estimated_around(strategies, rng):
    s = strategies["star"]
    model = ReadingModel.of(s)
    o = sample_ball(rng, 1, s.sigma, s.part.radius)[0]
    r = model.readings(o) + rng.uniform(-s.eps, s.eps, s.count)
    r[0] = np.nan
    est = estimate(model, r, s.eps)
    assert not est.used[0] and np.isnan(est.residuals[0])
    assert est.gamma >= s.gamma  # fewer probes, larger bound
    noise = NoiseModel(s.eps, dropout=0.999)
    assert np.isnan(noise.apply(np.ones(50), rng)).sum() > 40


@pytest.mark.parametrize("method", ["minimax", "lsq", "nonlinear"])
def test_estimators_recover_noise_free_poses(strategies, method, rng):
    s = strategies["l-bracket"]
    model = ReadingModel.of(s)
    for o in sample_ball(rng, 5, s.sigma, s.part.radius):
        est = estimate(model, model.readings(o), s.eps, method=method)
        tol = 1e-8 if method != "lsq" else 0.2 * s.sigma  # lsq is linearized
        assert pose_error(est.pose, o, s.part.radius) < tol * s.part.radius


def test_zero_violations_over_2000_trials_on_several_parts(strategies, tmp_path):
    total = 0
    for name in ("l-bracket", "t-slot", "star"):
        summary = run_campaign(
            strategies[name], 700, tmp_path / name, seed=1, workers=2, progress=False
        )
        assert summary["violations"] == 0, summary
        assert summary["inconsistent"] == 0
        assert summary["max_bound_factor"] < 1.2  # the derived slack is a few percent
        assert summary["max_model_gap"] < 1e-9 * strategies[name].part.radius
        total += summary["trials"]
    assert total >= 2000


def test_the_bound_is_tight_at_the_witness(strategies):
    """Readings that nominal and the witness both explain: an estimate Gamma away is valid."""
    s = strategies["l-bracket"]
    model = ReadingModel.of(s)
    w = s.witness()
    nominal = model.readings(np.zeros(3))
    readings = nominal + w.reading_offsets
    assert np.abs(nominal - readings).max() <= s.eps * (1 + 1e-9)
    # The exact model departs from the linear one only at second order at the witness.
    second_order = np.abs(model.readings(w.displacement) - nominal - s.gradients @ w.weighted).max()
    assert second_order < 0.05 * s.eps
    assert np.abs(model.readings(w.displacement) - readings).max() <= s.eps + second_order
    # So an estimator reporting the witness pose is consistent, and it is Gamma from the truth.
    assert pose_error(w.displacement, np.zeros(3), s.part.radius) == pytest.approx(
        s.gamma, rel=1e-9
    )
    # Driven from either side, the minimax estimate stays consistent and within the bound.
    for truth in (np.zeros(3), w.displacement):
        est = estimate(model, readings, s.eps * (1 + second_order / s.eps))
        assert est.consistent
        assert pose_error(est.pose, truth, s.part.radius) <= s.gamma * 1.1


def test_bumped_part_is_flagged_inconsistent(strategies, rng):
    s = strategies["l-bracket"]
    runner = TrialRunner(s, NoiseModel(s.eps))
    try:
        bumped = runner.run(0, rng, pose=[3 * s.sigma, -2 * s.sigma, 0.0])
        assert not bumped.consistent
        fine = runner.run(1, rng)
        assert fine.consistent
    finally:
        runner.close()


def test_interrupted_campaign_resumes_to_the_same_results(strategies, tmp_path):
    s = strategies["rectangle"]
    full = tmp_path / "full"
    run_campaign(s, 120, full, seed=7, progress=False, chunk=10)
    part = tmp_path / "part"
    run_campaign(s, 120, part, seed=7, progress=False, chunk=10)
    lines = (part / "trials.csv").read_text().splitlines(keepends=True)
    (part / "trials.csv").write_text("".join(lines[:50]) + lines[50][:17])  # killed mid-line
    run_campaign(s, 120, part, seed=7, workers=2, progress=False, chunk=10)
    a = sorted(read_trials(full / "trials.csv"), key=lambda r: r["trial"])
    b = sorted(read_trials(part / "trials.csv"), key=lambda r: r["trial"])
    assert [r["trial"] for r in b] == list(range(120))
    assert a == b


def test_trials_csv_columns(strategies, tmp_path):
    run_campaign(strategies["rectangle"], 5, tmp_path, progress=False)
    with (tmp_path / "trials.csv").open() as f:
        header = next(csv.reader(f))
    for col in [
        "trial",
        "x_true",
        "y_true",
        "theta_true",
        "x_est",
        "y_est",
        "theta_est",
        "error",
        "gamma",
        "ratio",
        "consistent",
    ]:
        assert col in header


def test_validate_cli_writes_outputs_and_rejects_bad_input(tmp_path, capsys):
    from planner.cli import main

    out = tmp_path / "v"
    assert main(["validate", "rectangle", "--trials", "30", "--out", str(out)]) == 0
    for f in ("plan.json", "trials.csv", "summary.json", "ratio_hist.png", "plan.png"):
        assert (out / f).exists()
    capsys.readouterr()
    assert main(["validate", "rectangle", "--trials", "0", "--out", str(tmp_path / "z")]) == 2
    assert (
        main(["validate", "star", "--plan", str(out / "plan.json"), "--out", str(tmp_path / "y")])
        == 2
    )
    err = capsys.readouterr().err
    assert "trials" in err and "made for part" in err


def test_dask_executor_gives_the_same_results_as_local(strategies, tmp_path):
    pytest.importorskip("distributed")
    s = strategies["star"]
    run_campaign(s, 60, tmp_path / "local", seed=3, workers=2, progress=False, chunk=7)
    run_campaign(
        s, 60, tmp_path / "dask", seed=3, workers=2, progress=False, chunk=11, executor="dask"
    )
    a = sorted(read_trials(tmp_path / "local" / "trials.csv"), key=lambda r: r["trial"])
    b = sorted(read_trials(tmp_path / "dask" / "trials.csv"), key=lambda r: r["trial"])
    assert a == b and len(a) == 60


def test_unreachable_dask_address_is_one_line_exit_2(tmp_path, capsys):
    pytest.importorskip("distributed")
    from planner.cli import main

    argv = [
        "validate",
        "rectangle",
        "--trials",
        "5",
        "--executor",
        "dask",
        "--dask-address",
        "tcp://127.0.0.1:9",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler" in err and err.count("\n") == 1


SCAN_LINES = {
    # part: (start, direction, crossings of the nominal outline)
    "rectangle": ((-30.0, 12.0), (1.0, 0.0), 2),
    "l-bracket": ((-19.0, 38.0), (0.8, -0.6), 4),  # through both arms
    "star": ((-60.0, -15.0), (1.0, 0.0), 4),  # through both lower arms, not the body
}


@pytest.mark.parametrize("name", sorted(SCAN_LINES))
def test_scanning_beams_report_every_entry_and_exit(name, rng):
    import shapely

    part = Part.builtin(name)
    start, direction, count = SCAN_LINES[name]
    s0, d = np.array(start), np.array(direction)
    travel = 8 * part.radius
    o = sample_ball(rng, 1, 0.2, part.radius)[0]
    with Scene(part) as scene:
        scene.set_pose(o)
        (changes,) = Beams(s0[None], d[None], travel).read_crossings(scene)
    line = shapely.LineString([s0, s0 + d * travel])
    pts = shapely.get_coordinates(
        shapely.intersection(shapely.Polygon(part.transformed(o)).boundary, line)
    )
    want = np.sort(np.linalg.norm(pts - s0, axis=1))
    assert len(changes) == len(want) == count
    assert_allclose(changes, want, atol=1e-6 * part.radius)


def test_settled_poses_from_a_feeder_drop_keep_the_bound(strategies, tmp_path):
    from sim.settle import convex_pieces

    s = strategies["l-bracket"]
    pieces = convex_pieces(s.part)
    import shapely

    assert sum(shapely.Polygon(p).area for p in pieces) == pytest.approx(s.part.area, rel=1e-9)
    assert all(
        shapely.Polygon(p).convex_hull.area <= shapely.Polygon(p).area * (1 + 1e-9) for p in pieces
    )
    summary = run_campaign(s, 24, tmp_path, seed=2, progress=False, chunk=8, pose="settle")
    rows = read_trials(tmp_path / "trials.csv")
    radius = s.part.radius
    for r in rows:
        w = np.array([r["x_true"], r["y_true"], radius * r["theta_true"]])
        assert np.linalg.norm(w) <= s.sigma * (1 + 1e-12)
    assert summary["violations"] == 0 and summary["inconsistent"] == 0
    assert summary["pose"] == "settle"
    # Settling is not uniform: the drop leaves some poses away from the nominal.
    assert max(abs(r["x_true"]) + abs(r["y_true"]) for r in rows) > 0.05 * s.sigma


def test_resuming_with_other_settings_is_refused(strategies, tmp_path):
    s = strategies["rectangle"]
    run_campaign(s, 5, tmp_path, seed=1, progress=False)
    with pytest.raises(ValueError, match="other seed"):
        run_campaign(s, 10, tmp_path, seed=2, progress=False)
    with pytest.raises(ValueError, match="other noise"):
        run_campaign(s, 10, tmp_path, seed=1, progress=False, noise=NoiseModel(s.eps, "gaussian"))
    assert run_campaign(s, 10, tmp_path, seed=1, progress=False)["trials"] == 10


def test_grid_runs_every_cell_and_rejects_bad_configs(tmp_path):
    from sim.grid import load_config, run_grid

    cfg = {
        "out": str(tmp_path),
        "trials": 12,
        "parts": ["rectangle", "star"],
        "sigma": 0.3,
        "noise": ["uniform", "gaussian"],
    }
    rows = run_grid(cfg, progress=False)
    assert len(rows) == 4 and all(r["violations"] == 0 and r["trials"] == 12 for r in rows)
    assert (tmp_path / "campaigns.csv").exists() and (tmp_path / "error_vs_gamma_all.png").exists()
    # Resuming the grid re-reads the finished cells instead of redoing them.
    assert [r["trials"] for r in run_grid(cfg, progress=False)] == [12] * 4
    for bad, message in [
        ({"bogus": 1}, "unknown setting"),
        ({"trials": 0}, "trials"),
        ({"noise": ["loud"]}, "noise"),
        ({"parts": []}, "empty"),
    ]:
        with pytest.raises(ValueError, match=message):
            load_config(bad)


def test_a_killed_validate_resumes_to_the_uninterrupted_results(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    argv = [
        sys.executable,
        "-m",
        "planner.cli",
        "validate",
        "star",
        "--trials",
        "3000",
        "--seed",
        "4",
    ]
    full = tmp_path / "full"
    subprocess.run([*argv, "--out", str(full)], check=True, capture_output=True)
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [*argv, "--out", str(cut)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    csv_path = cut / "trials.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if csv_path.exists() and csv_path.read_text().count("\n") > 200:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done_before = len(read_trials(csv_path))
    assert 0 < done_before < 3000, "the run was not interrupted mid-way"
    subprocess.run([*argv, "--out", str(cut)], check=True, capture_output=True)
    a = sorted(read_trials(full / "trials.csv"), key=lambda r: r["trial"])
    b = sorted(read_trials(csv_path), key=lambda r: r["trial"])
    assert a == b and len(b) == 3000


def test_chebyshev_fit_with_three_readings_is_exact():
    from planner.estimate import _chebyshev_vertices

    J = np.array([[1.0, 0, 0], [0, 1, 0], [0.3, 0.2, 1]])
    b = np.array([0.1, -0.2, 0.05])
    assert_allclose(J @ _chebyshev_vertices(J, b), b, atol=1e-15)
