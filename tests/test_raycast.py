"""The ray-casting backends held to each other (planner.raycast, sim.physics.raycast).

Each backend is exact in its own terms, so where two of them cast against the same
surface they must agree: the polygon backend and the triangles of the part extruded to
a prism, for rays in the plane; pybullet and the exact triangles on a mesh, within the
tolerance Bullet adds at triangle edges, in a batch of exactly 16384 rays (the size at
which a single rayTestBatch silently returns nothing).
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import trimesh

from planner import Part
from planner.raycast import PolygonCaster, RayCaster, TriangleCaster, first_hit
from planner.spatial.mesh import Mesh
from sim.physics.mesh_scene import MeshScene
from sim.physics.raycast import BulletCaster
from sim.physics.scene import MAX_RAYS_PER_BATCH

POLYGONS = ["l-bracket", "t-slot", "star", "random:14:3"]
PLANAR_POSES = [(0.0, 0.0, 0.0), (0.7, -0.4, 0.3)]


def _planar_rays(part, n, rng):
    """Rays from anywhere in a box twice the part's size (inside the part too)."""
    R = part.radius
    starts = part.centroid + rng.uniform(-2 * R, 2 * R, (n, 2))
    a = rng.uniform(0, 2 * np.pi, n)
    return starts, np.column_stack([np.cos(a), np.sin(a)])


def _prism(vertices_2d, height):
    """The polygon extruded by trimesh, its caps from shapely's constrained Delaunay
    triangles (trimesh's own triangulation needs an engine this project does not ship)."""
    v = np.asarray(vertices_2d, float)
    index = {tuple(p): i for i, p in enumerate(v.tolist())}
    tris = shapely.constrained_delaunay_triangles(shapely.Polygon(v)).geoms
    faces = [[index[tuple(q)] for q in np.asarray(t.exterior.coords)[:3].tolist()] for t in tris]
    return trimesh.creation.extrude_triangulation(v, np.array(faces), height)


def _in_plane(starts, dirs, z):
    return np.column_stack([starts, np.full(len(starts), z)]), np.column_stack(
        [dirs, np.zeros(len(dirs))]
    )


@pytest.mark.parametrize("name", POLYGONS)
@pytest.mark.parametrize("pose", PLANAR_POSES)
def test_polygon_backend_matches_the_triangles_of_its_extruded_prism(name, pose):
    part = Part.builtin(name)
    assert not part.has_arcs  # straight walls: the prism is the part, exactly
    rng = np.random.default_rng(7)
    starts, dirs = _planar_rays(part, 2000, rng)
    flat = PolygonCaster(part, pose).cast(starts, dirs)
    prism = _prism(part.transformed(pose), 2.0)
    tri = TriangleCaster(prism.vertices, prism.faces).cast(*_in_plane(starts, dirs, 1.0))
    # Both ways the rays must meet walls and miss: a test that only saw misses could pass.
    assert 0.1 < flat.hit.mean() < 0.9
    np.testing.assert_array_equal(tri.hit, flat.hit)
    np.testing.assert_allclose(tri.distance[flat.hit], flat.distance[flat.hit], atol=1e-9)
    # The triangle hit is a side wall of the feature hit: its normal is the feature's.
    k = flat.hit
    lines = [part.boundary[f] for f in flat.feature[k]]
    wall = np.array([np.subtract(f.end, f.start) for f in lines])
    th = pose[2]
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    wall = wall @ rot.T
    normals = prism.face_normals[tri.feature[k]]
    assert np.abs(normals[:, 2]).max() < 1e-12
    np.testing.assert_allclose(np.einsum("ij,ij->i", normals[:, :2], wall), 0.0, atol=1e-9)


@pytest.mark.parametrize("name", POLYGONS)
def test_polygon_backend_matches_first_hit_on_the_moved_vertices(name):
    # The feature caster (segments of part.boundary, moved) against the vertex caster
    # (edges of part.transformed): two routes to the same polygon at the same pose.
    part = Part.builtin(name)
    starts, dirs = _planar_rays(part, 2000, np.random.default_rng(3))
    pose = PLANAR_POSES[1]
    hits = PolygonCaster(part, pose).cast(starts, dirs)
    t, _ = first_hit(part.transformed(pose), starts, dirs)
    assert hits.hit.mean() > 0.1
    np.testing.assert_allclose(hits.distance, t, atol=1e-9)


