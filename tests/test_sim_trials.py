"""Trials: estimators on noise-free readings, the Gamma bound, its tightness, flags, blocks."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from planner import Part, plan
from planner.core.displacement import gamma
from planner.estimation.estimate import estimate, linearization_factor, pose_error
from planner.planar.arc_model import reading_model_of
from planner.raycast import sample_ball
from sim.campaigns.campaign import read_trials, run_campaign
from sim.campaigns.executors import trial_rngs
from sim.campaigns.trial import TrialBlock, TrialRunner
from sim.errors import SimError
from sim.physics.beams import NoiseModel


@pytest.fixture(scope="module")
def strategies():
    return {
        n: plan(Part.builtin(n), 0.3, 0.025) for n in ("rectangle", "l-bracket", "t-slot", "star")
    }


def test_missing_readings_are_nan_and_estimated_around(strategies, rng):
    s = strategies["star"]
    model = reading_model_of(s)
    o = sample_ball(rng, 1, s.sigma, s.part.radius)[0]
    r = model.readings(o) + rng.uniform(-s.eps, s.eps, s.count)
    r[0] = np.nan
    est = estimate(model, r, s.eps)
    assert not est.used[0] and np.isnan(est.residuals[0])
    assert est.gamma >= s.gamma  # fewer probes, larger bound


@pytest.mark.parametrize("method", ["minimax", "nonlinear"])
def test_exact_estimators_recover_noise_free_poses(strategies, method, rng):
    s = strategies["l-bracket"]
    model = reading_model_of(s)
    for o in sample_ball(rng, 5, s.sigma, s.part.radius):
        est = estimate(model, model.readings(o), s.eps, method=method)
        assert pose_error(est.pose, o, s.part.radius) < 1e-8 * s.gamma


def test_linearized_lsq_errs_only_by_the_models_second_order(strategies, rng):
    """One linear least-squares step from nominal: its error is pinv(G) times what the
    exact readings depart from the linear model, a small fraction of Gamma."""
    s = strategies["l-bracket"]
    model = reading_model_of(s)
    R = s.part.radius
    G0 = model.weighted_jacobian(np.zeros(3))
    for o in sample_ball(rng, 20, s.sigma, R):
        readings = model.readings(o)
        second_order = readings - model.readings(np.zeros(3)) - G0 @ (o * [1.0, 1.0, R])
        predicted = float(np.linalg.norm(np.linalg.pinv(G0) @ second_order))
        assert predicted < 0.05 * s.gamma
        est = estimate(model, readings, s.eps, method="lsq")
        assert pose_error(est.pose, o, R) <= predicted * (1 + 1e-6) + 1e-12 * R


def test_the_bound_is_tight_at_the_witness(strategies):
    """Readings that nominal and the witness both explain: an estimate Gamma away is valid,
    and the estimator's answer is within the bound from either truth."""
    s = strategies["l-bracket"]
    model = reading_model_of(s)
    R = s.part.radius
    w = s.witness()
    nominal = model.readings(np.zeros(3))
    readings = nominal + w.reading_offsets
    assert np.abs(nominal - readings).max() <= s.eps * (1 + 1e-9)
    # The exact model departs from the linear one only at second order at the witness.
    exact = model.readings(w.displacement)
    second_order = np.abs(exact - nominal - s.gradients @ w.weighted).max()
    assert second_order < 0.05 * s.eps
    slack = second_order + 1e-12 * R  # and the last bits of floating point
    assert np.abs(exact - readings).max() <= s.eps + slack
    # Lower side: the witness explains the readings and is Gamma from the nominal truth,
    # so a consistent estimate can be that far off: no bound below Gamma could hold.
    reach = pose_error(w.displacement, np.zeros(3), R)
    assert reach == pytest.approx(s.gamma, rel=1e-9)
    gamma_w = gamma(model.weighted_jacobian(w.displacement), s.eps, s.norm)
    factor = linearization_factor(model, w.displacement, gamma_w, s.eps, s.norm, s.sigma + gamma_w)
    # Gamma at the witness differs from Gamma at nominal by the gradients' first-order change.
    assert 1 - 2 * slack / s.eps <= reach / gamma_w <= factor
    # Upper side: driven from either truth, the estimate is consistent and within f Gamma.
    eps = s.eps + slack
    est = estimate(model, readings, eps)
    assert est.consistent
    f = linearization_factor(model, est.pose, est.gamma, eps, s.norm, s.sigma + est.gamma)
    errors = [pose_error(est.pose, truth, R) for truth in (np.zeros(3), w.displacement)]
    assert max(errors) <= f * est.gamma


