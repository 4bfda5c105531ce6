"""Meshes: loading through trimesh, the one-line checks, built-ins, and facet merging."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from planner.errors import PartError
from planner.spatial.facets import NORMAL_ATOL
from planner.spatial.mesh import Mesh, rotation_matrix
from planner.spatial.shapes import box_grid, make, names

DATA = Path(pybullet_data.getDataPath())


def cube(size=10.0):
    return box_grid([0, size], [0, size], [0, size], np.ones((1, 1, 1), bool), "cube")


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply"])
def test_round_trip_through_files(tmp_path, suffix):
    m = make("block-pocket")
    path = tmp_path / f"part{suffix}"
    m.trimesh.export(path)
    back = Mesh.from_file(path, units="mm")
    assert back.n_faces == m.n_faces
    assert abs(back.volume - m.volume) <= 1e-9 * m.volume
    assert np.allclose(back.centroid, m.centroid, atol=1e-9 * m.radius)
    assert len(back.facets) == len(m.facets) == 11
    assert back.name == "part" and back.units == "mm" and back.source == str(path)


def test_units_from_argument_else_assumed_with_a_note(tmp_path):
    path = tmp_path / "c.stl"
    cube().trimesh.export(path)
    assert Mesh.from_file(path, units="in").units == "in"
    m = Mesh.from_file(path)
    assert m.units == "mm" and any("no units" in n for n in m.notes)
    mm = Mesh.from_file(path, units="m").converted("mm")
    assert mm.units == "mm" and abs(mm.radius - 1000 * m.radius) < 1e-9 * mm.radius


def test_builtins_have_their_analytic_volumes():
    assert make("block-pocket").volume == pytest.approx(60 * 40 * 20 - 30 * 20 * 10, rel=1e-12)
    assert make("l-bracket").volume == pytest.approx((40 * 30 - 30 * 20) * 20, rel=1e-12)
    assert make("tetrahedron").volume == pytest.approx(20**3 / 6, rel=1e-12)

    # 16-gon prisms: area (n/2) r^2 sin(2 pi / n).
    def prism(r, length):
        return 8 * r * r * np.sin(2 * np.pi / 16) * length

    assert make("stepped-shaft").volume == pytest.approx(prism(10, 20) + prism(6, 25), rel=1e-9)
    for name in names():
        m = make(name)
        d = np.linalg.norm(m.vertices - m.centroid, axis=1)
        assert m.radius == d.max()


def test_centroid_is_the_volume_centroid():
    # The L-bracket's cells, by hand: areas 100, 300, 200 at x 5, 25, 5 and y 5, 5, 20.
    assert np.allclose(make("l-bracket").centroid, [15, 10, 10], atol=1e-12)


def test_transformed_rotates_about_the_centroid_then_translates():
    m = make("tetrahedron")
    r = np.array([0.1, -0.2, 0.3])
    v = m.transformed([1, 2, 3, *r])
    expect = (m.vertices - m.centroid) @ rotation_matrix(r).T + m.centroid + [1, 2, 3]
    assert np.allclose(v, expect, atol=1e-12)
    assert np.allclose(v.mean(0) - m.vertices.mean(0), [1, 2, 3], atol=1e-9)


BAD = [
    ("open", lambda v, f: (v, f[:-1]), "not watertight"),
    ("flipped one face", lambda v, f: (v, np.vstack([f[:-1], f[-1:, ::-1]])), "consistently"),
    ("nan", lambda v, f: (np.where(np.arange(len(v))[:, None] == 0, np.nan, v), f), "finite"),
    ("index", lambda v, f: (v, np.where(f == f.max(), len(v) + 5, f)), "outside the"),
    ("shape", lambda v, f: (v[:, :2], f), "(n, 3)"),
    ("few", lambda v, f: (v[:4], f[:2] % 4), "not watertight"),
]


@pytest.mark.parametrize("label,mutate,message", BAD, ids=[b[0] for b in BAD])
def test_bad_meshes_raise_one_line_part_errors(label, mutate, message):
    c = cube()
    v, f = mutate(c.vertices.copy(), c.faces.copy())
    with pytest.raises(PartError) as info:
        Mesh(v, f, name="bad")
    text = str(info.value)
    assert message in text and "\n" not in text and "'bad'" in text


def test_two_bodies_are_refused():
    a, b = cube(), cube()
    v = np.vstack([a.vertices, b.vertices + 20])
    f = np.vstack([a.faces, b.faces + len(a.vertices)])
    with pytest.raises(PartError, match="2 separate bodies"):
        Mesh(v, f)


def test_inside_out_mesh_is_flipped_with_a_note():
    c = cube()
    m = Mesh(c.vertices, c.faces[:, ::-1])
    assert m.volume == pytest.approx(1000.0) and any("flipped" in n for n in m.notes)
    centers = m.triangles.mean(axis=1) - m.centroid
    assert (np.einsum("ij,ij->i", m.face_normals, centers) > 0).all()


def test_degenerate_faces_refused_unless_kept():
    c = cube()
    v = c.vertices.copy()
    a, b, k = c.faces[0]
    v[k] = 0.5 * (v[a] + v[b])  # face 0 collapses onto its edge a-b: collinear corners
    with pytest.raises(PartError, match="degenerate .* first 0"):
        Mesh(v, c.faces)


@pytest.mark.parametrize("name", ["diff_ring.stl", "diff_carrier.stl"])
def test_pybullet_slivers_refused_by_default_kept_on_request(name):
    path = DATA / "differential" / name
    with pytest.raises(PartError, match="slivers='keep'"):
        Mesh.from_file(path)
    m = Mesh.from_file(path, slivers="keep")
    assert m.degenerate.any() and not m.facets.usable.all()
    assert (m.face_normals[m.degenerate] == 0).all()


@pytest.mark.parametrize("name", ["d435i.stl", "xavier.stl"])
def test_pybullet_multi_body_meshes_refused(name):
    with pytest.raises(PartError, match="not watertight|separate bodies"):
        Mesh.from_file(DATA / "quadruped" / "microtaur" / name, units="m")


def test_file_errors(tmp_path):
    with pytest.raises(PartError, match="not a mesh file"):
        Mesh.from_file(tmp_path / "x.dxf")
    with pytest.raises(PartError, match="no such file"):
        Mesh.from_file(tmp_path / "x.stl")
    bad = tmp_path / "bad.obj"
    bad.write_text("this is not an obj\n")
    with pytest.raises(PartError):
        Mesh.from_file(bad)
    with pytest.raises(PartError, match="unknown spatial part"):
        make("dodecahedron")


def test_broken_stl_files_are_named_for_what_is_wrong(tmp_path):
    """Found by review: a truncated binary STL was refused as "No module named
    'charset_normalizer'" (trimesh's fallback to text), which sends users to pip."""
    import trimesh

    whole = tmp_path / "box.stl"
    trimesh.creation.box((10, 10, 10)).export(whole)
    data = whole.read_bytes()
    assert Mesh.from_file(whole).n_faces == 12
    cut = tmp_path / "cut.stl"
    cut.write_bytes(data[:-20])
    expected = r"header counts 12 triangles \(684 bytes\), the file has 664 bytes"
    with pytest.raises(PartError, match=expected):
        Mesh.from_file(cut)
    noise = tmp_path / "noise.stl"
    noise.write_bytes(np.random.default_rng(0).bytes(3000))
    with pytest.raises(PartError, match="not a valid binary STL"):
        Mesh.from_file(noise)
    tiny = tmp_path / "tiny.stl"
    tiny.write_bytes(b"\x00" * 10)
    with pytest.raises(PartError, match="shorter than a binary STL's 84-byte header"):
        Mesh.from_file(tiny)


