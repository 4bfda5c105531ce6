"""Pose estimation on the exact reading model: consistency, the prior ball, batching, adversary."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.optimize import linprog

from planner import Part, plan
from planner.core.displacement import gamma
from planner.core.gamma_batch import batch_gamma
from planner.errors import PlanError
from planner.estimation.chebyshev import ball_norms, minimax_in_ball
from planner.estimation.estimate import (
    ReadingModel,
    estimate,
    estimate_batch,
    estimate_many,
    pose_error,
    weighted,
)
from planner.planar.arc_model import reading_model_of
from planner.raycast import sample_ball


@pytest.fixture(scope="module")
def strategies():
    return {
        n: plan(Part.builtin(n), 0.3, 0.025) for n in ("rectangle", "l-bracket", "t-slot", "star")
    }


@pytest.fixture(scope="module")
def star_inf():
    return plan(Part.builtin("star"), sigma=0.5, eps=0.025, norm="inf")


@pytest.fixture(scope="module")
def tslot_wide():
    return plan(Part.builtin("t-slot"), sigma=2.0, eps=0.25)


def in_ball(poses, sigma, radius, norm):
    return ball_norms(weighted(np.atleast_2d(poses), radius), norm) <= sigma


# -- issue 9 item 2: consistent readings were flagged inconsistent (a 2-cycle) -------------


@settings(max_examples=6, deadline=None)
@given(s=st.floats(0.9999, 1.0))
def test_readings_the_nominal_pose_explains_are_consistent(star_inf, s):
    st_ = star_inf
    model = reading_model_of(st_)
    offsets = s * st_.eps * np.array([1.0, 1.0, 1.0, -1.0])
    assert st_.count == 4
    r = model.readings(np.zeros(3)) + offsets
    assert np.abs(model.readings(np.zeros(3)) - r).max() <= st_.eps  # nominal explains them
    for method in ("consistent", "minimax"):
        est = estimate(model, r, st_.eps, "inf", method=method, sigma=st_.sigma)
        assert est.consistent, (method, est.max_residual)
        assert est.max_residual <= st_.eps * (1 + 1e-9)
        assert in_ball(est.pose, st_.sigma, st_.part.radius, "inf").all()


def test_the_trust_region_fit_decreases_from_any_start(star_inf):
    """Started away from the optimum the iteration descends to it instead of cycling."""
    st_ = star_inf
    model = reading_model_of(st_)
    r = model.readings(np.zeros(3)) + st_.eps * np.array([1.0, 1.0, 1.0, -1.0])
    rng = np.random.default_rng(3)
    starts = sample_ball(rng, 20, st_.sigma, st_.part.radius, "inf")
    R = np.repeat(r[None], 20, axis=0)
    used = np.ones_like(R, bool)
    poses, F = minimax_in_ball(model, R, used, starts, st_.eps, st_.sigma, "inf")
    assert (F <= st_.eps * (1 + 1e-9)).all()
    assert in_ball(poses, st_.sigma, st_.part.radius, "inf").all()
    assert_allclose(F, np.abs(model.readings(poses) - R).max(axis=1), rtol=0, atol=0)


# -- issue 9 item 3: the crash on rank-deficient linearizations ------------------------------

# ActiveProbing-v0(parts=["t-slot"], sigma=2, eps=0.25), seed 22: the four beams read and
# the readings that made the former estimator raise "argmin of an empty sequence".
CRASH = {
    "starts": [
        [-0.6568542551775192, 10.171570043984115],
        [20.65685425517752, 9.828429956015887],
        [10.171570043984113, 20.65685425517752],
        [9.828429956015887, -0.6568542551775192],
    ],
    "dirs": [[1.0, -2.960594732333751e-16], [-1.0, 0.0], [-0.0, -1.0], [-0.0, 1.0]],
    "edges": [31, 13, 22, 4],
    "readings": [4.627667205590213, 6.908779386355291, 6.833660115296354, 4.823544841381162],
    "true": [-1.0740588344036401, -0.9252718815700881, -0.07076608357694929],
}


@pytest.mark.parametrize("method", ["consistent", "minimax", "lsq", "nonlinear"])
def test_env_seed_22_readings_are_estimated_not_crashed(method):
    part = Part.builtin("t-slot")
    model = ReadingModel(part, CRASH["starts"], CRASH["dirs"], CRASH["edges"])
    r = np.array(CRASH["readings"])
    eps, sigma = 0.25, 2.0
    assert np.abs(model.readings(np.array(CRASH["true"])) - r).max() < 0.2439
    est = estimate(model, r, eps, method=method, sigma=sigma)
    assert est.consistent  # the true pose explains the readings
    if method in ("consistent", "minimax"):
        assert est.max_residual <= eps * (1 + 1e-9)
        assert in_ball(est.pose, sigma, part.radius, "2").all()


# -- issue 9 item 4: estimates far outside the prior ----------------------------------------


@pytest.mark.parametrize("norm", ["1", "2"])  # at sigma 2 the inf-ball leaves no probe
def test_wide_prior_estimates_stay_in_the_ball(norm):
    s = plan(Part.builtin("t-slot"), sigma=2.0, eps=0.25, norm=norm)
    model = reading_model_of(s)
    rng = np.random.default_rng(7)
    o = sample_ball(rng, 400, s.sigma, s.part.radius, norm)
    R = model.readings(o) + rng.uniform(-s.eps, s.eps, (400, s.count))
    ests = estimate_many(model, R, s.eps, norm, sigma=s.sigma)
    poses = np.array([e.pose for e in ests])
    assert all(e.consistent for e in ests)  # every true pose explains its readings
    assert in_ball(poses, s.sigma, s.part.radius, norm).all()
    assert max(e.max_residual for e in ests) <= s.eps * (1 + 1e-9)
    errors = ball_norms(weighted(poses - o, s.part.radius), norm)
    # Two poses of the ball are at most its diameter apart (the former estimator was
    # 3.9 Gamma away, with theta = 4.15 rad).
    assert errors.max() <= 2 * s.sigma * (1 + 1e-12)


def test_readings_no_pose_of_the_ball_explains_are_inconsistent(strategies):
    s = strategies["l-bracket"]
    model = reading_model_of(s)
    bumped = np.array([3 * s.sigma, -2 * s.sigma, 0.0])
    est = estimate(model, model.readings(bumped), s.eps, sigma=s.sigma)
    assert not est.consistent and est.chebyshev > s.eps
    assert in_ball(est.pose, s.sigma, s.part.radius, "2").all()


@pytest.mark.parametrize("norm", ["1", "inf"])
def test_minimax_value_is_no_worse_than_an_exact_theta_grid(strategies, norm):
    """Independent oracle: at a fixed theta the readings are affine in (x, y), so the
    Chebyshev fit on each slice of the ball is an exact LP (HiGHS)."""
    s = strategies["star"]
    model = reading_model_of(s)
    R_ = s.part.radius
    rng = np.random.default_rng(11)
    truth = np.array([1.6 * s.sigma, -0.5 * s.sigma, 0.4 * s.sigma / R_])  # outside the ball
    r = model.readings(truth) + rng.uniform(-s.eps, s.eps, s.count)
    est = estimate(model, r, s.eps, norm, method="minimax", sigma=s.sigma)
    best = np.inf
    for th in np.linspace(-s.sigma / R_, s.sigma / R_, 201)[1:-1]:
        J = model.jacobian(np.array([0.0, 0.0, th]))[:, :2]  # exact in (x, y) at this theta
        h0 = model.readings(np.array([0.0, 0.0, th]))
        A = np.vstack(
            [np.hstack([J, -np.ones((s.count, 1))]), np.hstack([-J, -np.ones((s.count, 1))])]
        )
        b = np.concatenate([r - h0, h0 - r])
        room = s.sigma - R_ * abs(th)
        if norm == "inf":
            bounds = [(-s.sigma, s.sigma)] * 2 + [(0, None)]
        else:
            signs = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], float)
            A = np.vstack([A, np.hstack([signs, np.zeros((4, 1))])])
            b = np.concatenate([b, np.full(4, room)])
            bounds = [(None, None)] * 2 + [(0, None)]
        res = linprog([0, 0, 1], A_ub=A, b_ub=b, bounds=bounds, method="highs")
        best = min(best, res.fun)
    assert est.chebyshev <= best + 1e-9 * s.eps
    assert est.consistent == (est.chebyshev <= s.eps * (1 + 1e-9) + 1e-12 * R_)


# -- issue 9 item 6: results depend on batching ---------------------------------------------


_WHOLE: dict = {}


@settings(max_examples=9, deadline=None)
@given(
    cuts=st.lists(st.integers(1, 35), min_size=1, max_size=4, unique=True),
    norm=st.sampled_from(["1", "2", "inf"]),
    method=st.sampled_from(["consistent", "minimax", "nonlinear"]),
)
def test_results_do_not_depend_on_the_batch(strategies, cuts, norm, method):
    s = strategies["star"]
    model = reading_model_of(s)
    rng = np.random.default_rng(5)
    o = sample_ball(rng, 36, 1.2 * s.sigma, s.part.radius, norm)  # some outside: inconsistent
    R = model.readings(o) + rng.uniform(-2 * s.eps, 2 * s.eps, (36, s.count))
    # Every path of the estimator: missing, blind and out-of-reach readings too.
    R[3, 1] = np.nan
    R[7, 2] = np.inf
    R[11, 0] = 1e300

    def arrays(ests):
        return (
            np.array([e.pose for e in ests]),
            np.array([e.residuals for e in ests]),
            np.array([[e.gamma, e.max_residual, e.chebyshev, e.consistent] for e in ests]),
        )

    if (norm, method) not in _WHOLE:  # the whole batch once per setting (same rows)
        ests = estimate_many(model, R, s.eps, norm, method, sigma=s.sigma)
        assert not (ests[7].consistent or ests[11].consistent)
        # Rows settled by least squares or Lawson (chebyshev NaN or <= eps), by the
        # trust-region fit, and inconsistent ones are all in the batch.
        cheb = np.array([e.chebyshev for e in ests])
        assert (cheb > s.eps).sum() >= 3 and (cheb <= s.eps).any()
        _WHOLE[norm, method] = arrays(ests)
    whole = _WHOLE[norm, method]
    edges = [0, *sorted(cuts), 36]
    parts = [
        estimate_many(model, R[a:b], s.eps, norm, method, sigma=s.sigma)
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
    split = arrays([e for p in parts for e in p])
    for a, b in zip(whole, split, strict=True):
        assert np.array_equal(a, b, equal_nan=True)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(3, 9), norm=st.sampled_from(["1", "2", "inf"]))
def test_batched_gamma_matches_the_hull(seed, k, norm):
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(4, k, 3))
    used = rng.random((4, k)) > 0.15
    got = batch_gamma(G, used, 0.1, norm)
    want = np.array([gamma(G[i, used[i]], 0.1, norm) for i in range(4)])
    assert np.array_equal(np.isfinite(got), np.isfinite(want))
    f = np.isfinite(want)
    assert_allclose(got[f], want[f], rtol=1e-9)


# -- inputs, and the tests kept from the simulation's suite ---------------------------------


def test_bad_inputs_are_plan_errors(strategies):
    s = strategies["star"]
    model = reading_model_of(s)
    r = model.readings(np.zeros(3))
    with pytest.raises(PlanError, match="estimator must be one of"):
        estimate(model, r, s.eps, method="magic")
    with pytest.raises(PlanError, match="readings for"):
        estimate(model, r[:-1], s.eps)
    with pytest.raises(PlanError, match="positive"):
        estimate(model, r, 0.0)
    with pytest.raises(PlanError, match="positive"):
        estimate(model, r, s.eps, sigma=-1.0)


def test_missing_readings_are_nan_and_estimated_around(strategies, rng):
    s = strategies["star"]
    model = reading_model_of(s)
    o = sample_ball(rng, 1, s.sigma, s.part.radius)[0]
    r = model.readings(o) + rng.uniform(-s.eps, s.eps, s.count)
    r[0] = np.nan
    est = estimate(model, r, s.eps, sigma=s.sigma)
    assert not est.used[0] and np.isnan(est.residuals[0])
    assert est.consistent
    assert est.gamma >= s.gamma  # fewer probes, larger bound


@pytest.mark.parametrize("method", ["minimax", "lsq", "nonlinear", "consistent"])
def test_estimators_recover_noise_free_poses(strategies, method, rng):
    s = strategies["l-bracket"]
    model = reading_model_of(s)
    for o in sample_ball(rng, 5, s.sigma, s.part.radius):
        est = estimate(model, model.readings(o), s.eps, method=method, sigma=s.sigma)
        assert est.consistent
        if method != "minimax":  # minimax may stop anywhere with zero residual
            tol = 1e-8 if method != "lsq" else 0.2 * s.sigma  # lsq is linearized
            assert pose_error(est.pose, o, s.part.radius) < tol * s.part.radius


def test_the_bound_is_tight_at_the_witness(strategies):
    """Readings that nominal and the witness both explain: an estimate Gamma away is valid."""
    s = strategies["l-bracket"]
    model = reading_model_of(s)
    w = s.witness()
    nominal = model.readings(np.zeros(3))
    readings = nominal + w.reading_offsets
    assert np.abs(nominal - readings).max() <= s.eps * (1 + 1e-9)
    second_order = np.abs(model.readings(w.displacement) - nominal - s.gradients @ w.weighted).max()
    assert second_order < 0.05 * s.eps
    for truth in (np.zeros(3), w.displacement):
        est = estimate(model, readings, s.eps * (1 + second_order / s.eps), sigma=s.sigma)
        assert est.consistent
        assert pose_error(est.pose, truth, s.part.radius) <= s.gamma * 1.1


def test_chebyshev_fit_with_three_readings_is_exact():
    from planner.estimation.estimate import _chebyshev_vertices

    J = np.array([[1.0, 0, 0], [0, 1, 0], [0.3, 0.2, 1]])
    b = np.array([0.1, -0.2, 0.05])
    assert_allclose(J @ _chebyshev_vertices(J, b), b, atol=1e-15)
    # A rank-deficient J (the seed-22 beams are two opposed pairs) falls back, not fails.
    J4 = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1, 0], [0, -1, 0]])
    x = _chebyshev_vertices(J4, np.array([0.1, 0.1, 0.2, -0.2]))
    assert np.isfinite(x).all()


def test_the_batch_columns_are_the_rows(strategies):
    """estimate_batch's columns are estimate_many's rows; without Gamma the rest is equal."""
    from planner.estimation.estimate import estimate_batch

    s = strategies["star"]
    model = reading_model_of(s)
    rng = np.random.default_rng(11)
    o = sample_ball(rng, 30, 1.2 * s.sigma, s.part.radius)
    R = model.readings(o) + rng.uniform(-1.5 * s.eps, 1.5 * s.eps, (30, s.count))
    R[2, :] = np.nan
    R[3, :-2] = np.nan  # two readings: too few to estimate
    R[4, 0] = np.nan
    rows = estimate_many(model, R, s.eps, sigma=s.sigma)
    batch = estimate_batch(model, R, s.eps, sigma=s.sigma)
    bare = estimate_batch(model, R, s.eps, sigma=s.sigma, gamma=False)
    for b in (batch, bare):
        assert np.array_equal(b.poses, [e.pose for e in rows])
        assert np.array_equal(b.residuals, [e.residuals for e in rows], equal_nan=True)
        assert np.array_equal(b.max_residual, [e.max_residual for e in rows], equal_nan=True)
        assert b.consistent.tolist() == [e.consistent for e in rows]
        assert np.array_equal(b.chebyshev, [e.chebyshev for e in rows], equal_nan=True)
    assert np.array_equal(batch.gamma, [e.gamma for e in rows])
    enough = batch.used.sum(axis=1) >= 3
    assert np.isnan(bare.gamma[enough]).all() and np.isinf(bare.gamma[~enough]).all()
    assert not batch.consistent[~enough].any() and (~batch.consistent[enough]).any()


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_lawson_settles_most_rows_and_reports_its_poses_exactly(strategies, norm):
    """Lawson's poses lie in the ball, their F is the exact worst residual, and it
    settles most rows the least squares fit leaves above eps (the truth explains them)."""
    from planner.estimation.chebyshev import lawson_in_ball, worst_residuals
    from planner.estimation.estimate import _gauss_newton

    s = strategies["star"]
    model = reading_model_of(s)
    rng = np.random.default_rng(4)
    o = sample_ball(rng, 3000, s.sigma, s.part.radius, norm)
    R = model.readings(o) + rng.uniform(-s.eps, s.eps, (3000, s.count))
    used = np.ones(R.shape, bool)
    ls = _gauss_newton(model, R, used, 8)
    tol = s.eps * (1 + 1e-9)
    bad = np.flatnonzero(worst_residuals(model, ls, R, used) > tol)
    assert bad.size > 20  # the fast path leaves work: the test exercises something
    poses, F = lawson_in_ball(model, R[bad], used[bad], ls[bad], s.sigma, norm, tol)
    found = np.isfinite(F)
    assert in_ball(poses[found], s.sigma, s.part.radius, norm).all()
    exact = worst_residuals(model, poses[found], R[bad][found], used[bad][found])
    assert np.array_equal(F[found], exact)
    assert (F <= tol).mean() > 0.8


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_readings_explained_on_the_balls_surface_are_consistent(norm):
    # Found by review: the batched fit stays strictly inside the ball, so poses on its
    # surface (the 1- and inf-balls' faces and corners) were called inconsistent.
    from planner.estimation.estimate import estimate_batch
    from planner.raycast import sample_ball

    s = plan(Part.builtin("star"), norm=norm)
    m = reading_model_of(s)
    rng = np.random.default_rng(11)
    truths = sample_ball(rng, 300, s.sigma, s.part.radius, norm, surface=True)
    R = m.readings(truths) + rng.uniform(-0.999, 0.999, (300, s.count)) * s.eps
    b = estimate_batch(m, R, s.eps, norm, sigma=s.sigma, gamma=False)
    assert b.consistent.all(), int((~b.consistent).sum())
    reviewed = {
        "1": (
            [0.19773099477148925, -0.2965090297457068, -0.00023039901931215957],
            [
                1.2644970121725336,
                0.8635811206979062,
                0.6240016695121193,
                0.8893088099690433,
                0.6139307404820387,
            ],
        ),
        "inf": (
            [-0.4834723644714709, 0.3132702392002724, 0.02],
            [1.6923925555845953, 2.553174153622737, 2.6124193734035863, 1.6762212475925289],
        ),
    }
    if norm in reviewed:
        # The review's readings belong to the bg plan (auto may pick other probes).
        s = plan(Part.builtin("star"), norm=norm, method="bg")
        m = reading_model_of(s)
        assert len(reviewed[norm][1]) == s.count
        r = np.array(reviewed[norm][1])[None]
        for method in ("consistent", "minimax"):
            e = estimate_batch(m, r, s.eps, norm, method=method, sigma=s.sigma, gamma=False)
            assert e.consistent[0], method


# -- true readings are never called inconsistent; inf, huge and missing readings --------


def _rounded_rectangle(w=20.0, h=12.0, r=3.0, n=24):
    """A rectangle with quarter-circle corners: arcs and lines (the arc reading model)."""
    pts = []
    for cx, cy, a0 in [(w - r, h - r, 0), (r, h - r, 90), (r, r, 180), (w - r, r, 270)]:
        a = np.radians(a0 + np.linspace(0, 90, n))
        pts += list(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))
    return Part(np.array(pts), curves=1e-3)


_PLANS: dict = {}


def _plan_of(spec: str, norm: str):
    """Plans cached across hypothesis examples (planning is most of an example's cost)."""
    if (spec, norm) not in _PLANS:
        part = _rounded_rectangle() if spec == "rounded" else Part.builtin(spec)
        _PLANS[spec, norm] = plan(part, 0.3, 0.025, norm=norm)
    return _PLANS[spec, norm]


@settings(max_examples=12, deadline=None)
@given(
    spec=st.sampled_from(["random:24:1", "random:40:2:star", "random:30:3:twist", "rounded"]),
    norm=st.sampled_from(["1", "2", "inf"]),
    wider=st.sampled_from([1.0, 2.0, None]),
    scale=st.floats(0.0, 0.999),
    corner=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_true_readings_are_consistent_in_the_ball_and_any_wider_one(
    spec, norm, wider, scale, corner, seed
):
    """Readings within eps of the truth's, the truth in the plan's ball: the truth
    explains them in that ball, in one twice as wide and in the ball of R (sigma=None)."""
    s = _plan_of(spec, norm)
    m = reading_model_of(s)
    assert (type(m).__name__ == "PlanModel") == (spec == "rounded")  # arcs are exercised
    rng = np.random.default_rng(seed)
    truth = sample_ball(rng, 40, s.sigma, s.part.radius, norm)
    truth[::4] = sample_ball(rng, 10, s.sigma, s.part.radius, norm, surface=True)
    noise = rng.uniform(-1, 1, (40, s.count))
    if corner:
        noise = np.where(noise >= 0, 1.0, -1.0)
    R = m.readings(truth) + scale * s.eps * noise
    ball = None if wider is None else wider * s.sigma
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = estimate_batch(m, R, s.eps, norm, sigma=ball, gamma=False)
    assert b.consistent.all(), (np.flatnonzero(~b.consistent), b.chebyshev[~b.consistent])
    assert (b.max_residual <= s.eps * (1 + 1e-9) + 1e-12 * s.part.radius).all()


@pytest.mark.parametrize("value", [1e300, 1e308, -1e308, -np.inf, np.inf, np.nan])
@pytest.mark.parametrize("method", ["consistent", "minimax", "lsq", "nonlinear"])
def test_huge_infinite_and_missing_readings_raise_no_warning_and_get_the_right_verdict(
    strategies, value, method
):
    s = strategies["star"]
    m = reading_model_of(s)
    rng = np.random.default_rng(8)
    truth = sample_ball(rng, 2, s.sigma, s.part.radius)
    R = m.readings(truth) + rng.uniform(-0.9, 0.9, (2, s.count)) * s.eps
    R[0, 1] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = estimate_batch(m, R, s.eps, sigma=s.sigma, method=method)
    # NaN is missing (the other readings are true); every other value is evidence no
    # pose of the ball explains: a planar beam always meets its edge, never that far.
    assert b.consistent.tolist() == [bool(np.isnan(value)), True]
    assert np.isfinite(b.poses).all() and in_ball(b.poses, s.sigma, s.part.radius, "2").all()
    if not np.isnan(value):
        assert b.max_residual[0] >= 1e300 and b.max_residual[0] > s.eps
        assert b.chebyshev[0] == np.inf
        # The pose comes from the other readings: as good as with that one missing.
        R[0, 1] = np.nan
        ref = estimate_batch(m, R, s.eps, sigma=s.sigma, method=method, gamma=False)
        assert np.array_equal(b.poses[0], ref.poses[0])


def test_a_blind_beam_is_evidence_not_a_gap(strategies):
    """+inf (the beam saw nothing) where every pose of the ball has it meet the part:
    inconsistent; the same reading missing (NaN) is estimated around."""
    s = strategies["l-bracket"]
    m = reading_model_of(s)
    R = m.readings(np.zeros((1, 3)))
    R[0, 2] = np.inf
    b = estimate_batch(m, R, s.eps, sigma=s.sigma)
    assert not b.consistent[0] and b.residuals[0, 2] == -np.inf
    assert b.max_residual[0] == np.inf and not b.used[0, 2]
    assert pose_error(b.poses[0], np.zeros(3), s.part.radius) < 1e-9 * s.part.radius
    R[0, 2] = np.nan
    assert estimate_batch(m, R, s.eps, sigma=s.sigma).consistent[0]


def test_polish_reports_only_poses_of_the_ball():
    """Started outside the ball, the exact LP pulls back onto it: its values are worst
    residuals at poses of the ball (the lsq and nonlinear verdicts took a value at a
    pose outside it, calling readings consistent that no pose of the ball explains)."""
    from planner.estimation.chebyshev import worst_residuals
    from planner.estimation.polish import polish_in_ball

    s = plan(Part.builtin("rectangle"), 0.3, 0.025, norm="1")
    m = reading_model_of(s)
    rng = np.random.default_rng(1)
    truth = sample_ball(rng, 40, 1.3 * s.sigma, s.part.radius, "1")
    R = m.readings(truth) + rng.uniform(-0.5, 0.5, (40, s.count)) * s.eps
    used = np.ones(R.shape, bool)
    o, F = polish_in_ball(m, R, used, truth, s.sigma, "1", iters=2)
    assert not in_ball(truth, s.sigma, s.part.radius, "1").all()  # some starts are outside
    assert in_ball(o, s.sigma * (1 + 1e-12), s.part.radius, "1").all()
    assert np.array_equal(F, worst_residuals(m, o, R, used))