def test_polygon_arcs_match_a_finely_chorded_prism_within_the_sagitta():
    t = np.linspace(0, np.pi, 33)
    half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    assert [f.kind for f in half_disc.boundary] == ["arc", "line"]
    sagitta = 1e-5 * half_disc.radius
    pose = (0.3, 0.2, 0.4)
    starts, dirs = _planar_rays(half_disc, 4000, np.random.default_rng(5))
    flat = PolygonCaster(half_disc, pose).cast(starts, dirs)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    cen = np.asarray(half_disc.centroid)
    # Moved about the half disc's own centroid (the chorded polygon's lies elsewhere).
    moved = (half_disc.fine_vertices(sagitta) - cen) @ rot.T + cen + pose[:2]
    prism = _prism(moved, 1.0)
    tri = TriangleCaster(prism.vertices, prism.faces).cast(*_in_plane(starts, dirs, 0.5))
    arc = flat.feature == 0
    assert arc.sum() > 500
    # A chord lies within the sagitta inside its arc: along a ray that meets the arc at
    # incidence cos(a) the chorded reading differs by at most sagitta / cos(a) (longer
    # from outside, shorter from a start inside the part).
    center = cen + pose[:2] + rot @ (np.asarray(half_disc.boundary[0].center) - cen)
    p = starts[arc] + flat.distance[arc, None] * dirs[arc]
    n = (p - center) / 10.0
    cos_in = np.abs(np.einsum("ij,ij->i", n, dirs[arc]))
    steep = cos_in > 0.05  # grazing rays may slip past the chords: compared below
    both = tri.hit[arc][steep]
    assert both.all()
    gap = tri.distance[arc][steep] - flat.distance[arc][steep]
    assert (np.abs(gap) <= sagitta / cos_in[steep] + 1e-9).all() and np.abs(gap).max() > 0
    line = flat.feature == 1
    np.testing.assert_allclose(tri.distance[line], flat.distance[line], atol=1e-9)


def _edge_distance(points, vertices, faces):
    """Distance from each point to the nearest edge of the triangles."""
    e = np.unique(
        np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), 1), axis=0
    )
    a, b = vertices[e[:, 0]], vertices[e[:, 1]]
    ab = b - a
    rel = points[:, None, :] - a[None]
    u = np.clip(np.einsum("pei,ei->pe", rel, ab) / np.einsum("ei,ei->e", ab, ab), 0.0, 1.0)
    return np.linalg.norm(rel - u[..., None] * ab[None], axis=2).min(axis=1)


@pytest.mark.parametrize("name", ["block-pocket", "tetrahedron"])
def test_pybullet_backend_matches_exact_triangles_in_one_16384_ray_batch(name):
    mesh = Mesh.builtin(name)
    n = MAX_RAYS_PER_BATCH + 1  # 16384: one rayTestBatch of this size returns nothing
    rng = np.random.default_rng(11)
    R, c = mesh.radius, mesh.centroid
    u = rng.normal(size=(n, 3))
    origins = c + 2 * R * u / np.linalg.norm(u, axis=1, keepdims=True)
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    margin = 0.3 * (hi - lo)  # aim around the part too, so that rays miss it as well
    dirs = rng.uniform(lo - margin, hi + margin, (n, 3)) - origins
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pose = np.array([0.4, -0.3, 0.2, 0.05, -0.02, 0.1])
    exact_caster = TriangleCaster.of(mesh, pose)
    exact = exact_caster.cast(origins, dirs)
    with MeshScene(mesh) as scene:
        scene.set_pose(pose)
        bullet_caster = BulletCaster(scene, reach=4 * R)
        bullet = bullet_caster.cast(origins, dirs)
        part_id = scene.part_id
    assert isinstance(exact_caster, RayCaster) and isinstance(bullet_caster, RayCaster)
    assert len(bullet) == n and 0.2 < exact.hit.mean() < 0.99
    assert (bullet.feature[bullet.hit] == part_id).all()
    gap = np.abs(
        np.where(exact.hit, exact.distance, 0.0) - np.where(bullet.hit, bullet.distance, 0.0)
    )
    agree = (exact.hit == bullet.hit) & (gap <= 1e-9 * R)
    # Where they differ, Bullet's edge tolerance is why: the nearer of the two hits lies
    # within about 1e-4 of a triangle's size of an edge of the mesh.
    odd = np.flatnonzero(~agree)
    assert len(odd) <= 1e-3 * n
    if len(odd):
        near = np.fmin(exact.distance[odd], bullet.distance[odd])
        points = origins[odd] + near[:, None] * dirs[odd]
        v = mesh.transformed(pose)
        size = np.linalg.norm(v[mesh.faces] - v[mesh.faces][:, [1, 2, 0]], axis=2).max()
        assert (_edge_distance(points, v, mesh.faces) <= 2e-4 * size).all()