def test_facets_merge_only_coplanar_neighbours():
    f = make("block-pocket").facets
    assert len(f) == 11 and f.sizes.sum() == 92
    assert np.isclose(f.areas.sum(), make("block-pocket").trimesh.area)
    # Each facet's triangles share its plane exactly.
    m = make("block-pocket")
    for k in range(len(f)):
        tri = m.triangles[f.members[k]].reshape(-1, 3)
        assert np.abs(tri @ f.normals[k] - f.offsets[k]).max() <= 1e-12 * m.radius
        assert abs(f.polygon(k).area - f.areas[k]) <= 1e-9 * f.areas[k]


@pytest.mark.parametrize(
    "angle,merged", [(1e-10, True), (1e-8, True), (2 * NORMAL_ATOL, False), (1e-4, False)]
)
def test_facet_tolerances(angle, merged):
    # The cube's top square is two triangles on a diagonal hinge: lift the corner off
    # the hinge so one half tilts by `angle` (its distance to the hinge is 10 / sqrt 2).
    # The far corner then leaves the other half's plane by 7.07 angle. The noise floor
    # is float32 storage: STORED_RTOL of the largest coordinate (10 here), 4.8e-6, so
    # angle 1e-8 (7e-8 off) merges and 2e-6 (1.4e-5 off, though within NORMAL_ATOL
    # plus the tilt that noise allows) does not: both tests must pass to merge.
    c = cube(10.0)
    tops = np.flatnonzero(c.face_normals[:, 2] > 0.9)
    hinge = set(c.faces[tops[0]]) & set(c.faces[tops[1]])
    corner = next(i for i in c.faces[tops[0]] if i not in hinge)
    v = c.vertices.copy()
    v[corner, 2] += np.tan(angle) * 10 / np.sqrt(2)
    m = Mesh(v, c.faces)
    assert (m.facets.face_facet[tops[0]] == m.facets.face_facet[tops[1]]) == merged
    assert len(m.facets) == (6 if merged else 7)