def test_zero_violations_over_2000_trials_on_several_parts(strategies, tmp_path):
    total = 0
    for name in ("l-bracket", "t-slot", "star"):
        summary = run_campaign(
            strategies[name], 700, tmp_path / name, seed=1, workers=2, progress=False
        )
        assert summary["violations"] == 0, summary
        assert summary["inconsistent"] == 0
        s = strategies[name]
        assert summary["certified"] and summary["gamma_certified"] == s.gamma_certified
        assert summary["gamma_certified"] <= 1.1 * s.gamma  # the exact model adds little
        assert summary["max_model_gap"] < 1e-9 * s.part.radius
        # The uniform noise spreads the errors: the bound is approached, not just obeyed.
        assert 0.2 < summary["max_certified_ratio"] <= 1.0
        assert summary["outside_noise_model"] == 0 and summary["unbounded"] == 0
        total += summary["trials"]
    assert total >= 2000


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


def test_a_trial_does_not_depend_on_its_block(strategies):
    """Trial i's row is the same run alone or among others (pose, readings, estimate)."""
    s = strategies["star"]
    runner = TrialRunner(s, NoiseModel(s.eps))
    try:
        together = runner.run_block(list(range(12)), trial_rngs(5, range(12)))
        alone = [runner.run_block([i], trial_rngs(5, [i])) for i in (0, 7, 11)]
    finally:
        runner.close()
    for i, b in zip((0, 7, 11), alone, strict=True):
        for key in ("x_true", "y_true", "theta_true", "consistent", "violation", "missing"):
            assert b[key].tolist() == together[key][[i]].tolist(), key
        for key in ("x_est", "y_est", "theta_est", "error", "gamma"):
            assert_allclose(b[key], together[key][[i]], rtol=1e-9, atol=1e-12 * s.part.radius)


def test_seeds_are_the_spawned_children(strategies):
    seqs = np.random.SeedSequence(9).spawn(40)
    direct = trial_rngs(9, [0, 17, 39])
    for i, g in zip((0, 17, 39), direct, strict=True):
        assert g.random() == np.random.default_rng(seqs[i]).random()


def test_model_engine_and_records_agree_with_the_block(strategies):
    s = strategies["rectangle"]
    runner = TrialRunner(s, NoiseModel(s.eps), engine="model")
    try:
        block = runner.run_block([3, 4], trial_rngs(0, [3, 4]))
        records = runner.run_many([3, 4], trial_rngs(0, [3, 4]))
    finally:
        runner.close()
    assert [r.trial for r in records] == [3, 4]
    assert [r.row() for r in block.records()] == [r.row() for r in records]
    assert isinstance(block, TrialBlock) and block["consistent"].all()


def test_runner_rejects_unknown_settings(strategies):
    s = strategies["rectangle"]
    for kwargs, word in [
        ({"engine": "x"}, "engine"),
        ({"pose": "x"}, "pose"),
        ({"mode": "x"}, "mode"),
    ]:
        with pytest.raises(SimError, match=word):
            TrialRunner(s, NoiseModel(s.eps), **kwargs)


def test_settled_poses_from_a_feeder_drop_keep_the_bound(strategies, tmp_path):
    from sim.physics.settle import Settler, convex_pieces

    s = strategies["l-bracket"]
    pieces = convex_pieces(s.part)
    assert sum(shapely.Polygon(p).area for p in pieces) == pytest.approx(s.part.area, rel=1e-9)
    assert all(
        shapely.Polygon(p).convex_hull.area <= shapely.Polygon(p).area * (1 + 1e-9) for p in pieces
    )
    settler = Settler(s.part, 1.0)
    try:
        assert settler.gravity == pytest.approx(9806.65)  # mm/s^2: the part's units
    finally:
        settler.close()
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


