"""Candidate probes: gradients, placement, and validity for every pose in the sigma-ball."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from planner.core.displacement import motion_bound
from planner.errors import PlanError
from planner.planar.part import Part
from planner.planar.probes import candidates, parse_directions
from planner.raycast import first_hit, sample_ball


def test_motion_bounds_per_norm():
    assert motion_bound(1.0, "1") == 1.0
    assert motion_bound(1.0, "2") == pytest.approx(math.sqrt(2))
    assert motion_bound(1.0, "inf") == pytest.approx(1 + math.sqrt(2))


@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_motion_bound_is_attained_and_never_exceeded(norm, rng):
    part = Part.builtin("triangle")
    h = motion_bound(0.5, norm)
    poses = sample_ball(rng, 4000, 0.5, part.radius, norm, surface=True)
    moves = np.array(
        [np.linalg.norm(part.transformed(o) - part.vertices, axis=1).max() for o in poses]
    )
    assert moves.max() <= h * (1 + 1e-12)
    assert moves.max() >= 0.9 * h  # sampled surface poses come close to the bound


def test_endpoint_candidates_sit_one_strip_from_the_ends():
    part = Part.builtin("rectangle")
    c = candidates(part, 0.5)
    assert len(c) == 8
    h = motion_bound(0.5, "2")
    for p in c.probes():
        a, b = part.edges[p.edge]
        d = min(np.linalg.norm(p.contact - a), np.linalg.norm(p.contact - b))
        assert_allclose(d, h, rtol=1e-5)
        assert_allclose(p.direction, -p.normal, atol=1e-15)


def test_gradient_matches_a_finite_difference_of_the_exact_reading():
    part = Part.builtin("l-bracket")
    c = candidates(part, 0.5, directions="axis")
    step = 1e-6
    for i in range(len(c)):
        p = c[i]
        r0 = first_hit(part.vertices, p.start[None], p.direction[None])[0][0]
        fd = []
        for k in range(3):
            o = np.zeros(3)
            o[k] = step if k < 2 else step / part.radius
            r = first_hit(part.transformed(o), p.start[None], p.direction[None])[0][0]
            fd.append((r - r0) / step)
        assert_allclose(fd, p.gradient, atol=1e-5 * max(1, np.abs(p.gradient).max()))


@pytest.mark.parametrize(
    "name", ["l-bracket", "t-slot", "star", "gear:16", "random:80:3:twist", "random:60:4:star"]
)
@pytest.mark.parametrize("norm", ["2", "inf"])
def test_every_candidate_hits_its_edge_first_for_sampled_poses(name, norm, rng):
    part = Part.builtin(name)
    sigma = 0.5 if name != "t-slot" else 0.3
    c = candidates(part, sigma, norm)
    poses = np.vstack(
        [
            sample_ball(rng, 150, sigma, part.radius, norm),
            sample_ball(rng, 150, sigma, part.radius, norm, surface=True),
        ]
    )
    for o in poses:
        t, edge = first_hit(part.transformed(o), c.starts, c.directions)
        bad = np.flatnonzero(edge != c.edges)
        assert not bad.size, (
            f"pose {o}: candidate {bad[0]} hits edge {edge[bad[0]]} not {c.edges[bad[0]]}"
        )
        # Starts lie outside the displaced part: the hit is an entry, ahead of the start.
        assert (t > 0).all()


def test_validity_rejects_blocked_corridors_in_a_narrow_slot():
    """A 1 mm slot with h = 0.71 mm: no start point fits between its walls."""
    part = Part([(0, 0), (10, 0), (10, 10), (5.5, 10), (5.5, 2), (4.5, 2), (4.5, 10), (0, 10)])
    c = candidates(part, 0.5)
    assert not set(c.edges.tolist()) & {3, 4, 5}
    assert {0, 1, 2, 6, 7} <= set(c.edges.tolist())


def test_axis_directions_only_use_axis_travel():
    part = Part.builtin("star")
    c = candidates(part, 0.3, directions="axis")
    assert np.isin(np.round(c.directions, 12), [-1.0, 0.0, 1.0]).all()
    assert (np.abs(c.directions).sum(axis=1) == 1).all()


def test_interior_candidates_are_flagged():
    c = candidates(Part.builtin("rectangle"), 0.5, interior=3)
    assert c.interior.sum() == 12 and (~c.interior).sum() == 8


def test_too_large_sigma_names_edges_left():
    part = Part.builtin("random:12:1:star")
    with pytest.raises(
        PlanError,
        match=r"sigma=20 leaves \d+ of 12 edges long enough for a probe: the pose cannot be "
        "constrained",
    ):
        candidates(part, 20)


@pytest.mark.parametrize("bad", ["diagonal", "1,x", [], [[0, 0]]])
def test_bad_direction_specs(bad):
    with pytest.raises(ValueError):
        parse_directions(bad)


def test_parse_directions_angles():
    d = parse_directions("0,90")
    assert_allclose(d, [[1, 0], [0, 1]], atol=1e-15)