def test_patches_join_neighbours_within_the_patch_angle_only():
    from planner.spatial.patches import PATCH_ANGLE
    from planner.spatial.shapes import revolved

    # A 16-sided shaft's panels turn 22.5 degrees (< 25): each cylinder is one patch, and
    # the 90-degree edges to the caps and the step separate them.
    p = Mesh.builtin("stepped-shaft").patches
    assert sorted(p.sizes.tolist()) == [16, 16, 32, 32, 32]
    assert math.radians(22.5) < PATCH_ANGLE < math.radians(30)
    # 12 sides turn 30 degrees: every side panel (2 triangles) is a patch of its own.
    p12 = revolved([[0, 0], [10, 0], [10, 20], [0, 20]], 12, "prism12").patches
    assert sorted(p12.sizes.tolist()) == [2] * 12 + [12, 12]


def _scaled_stl(tmp_path, path, factor, name):
    import trimesh

    tm = trimesh.load(path)
    tm.apply_scale(factor)
    out = tmp_path / f"{name}.stl"
    tm.export(out)  # binary STL: float32 vertices, rounded afresh in each unit
    return out


@pytest.mark.parametrize("name", ["toe_brake", "fr12_h101"])
def test_facets_and_candidates_do_not_depend_on_the_unit(tmp_path, name):
    # The same real mesh written to STL in mm, in and m: float32 rounds it differently
    # in each, and neither the facets nor the candidate probes may notice.
    from scipy.spatial import cKDTree

    from planner.spatial.probes import spatial_candidates

    src = Path(pybullet_data.getDataPath()) / "quadruped" / "microtaur" / f"{name}.stl"
    per_mm = {"mm": 1.0, "in": 1 / 25.4, "m": 1e-3}
    got = {}
    for unit, f in per_mm.items():
        mesh = Mesh.from_file(_scaled_stl(tmp_path, src, 1000.0 * f, f"{name}_{unit}"), units=unit)
        cands = spatial_candidates(mesh, 0.5 * f)
        got[unit] = (mesh.facets.face_facet, cands.contacts / f, cands.directions, mesh.radius / f)
    facets, contacts, dirs, radius = got["mm"]
    for unit in ("in", "m"):
        assert np.array_equal(got[unit][0], facets), unit
        assert got[unit][1].shape == contacts.shape, unit
        # The same set, up to the rounding of the file (float32: 6e-8 relative) and of
        # the maths; the order of contacts that tie in x may differ.
        gap, match = cKDTree(got[unit][1]).query(contacts)
        assert np.array_equal(np.sort(match), np.arange(len(contacts))), unit
        assert gap.max() <= 1e-6 * radius, unit
        assert np.abs(got[unit][2][match] - dirs).max() <= 1e-5, unit
