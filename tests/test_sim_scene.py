"""The pybullet scene and its beams: readings against independent oracles, ray batching."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from numpy.testing import assert_allclose

from planner import Part, plan
from planner.planar.arc_model import reading_model_of
from planner.raycast import first_hit, sample_ball
from sim.defaults import beam_travel, thickness
from sim.errors import SimError
from sim.physics.beams import Beams, NoiseModel
from sim.physics.scene import MAX_RAYS_PER_BATCH, Scene

PARTS = ("rectangle", "l-bracket", "t-slot", "star")


@pytest.fixture(scope="module")
def strategies():
    return {n: plan(Part.builtin(n), 0.3, 0.025) for n in PARTS}


@pytest.mark.parametrize("name", PARTS)
def test_pybullet_readings_match_the_exact_model(strategies, name, rng):
    s = strategies[name]
    model = reading_model_of(s)
    beams = Beams.of(s)
    with Scene(s.part) as scene:
        for o in sample_ball(rng, 40, s.sigma, s.part.radius):
            scene.set_pose(o)
            r = beams.read(scene)
            assert_allclose(r, model.readings(o), rtol=0, atol=1e-9 * s.part.radius)
            # And against an independent exact ray cast of the displaced outline.
            t, _ = first_hit(s.part.transformed(o), beams.starts, beams.dirs)
            assert_allclose(r, t, rtol=0, atol=1e-9 * s.part.radius)


@pytest.mark.parametrize("name", PARTS)
def test_rays_moved_into_the_part_frame_read_what_moving_the_part_reads(strategies, name, rng):
    """read_many casts every pose's beams against the part at nominal, in one batch."""
    s = strategies[name]
    beams = Beams.of(s)
    poses = sample_ball(rng, 60, s.sigma, s.part.radius)
    with Scene(s.part) as scene:
        batched = beams.read_many(scene, poses)
        one_by_one = []
        for o in poses:
            scene.set_pose(o)
            one_by_one.append(beams.read(scene))
    # A rigid motion keeps the hit fraction; only the last bits of the transform differ.
    assert_allclose(batched, np.array(one_by_one), rtol=0, atol=1e-11 * s.part.radius)
    t = np.array([first_hit(s.part.transformed(o), beams.starts, beams.dirs)[0] for o in poses])
    assert_allclose(batched, t, rtol=0, atol=1e-9 * s.part.radius)


def test_binary_beams_agree_within_bullet_edge_tolerance(strategies, rng):
    s = strategies["l-bracket"]
    model = reading_model_of(s)
    beams = Beams.of(s)
    poses = sample_ball(rng, 10, s.sigma, s.part.radius)
    with Scene(s.part) as scene:
        batched = beams.read_many(scene, poses, "binary")
        for o, r in zip(poses, batched, strict=True):
            scene.set_pose(o)
            # Bullet accepts triangle hits up to ~1e-4 of the triangle size past its edges.
            single = beams.read(scene, "binary")
            assert_allclose(single, model.readings(o), atol=1e-4 * s.part.radius)
            assert_allclose(r, single, atol=1e-4 * s.part.radius)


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


def test_scene_and_beams_use_the_shared_constants(strategies):
    s = strategies["star"]
    with Scene(s.part) as scene:
        assert scene.thickness == thickness(s.part.radius)
    beams = Beams.of(s)
    want = [beam_travel(p.nominal_reading, s.part.radius) for p in s.probes]
    assert beams.travel.tolist() == want


def test_ray_batches_straddle_the_pybullet_limit():
    with Scene(Part.builtin("rectangle")) as scene:
        k = MAX_RAYS_PER_BATCH + 1  # 16384 rays: one batch would silently return nothing
        froms = np.column_stack([np.full(k, -10.0), np.linspace(1, 24, k), np.full(k, 1.0)])
        tos = froms + [60.0, 0, 0]
        frac, ids = scene.ray_test(froms, tos)
        assert (ids == scene.part_id).all()
        assert_allclose(frac * 60.0, 10.0, atol=1e-9)
        # Rays that miss come back NaN with no body.
        frac, ids = scene.ray_test(froms[:3] + [0, 100.0, 0], tos[:3] + [0, 100.0, 0])
        assert np.isnan(frac).all() and (ids == -1).all()


def test_noise_model_rejects_bad_settings_in_one_line():
    for kwargs, word in [
        ({"kind": "loud"}, "noise"),
        ({"dropout": 1.0}, "dropout"),
        ({"bias": float("nan")}, "bias"),
    ]:
        with pytest.raises(SimError, match=word):
            NoiseModel(0.025, **kwargs)
    with pytest.raises(SimError, match="eps"):
        NoiseModel(-1.0)


def test_noise_stays_within_eps_and_dropout_loses_readings(rng):
    eps = 0.025
    for kind in ("uniform", "gaussian"):
        r = NoiseModel(eps, kind).apply(np.zeros(2000), rng)
        assert np.abs(r).max() <= eps
        assert np.abs(r).max() > 0.9 * eps  # the noise does reach its bound
    dropped = NoiseModel(eps, dropout=0.5).apply(np.ones(2000), rng)
    assert 800 < np.isnan(dropped).sum() < 1200


SCAN_LINES = {
    # part: (start, direction, crossings of the nominal outline)
    "rectangle": ((-30.0, 12.0), (1.0, 0.0), 2),
    "l-bracket": ((-19.0, 38.0), (0.8, -0.6), 4),  # through both arms
    "star": ((-60.0, -15.0), (1.0, 0.0), 4),  # through both lower arms, not the body
}


@pytest.mark.parametrize("name", sorted(SCAN_LINES))
def test_scanning_beams_report_every_entry_and_exit(name, rng):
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