def test_chebyshev_fit_with_three_readings_is_exact():
    from planner.estimation.estimate import _chebyshev_vertices

    J = np.array([[1.0, 0, 0], [0, 1, 0], [0.3, 0.2, 1]])
    b = np.array([0.1, -0.2, 0.05])
    assert_allclose(J @ _chebyshev_vertices(J, b), b, atol=1e-15)


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_batched_pose_draws_are_sample_balls_draws(norm):
    from sim.campaigns.trial import uniform_poses

    batched = uniform_poses(trial_rngs(3, range(200)), 0.3, 17.0, norm)
    one_by_one = [sample_ball(g, 1, 0.3, 17.0, norm)[0] for g in trial_rngs(3, range(200))]
    assert batched.tolist() == np.array(one_by_one).tolist()  # bit for bit


@pytest.mark.parametrize(
    "noise",
    [NoiseModel(0.025), NoiseModel(0.025, "gaussian", 0.001, 0.3), NoiseModel(0.025, "none")],
)
def test_batched_noise_is_each_rows_own_noise(noise):
    readings = np.linspace(1.0, 2.0, 50).reshape(10, 5)
    readings[3, 1] = np.nan
    batched = noise.apply_many(readings, trial_rngs(1, range(10)))
    rows = [noise.apply(r, g) for r, g in zip(readings, trial_rngs(1, range(10)), strict=True)]
    assert_allclose(batched, np.array(rows), rtol=0, atol=0)
    assert np.isnan(batched[3, 1])


def test_gamma_column_is_gamma_of_the_probes_read_at_nominal(strategies, rng):
    """The column is the hull's Gamma of the nominal gradients of the probes read (an
    oracle outside the runner's cache): the plan's Gamma when every probe is read."""
    s = strategies["star"]
    runner = TrialRunner(s, NoiseModel(s.eps, dropout=0.3), engine="model")
    try:
        block = runner.run_block(list(range(60)), trial_rngs(4, range(60)))
        used = rng.random((30, s.count)) > 0.3
        used[0] = True
        got = runner.nominal_gammas(used)
    finally:
        runner.close()
    want = [gamma(s.gradients[m], s.eps, s.norm) if m.sum() >= 3 else np.inf for m in used]
    assert got.tolist() == want
    assert got[0] == s.gamma
    full = block["missing"] == 0
    assert full.any() and (~full).any()
    assert (block["gamma"][full] == s.gamma).all()
    assert (block["gamma"][~full] >= s.gamma).all()  # fewer probes, larger bound
    finite = np.isfinite(block["gamma"])
    assert block["ratio"][finite].tolist() == (block["error"] / block["gamma"])[finite].tolist()


@settings(max_examples=40, deadline=None)
@given(
    seed=st.one_of(st.integers(0, 2**32 - 1), st.integers(0, 2**200)),
    indices=st.lists(st.integers(0, 2**40), min_size=1, max_size=5),
)
def test_batched_seeding_is_numpys_seed_sequence(seed, indices):
    """States hashed for a whole chunk are SeedSequence's, and so are the streams."""
    from sim.campaigns.seeding import spawned_states

    ours = trial_rngs(seed, indices)
    for i, g in zip(indices, ours, strict=True):
        ref = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))
        assert g.bit_generator.state == ref.bit_generator.state
        assert g.integers(0, 2**62, 3).tolist() == ref.integers(0, 2**62, 3).tolist()
    small = [i % 2**32 for i in indices]
    want = [
        np.random.SeedSequence(seed, spawn_key=(i,)).generate_state(4, np.uint64) for i in small
    ]
    assert spawned_states(seed, small).tolist() == np.array(want).tolist()
    # Generator.spawn still works, from the real sequence.
    child = ours[0].spawn(1)[0].random()
    ref = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(indices[0],)))
    assert child == ref.spawn(1)[0].random()
