"""Spatial candidates: gradients against finite differences of the exact reading, and
validity against exact ray casting over poses sampled in the SE(3) sigma-ball."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.errors import PartError, PlanError
from planner.planar.part import Part
from planner.planar.probes import gradients as planar_gradients
from planner.spatial.mesh import Mesh
from planner.spatial.probes import (
    max_rotation,
    parse_spatial_directions,
    spatial_candidates,
    spatial_motion_bound,
)
from planner.spatial.shapes import box_grid, names
from planner.testing import displaced_vertices, first_hits, sample_ball

DATA = Path(pybullet_data.getDataPath())


def assert_valid(cands, poses, norm_tol=1e-9):
    """Every candidate's first hit is on its facet (a patch probe's: on its patch, facing
    the beam), at every pose, by exact ray casting."""
    mesh = cands.mesh
    facets = mesh.facets
    on_patch = cands.patches >= 0
    for w in poses:
        v = displaced_vertices(mesh, w)
        dist, face = first_hits(v, mesh.faces, cands.starts, cands.directions)
        assert (face >= 0).all(), "a valid probe missed the part"
        hit_facet = facets.face_facet[face] == cands.facets
        hit_patch = mesh.patches.face_patch[face] == cands.patches
        assert np.where(on_patch, hit_patch, hit_facet).all(), f"first hit off target at {w}"
        # The reading is the distance to the displaced facet's plane.
        tri0 = v[mesh.faces[face, 0]]
        n = np.cross(v[mesh.faces[face, 1]] - tri0, v[mesh.faces[face, 2]] - tri0)
        n /= np.linalg.norm(n, axis=1)[:, None]
        plane = np.einsum("ij,ij->i", n, tri0 - cands.starts) / np.einsum(
            "ij,ij->i", n, cands.directions
        )
        assert np.allclose(dist, plane, rtol=0, atol=norm_tol * mesh.radius)


@pytest.mark.parametrize("name", names())
@pytest.mark.parametrize("norm", ["1", "2", "inf"])
def test_builtin_candidates_valid_over_the_ball(name, norm):
    mesh = Mesh.builtin(name)
    sigma = 0.5 if norm != "inf" else 0.25
    try:
        cands = spatial_candidates(mesh, sigma, norm)
    except PlanError:
        assert name == "stepped-shaft" and norm == "inf"  # its panels are too narrow then
        return
    assert len(cands) >= 6
    poses = sample_ball(np.random.default_rng(1), 60, sigma, norm)
    assert_valid(cands, poses)


def test_axis_directions_valid_and_face_robustly():
    mesh = Mesh.builtin("tetrahedron")
    sigma = 0.3
    cands = spatial_candidates(mesh, sigma, directions="axis")
    theta = max_rotation(sigma, mesh.radius, "2")
    c = -np.einsum("ij,ij->i", cands.normals, cands.directions)
    assert (c > math.sin(theta)).all()
    # The slanted face x + y + z = 20 is seen along -x, -y and -z: 3 directions x 3 corners.
    slanted = int(np.argmax(mesh.facets.normals @ np.ones(3)))
    assert (cands.facets == slanted).sum() == 9
    assert_valid(cands, sample_ball(np.random.default_rng(2), 60, sigma))


def test_gradient_matches_finite_differences_of_exact_readings():
    mesh = Mesh.builtin("block-pocket")
    cands = spatial_candidates(mesh, 0.5)
    rng = np.random.default_rng(3)
    step = 1e-6 * mesh.radius
    for w in rng.normal(size=(5, 6)):
        w /= np.linalg.norm(w)
        plus = first_hits(
            displaced_vertices(mesh, step * w), mesh.faces, cands.starts, cands.directions
        )[0]
        minus = first_hits(
            displaced_vertices(mesh, -step * w), mesh.faces, cands.starts, cands.directions
        )[0]
        fd = (plus - minus) / (2 * step)
        # Central differences: error O(step^2 / R) from curvature, plus rounding ~1e-16 R / step.
        assert np.allclose(fd, cands.gradients @ w, atol=1e-7)


def test_spatial_gradient_reduces_to_the_planar_one():
    """An extruded planar part probed in its mid-plane: (x, y, R rz) entries are planar."""
    verts = Part.builtin("l-bracket").vertices
    mesh = _extrude(verts)
    cands = spatial_candidates(mesh, 0.2)
    side = np.abs(cands.normals[:, 2]) < 1e-12
    mid = np.abs(cands.contacts[:, 2] - mesh.centroid[2]) < 10
    sel = side & mid
    assert sel.any()
    g_planar = planar_gradients(
        Part(verts), cands.contacts[sel, :2], cands.directions[sel, :2], cands.normals[sel, :2]
    )
    # The rotation weight differs (R of the prism vs of the outline): compare unweighted.
    assert np.allclose(cands.gradients[sel][:, :2], g_planar[:, :2], atol=1e-12)
    rz_3d = cands.gradients[sel][:, 5] * mesh.radius
    rz_2d = g_planar[:, 2] * Part(verts).radius
    # The planar centroid is the prism's (x, y) centroid; contacts differ only in z.
    assert np.allclose(rz_3d, rz_2d, atol=1e-9)
    assert np.allclose(cands.gradients[sel][:, 2], 0, atol=1e-12)


def _extrude(verts: np.ndarray) -> Mesh:
    """The CCW outline extruded 10 in z, its caps triangulated by ear clipping."""
    n = len(verts)
    idx = list(range(n))
    caps = []
    pts = np.asarray(verts, float)

    def convex(i0, i1, i2):
        a, b, c = pts[i0], pts[i1], pts[i2]
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 1e-12

    def inside(p, a, b, c):
        def s(u, v, w):
            return (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])

        return s(a, b, p) > 0 and s(b, c, p) > 0 and s(c, a, p) > 0

    while len(idx) > 3:
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            if convex(i0, i1, i2) and not any(
                inside(pts[j], pts[i0], pts[i1], pts[i2]) for j in idx if j not in (i0, i1, i2)
            ):
                caps.append((i0, i1, i2))
                idx.pop(k)
                break
    caps.append(tuple(idx))
    caps = np.array(caps)
    v = np.vstack([np.column_stack([pts, np.zeros(n)]), np.column_stack([pts, np.full(n, 10.0)])])
    faces = [caps[:, ::-1], caps + n]
    for i in range(n):
        j = (i + 1) % n
        faces.append(np.array([[i, j, j + n], [i, j + n, i + n]]))
    return Mesh(v, np.vstack(faces), name="prism")


def test_thin_rib_facet_is_skipped_and_reported():
    # A 30 x 30 x 10 plate with a 0.8 mm rib on top: the rib's top facet (0.8 wide) is too
    # narrow for the tube (radius ~ sqrt(2) sigma = 0.71, diameter 1.41 at sigma 0.5).
    occ = np.zeros((3, 1, 2), bool)
    occ[:, 0, 0] = True
    occ[1, 0, 1] = True
    mesh = box_grid([0, 14.6, 15.4, 30], [0, 30], [0, 10, 15], occ, "ribbed")
    cands = spatial_candidates(mesh, 0.5)
    facets = mesh.facets
    rib_top = int(np.flatnonzero((facets.normals[:, 2] > 0.5) & (facets.offsets > 14))[0])
    assert rib_top in cands.skipped
    assert "too small" in cands.skipped[rib_top] and "sigma-tube" in cands.skipped[rib_top]
    assert rib_top not in set(cands.facets.tolist())
    assert "too small" in cands.skipped_summary()
    assert_valid(cands, sample_ball(np.random.default_rng(4), 40, 0.5))


@pytest.mark.parametrize("thickness_in_sigma", [3.0, 5.0])
def test_plate_a_few_sigma_thick_still_plans(thickness_in_sigma):
    sigma = 0.5
    t = thickness_in_sigma * sigma
    mesh = box_grid([0, 40], [0, 25], [0, t], np.ones((1, 1, 1), bool), "plate")
    cands = spatial_candidates(mesh, sigma)
    assert set(cands.facets.tolist()) == set(range(6))
    assert_valid(cands, sample_ball(np.random.default_rng(5), 40, sigma))


def test_plate_thinner_than_the_tube_is_refused_in_one_line():
    mesh = box_grid([0, 40], [0, 25], [0, 1.0], np.ones((1, 1, 1), bool), "foil")
    with pytest.raises(PlanError, match="cannot constrain all 6 degrees of freedom"):
        spatial_candidates(mesh, 0.5)


def test_motion_bound_is_attained_up_to_the_chord():
    # 2-norm: translate sqrt(1/2) sigma and turn the farthest vertex by sqrt(1/2) sigma / R.
    mesh = Mesh.builtin("tetrahedron")
    sigma = 0.5
    far = mesh.vertices[np.argmax(np.linalg.norm(mesh.vertices - mesh.centroid, axis=1))]
    p = far - mesh.centroid
    axis = np.cross(p, [1.0, 0.0, 0.0])
    axis /= np.linalg.norm(axis)
    move_dir = np.cross(axis, p) / np.linalg.norm(p)
    w = np.concatenate([move_dir * sigma / math.sqrt(2), axis * sigma / math.sqrt(2)])
    moved = displaced_vertices(mesh, w)[
        np.argmax(np.linalg.norm(mesh.vertices - mesh.centroid, axis=1))
    ]
    h = spatial_motion_bound(sigma, "2")
    assert np.linalg.norm(moved - far) <= h
    assert np.linalg.norm(moved - far) > h * (1 - 1e-3)


def test_direction_specs():
    assert parse_spatial_directions(None) is None
    assert parse_spatial_directions("normal") is None
    assert parse_spatial_directions("axis").shape == (6, 3)
    assert np.allclose(np.linalg.norm(parse_spatial_directions([[0, 0, 3.0]]), axis=1), 1)
    for bad in ("diagonal", [[0, 0, 0]], [[np.nan, 0, 1]], [[1, 2]]):
        with pytest.raises(ValueError):
            parse_spatial_directions(bad)
    with pytest.raises(PlanError, match="sigma"):
        spatial_candidates(Mesh.builtin("tetrahedron"), -1)
    with pytest.raises(PlanError, match="degrees"):
        spatial_candidates(Mesh.builtin("tetrahedron"), 20)


cell = st.tuples(st.integers(0, 2), st.integers(0, 2), st.integers(0, 1))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    removed=st.sets(cell, max_size=4),
    widths=st.lists(st.floats(2.0, 12.0), min_size=8, max_size=8),
    seed=st.integers(0, 2**16),
)
def test_random_rectilinear_parts_valid_over_the_ball(removed, widths, seed):
    occ = np.ones((3, 3, 2), bool)
    for c in removed:
        occ[c] = False
    xs = np.concatenate([[0], np.cumsum(widths[:3])])
    ys = np.concatenate([[0], np.cumsum(widths[3:6])])
    zs = np.concatenate([[0], np.cumsum(widths[6:8])])
    try:
        mesh = box_grid(xs, ys, zs, occ)
    except PartError:
        assume(False)  # cells touching only along an edge: not a manifold solid
    sigma = 0.4
    try:
        cands = spatial_candidates(mesh, sigma)
    except PlanError:
        return
    assert_valid(cands, sample_ball(np.random.default_rng(seed), 12, sigma))


PYBULLET_MESHES = [
    ("differential/diff_pinion.stl", "mm"),
    ("differential/diff_leftshaft.stl", "mm"),
    ("differential/diff_spider.stl", "mm"),
    ("differential/diff_carrier.stl", "mm"),
    ("differential/diff_arm.stl", "mm"),
    ("quadruped/microtaur/fr12_h101.stl", "m"),
]


@pytest.mark.slow
@pytest.mark.parametrize("path,units", PYBULLET_MESHES)
def test_pybullet_meshes_candidates_valid_over_the_ball(path, units):
    mesh = Mesh.from_file(DATA / path, units=units, slivers="keep")
    if units == "m":
        mesh = mesh.converted("mm")
    cands = spatial_candidates(mesh, 0.5)
    assert len(cands) >= 6
    if "diff_" in path and "carrier" not in path and "arm" not in path:
        assert (cands.patches >= 0).sum() >= 20  # curved: gear teeth and shafts need patches
    sub = np.random.default_rng(6).choice(len(cands), size=min(len(cands), 150), replace=False)
    sub_cands = _subset(cands, sub)
    # The proof covers the whole ball; 10 poses (5 on its boundary, where points move
    # farthest) check it against exact ray casting at a fraction of the oracle's cost.
    assert_valid(sub_cands, sample_ball(np.random.default_rng(7), 10, 0.5))


def _subset(cands, idx):
    from dataclasses import replace

    return replace(
        cands,
        starts=cands.starts[idx],
        directions=cands.directions[idx],
        facets=cands.facets[idx],
        faces=cands.faces[idx],
        contacts=cands.contacts[idx],
        normals=cands.normals[idx],
        gradients=cands.gradients[idx],
        patches=cands.patches[idx],
    )


# -- curved patches (planner.spatial.surface_probes / surface_certificate) ------------------------


def _cylinder(radius=10.0, height=30.0, sections=96):
    from planner.spatial.shapes import revolved

    return revolved([[0, 0], [radius, 0], [radius, height], [0, height]], sections, "cyl")


def test_fine_cylinder_side_gets_patch_probes_valid_over_the_ball():
    # 96 panels 0.65 mm wide: no facet fits the tube (diameter 1.41 at sigma 0.5).
    mesh = _cylinder()
    cands = spatial_candidates(mesh, 0.5)
    side = cands.patches >= 0
    assert side.sum() >= 20
    assert (np.abs(cands.normals[side, 2]) < 1e-9).all()
    assert "curved patches hold probes" in cands.skipped_summary()
    assert_valid(cands, sample_ball(np.random.default_rng(11), 40, 0.5))


def test_faceted_cylinder_rotation_about_its_axis_is_only_what_the_facets_give():
    """No invented information: a side probe's rz entry is the real facet's, at most
    r sin(pi / sections) / (R c) (contact off its panel's centre line), so rotation
    about the axis is barely observable."""
    mesh = _cylinder(sections=96)
    cands = spatial_candidates(mesh, 0.5)
    side = cands.patches >= 0
    c = -np.einsum("ij,ij->i", cands.normals, cands.directions)
    bound = 10.0 * math.sin(math.pi / 96) / (mesh.radius * c[side])
    assert (np.abs(cands.gradients[side, 5]) <= bound * (1 + 1e-9)).all()
    assert np.abs(cands.gradients[side, 5]).max() > 0  # the facets are real: not zero


def test_patch_readings_obey_the_mean_value_drift_bound():
    """Between any two poses of the ball, the exact reading changes by gbar . dw with
    |gbar - g0| <= delta (the certificate's claim), checked by exact ray casting."""
    from planner.certificate.spatial import spatial_drift

    mesh = _cylinder(sections=64)
    sigma = 0.5
    cands = spatial_candidates(mesh, sigma)
    idx = np.flatnonzero(cands.patches >= 0)
    sub = _subset(cands, idx)
    drift = spatial_drift(mesh, sub.starts, sub.directions, sub.contacts, sub.normals, sigma)
    assert np.isfinite(drift.norm).all()
    poses = sample_ball(np.random.default_rng(12), 30, sigma)
    reads = [
        first_hits(displaced_vertices(mesh, w), mesh.faces, sub.starts, sub.directions)[0]
        for w in poses
    ]
    for i in range(0, len(poses) - 1):
        dw = poses[i + 1] - poses[i]
        excess = np.abs(reads[i + 1] - reads[i] - sub.gradients @ dw)
        assert (excess <= drift.norm * np.linalg.norm(dw) + 1e-9 * mesh.radius).all()
    # The planar bound would not do: the tube spans panels whose normals turn 5.6 degrees.
    planar = 2.0 * math.sin(math.pi / 64)
    assert (drift.norm > planar).all()


def test_too_curved_patch_is_named_in_the_skipped_reasons():
    from planner.spatial.shapes import revolved

    # A neck of radius 0.8 between two discs: at sigma 0.5 its normal turns too fast.
    profile = [[0, 0], [10, 0], [10, 10], [0.8, 10], [0.8, 14], [10, 14], [10, 24], [0, 24]]
    mesh = revolved(profile, 64, "necked")
    cands = spatial_candidates(mesh, 0.5)
    neck = {
        int(p) for p in mesh.patches.face_patch[np.abs(mesh.triangles[:, :, 2].mean(1) - 12) < 1.9]
    }
    assert neck & set(cands.patch_skipped)
    for p in neck & set(cands.patch_skipped):
        assert f"patch {p}" in cands.patch_skipped[p] and "sigma-tube" in cands.patch_skipped[p]
    assert not set(cands.patches.tolist()) & neck
    assert_valid(cands, sample_ball(np.random.default_rng(13), 20, 0.5))


def test_patch_probes_can_be_turned_off():
    mesh = _cylinder(sections=96)
    with pytest.raises(PlanError, match="cannot constrain all 6 degrees of freedom"):
        spatial_candidates(mesh, 0.5, patches=False)
