"""Tiles of the prior (planner.identify.tiles): a ball's certified bound against brute
force with an independent caster, the tiled proof against the box-only one, and
``probe locate`` on a global plan with readings from the exact beam model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import Part, plan
from planner.estimation.locate import locate
from planner.identify.beams import BeamModel
from planner.identify.plan import GlobalPlan, plan_global
from planner.identify.plan import _beams as _plan_beams
from planner.identify.prior import PosePrior, pose_distance
from planner.identify.proof import prove
from planner.identify.tiles import certify_tile, certify_tiles, tile_bound, tile_prior
from planner.raycast.polygon import first_hit

EPS = 0.025


def independent_readings(part, starts, dirs, poses):
    """Each beam cast on the outline moved to each pose (world frame)."""
    return np.array([first_hit(part.transformed(p), starts, dirs)[0] for p in poses])


def _beams(name, sigma, back=0.0):
    s = plan(Part.builtin(name), sigma=sigma, eps=EPS)
    S = np.array([p.start for p in s.probes]) - back * np.array([p.direction for p in s.probes])
    return s.part, S, np.array([p.direction for p in s.probes])


def _in_ball(rng, centre, rho, R, n):
    """n poses uniform in the weighted ball of radius rho about centre."""
    v = rng.normal(size=(n, 3))
    v *= (rho * rng.random(n) ** (1 / 3) / np.linalg.norm(v, axis=1))[:, None]
    return centre + v * [1.0, 1.0, 1.0 / R]


def test_tile_bound_holds_against_brute_force_pairs():
    part, S, L = _beams("l-bracket", 0.5)
    R = part.radius
    centre, rho = np.array([0.05, -0.04, 0.002]), 0.4
    gamma, kept = certify_tile(part, S, L, centre, rho, EPS)
    assert kept == len(S) and 0 < gamma < rho
    rng = np.random.default_rng(3)
    p = _in_ball(rng, centre, rho, R, 4000)
    # Partners near p along random directions, scaled up to 1.5 Gamma: many consistent.
    u = rng.normal(size=(4000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    q = p + u * (1.5 * gamma * rng.random(4000))[:, None] * [1.0, 1.0, 1.0 / R]
    keep = pose_distance(q, centre[None], R) <= rho
    p, q = p[keep], q[keep]
    rp, rq = independent_readings(part, S, L, p), independent_readings(part, S, L, q)
    consistent = (np.abs(rp - rq) <= 2 * EPS).all(axis=1)
    d = pose_distance(p, q, R)
    assert consistent.sum() > 100
    assert d[consistent].max() <= gamma
    # Not vacuous: consistent pairs come within a factor of the bound.
    assert d[consistent].max() > 0.2 * gamma


def test_tiles_cover_every_close_pair():
    prior = PosePrior(10.0, 1.0)
    t = tile_prior(prior, 1, 20.0, 0.8)
    rng = np.random.default_rng(0)
    a = prior.sample(rng, 3000, 1)
    u = rng.normal(size=(3000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    b = a + u * 0.8 * [1.0, 1.0, 1.0 / 20.0]
    ok = (np.hypot(b[:, 0], b[:, 1]) <= 1.0) & (np.abs(b[:, 2]) <= math.radians(10))
    a, b = a[ok], b[ok]
    da = pose_distance(a[:, None], t.centres[None], 20.0)
    db = pose_distance(b[:, None], t.centres[None], 20.0)
    assert (np.maximum(da, db).min(axis=1) <= t.rho).all()


def test_batched_tiles_equal_one_at_a_time():
    part, S, L = _beams("l-bracket", 0.5)
    t = tile_prior(PosePrior(0.5, 0.2), 1, part.radius, 0.3)
    g = certify_tiles(part, S, L, t, EPS)
    one = [certify_tile(part, S, L, c, t.rho, EPS)[0] for c in t.centres]
    assert np.allclose(g, one) and np.isfinite(g).all()


def test_tiled_proof_agrees_with_box_only_proof():
    # The rectangle's local probes, started 50 mm back (it is convex: same first hits).
    part, S, L = _beams("rectangle", 1.0, back=50.0)
    prior, sigma_local = PosePrior(1.0, 0.3), 0.6
    boxes = prove(part, S, L, prior, 2, EPS, sigma_local)
    tb = tile_bound(part, S, L, prior, 2, EPS, 0.4)
    tiled = prove(part, S, L, prior, 2, EPS, sigma_local, near=tb.d0)
    assert boxes.identifies and tiled.identifies
    assert tb.certified == tb.tiles and tb.gamma < tb.d0
    # One beam: both refute it with a real witness.
    one = prove(part, S[:1], L[:1], prior, 2, EPS, sigma_local)
    one_tiled = prove(part, S[:1], L[:1], prior, 2, EPS, sigma_local, near=0.4)
    assert not one.identifies and not one_tiled.identifies and one_tiled.exact_witness


@pytest.fixture(scope="module")
def small_plan():
    return plan_global(
        Part.builtin("l-bracket"), PosePrior(20.0, 1.0), sigma_local=6.0, directions=12,
        offsets=7, d0=6.0,
    )  # fmt: skip


def test_plan_with_tiles_records_them_and_round_trips(small_plan):
    assert small_plan.identifies and "tiles" in small_plan.proof
    assert small_plan.gamma_certified <= small_plan.sigma_local
    back = GlobalPlan.from_json(small_plan.to_json())
    assert back.gamma_certified == small_plan.gamma_certified


def _rectangle_plan():
    """A global plan of the rectangle's local probes over a small prior, proven with
    tiles (the same proof as test_tiled_proof_agrees_with_box_only_proof)."""
    part, S, L = _beams("rectangle", 1.0, back=50.0)
    prior, sigma_local = PosePrior(1.0, 0.3), 0.6
    tb = tile_bound(part, S, L, prior, 2, EPS, 0.4)
    proof = prove(part, S, L, prior, 2, EPS, sigma_local, near=tb.d0)
    return GlobalPlan(
        part=part, prior=prior, eps=EPS, sigma_local=sigma_local, symmetry=2,
        symmetry_deviation=0.0, probes=_plan_beams(part, S, L), identifies=proof.identifies,
        separation=math.nan, separation_witness=None, witness=None, witness_exact=False,
        proof=proof.to_dict(), n_candidates=len(S), elapsed_s=0.0, gamma_tiles=tb.gamma,
    )  # fmt: skip


def test_locate_on_a_global_plan():
    gp = _rectangle_plan()
    assert gp.identifies and gp.gamma_certified == gp.gamma_tiles < gp.sigma_local
    gp = GlobalPlan.from_json(gp.to_json())
    rng = np.random.default_rng(5)
    truth = gp.prior.sample(rng, 200, gp.symmetry)
    readings = BeamModel(gp.part, gp.starts, gp.directions).readings(truth)
    readings += rng.uniform(-EPS, EPS, readings.shape)
    res = locate(gp, readings)
    assert res.consistent.all() and res.identified.all()
    assert np.allclose(res.bound, gp.gamma_certified)
    d = pose_distance(res.poses, truth, gp.part.radius, gp.symmetry)
    assert (d <= res.bound).all()
    # A lost reading leaves no bound (the proof needs every beam).
    readings[0, 0] = np.nan
    assert math.isinf(locate(gp, readings[:1]).bound[0])


@pytest.mark.slow
def test_tiles_identify_where_the_box_proof_alone_does_not():
    # l-bracket, +-10 deg, 1 mm, sigma_local 1 mm: the boxes alone stop at the resolution
    # limit; with tiles at d0 2 mm (beams added until every ball certifies) it is proven.
    p = plan_global(
        Part.builtin("l-bracket"), PosePrior(10.0, 1.0), sigma_local=1.0, d0=2.0, time_limit=60
    )
    assert not p.proof["identifies"] and p.proof["tiled_proof"]["identifies"]
    assert p.identifies and p.gamma_certified < p.sigma_local
    assert p.proof["tiles"]["certified"] == p.proof["tiles"]["tiles"]
