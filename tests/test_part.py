"""Parts: validation, geometry, loaders, built-ins."""

from __future__ import annotations

import json
import math

import ezdxf
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from planner.planar import shapes
from planner.planar.part import Part, PartError, builtin_names
from planner.planar.shapes import FIXED


@pytest.mark.parametrize(
    "vertices, message",
    [
        ([[0, 0], [1, 0]], "at least 3 vertices"),
        ([[0, 0], [1, 0], [np.nan, 1]], "vertex 2 is not finite"),
        ([[0, 0], [1, 0], ["a", 1]], "numbers"),
        ([[0, 0], [1, 1], [2, 2], [3, 3]], "zero area"),
        ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "N x 2"),
        ([[0, 0], [4, 4], [4, 0], [0, 2]], "self-intersection: edge 0"),
        # A symmetric bowtie has zero signed area, but the crossing is the problem.
        ([[0, 0], [2, 2], [2, 0], [0, 2]], r"self-intersection: edge 0 .* at \(1, 1\)"),
        ([[0, 0], [4, 0], [4, 4], [0, 4], [6, 2]], "self-intersection"),
    ],
)
def test_bad_outlines_raise_part_error_naming_the_problem(vertices, message):
    with pytest.raises(PartError, match=message):
        Part(vertices)


def test_self_intersection_names_edges_and_crossing_point():
    with pytest.raises(PartError) as exc:
        Part([[0, 0], [4, 4], [4, 0], [0, 2]])
    assert "edge 0" in str(exc.value) and "edge 2" in str(exc.value)
    assert "(1.33333, 1.33333)" in str(exc.value)


def test_cleaning_is_reported_in_notes():
    p = Part([[0, 0], [0, 10], [0, 10], [10, 10], [10, 5], [10, 0], [0, 0]])
    assert p.n_edges == 4
    joined = " ".join(p.notes)
    assert "duplicate" in joined and "collinear" in joined and "clockwise" in joined
    assert p.area > 0


def test_geometry_of_a_rectangle():
    p = Part([[0, 0], [40, 0], [40, 25], [0, 25]])
    assert_allclose(p.centroid, [20, 12.5], atol=1e-12)
    assert_allclose(p.radius, np.hypot(20, 12.5), rtol=1e-12)
    assert_allclose(p.normals, [[0, -1], [1, 0], [0, 1], [-1, 0]], atol=1e-15)
    assert p.is_convex
    assert p.edges.shape == (4, 2, 2)


def test_centroid_far_from_origin_is_accurate():
    base = np.array(FIXED["l-bracket"])
    p0, p1 = Part(base), Part(base + 1e7)
    assert_allclose(p1.centroid - 1e7, p0.centroid, atol=1e-6)


def test_transform_rotates_about_centroid_then_translates():
    p = Part.builtin("triangle")
    moved = p.transformed([1.0, -2.0, 0.3])
    assert_allclose(moved.mean(0) - p.vertices.mean(0), [1.0, -2.0], atol=1e-12)
    d0 = np.linalg.norm(p.vertices - p.centroid, axis=1)
    d1 = np.linalg.norm(moved - (p.centroid + [1.0, -2.0]), axis=1)
    assert_allclose(d0, d1, rtol=1e-12)


@pytest.mark.parametrize("name", [n for n in builtin_names() if ":" not in n])
def test_fixed_builtins_are_valid_small_parts(name):
    p = Part.builtin(name)
    assert 5 < p.radius < 60 and p.units == "mm"


def test_families_and_their_sizes():
    assert Part.builtin("gear:17").n_edges == 68
    star = Part.builtin("random:300:1:star")
    twist = Part.builtin("random:300:1:twist")
    assert star.n_edges == twist.n_edges == 300
    # A star-shaped radial polygon: every ray from the origin meets the outline once.
    assert star.polygon.contains(__import__("shapely").Point(0, 0))
    assert Part.builtin("random:300:1").name.startswith("random:300:1:")
    assert Part.builtin("random:100000:2").n_edges == 100_000


def test_twisted_random_polygon_is_not_star_shaped_about_its_centroid():
    """Polar angle about the centroid turns back somewhere: a ray crosses 3+ times."""
    for seed in range(3):
        p = Part.builtin(f"random:400:{seed}:twist")
        rel = p.vertices - p.centroid
        turn = np.diff(np.unwrap(np.arctan2(rel[:, 1], rel[:, 0])))
        assert (turn < 0).any() and (turn > 0).any()
    star = Part.builtin("random:400:0:star")
    rel = star.vertices
    assert (np.diff(np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))) > 0).all()


@pytest.mark.parametrize("spec", ["nosuch", "gear:x", "gear:2", "random:2:1", "random:10:1:odd"])
def test_bad_builtin_names(spec):
    with pytest.raises(PartError):
        Part.builtin(spec)


def test_json_wkt_geojson_loaders(tmp_path):
    verts = [[0, 0], [30, 0], [30, 20], [0, 20]]
    (tmp_path / "a.json").write_text(
        json.dumps({"name": "plate", "units": "mm", "vertices": verts})
    )
    assert Part.from_file(tmp_path / "a.json").name == "plate"
    (tmp_path / "b.wkt").write_text("POLYGON ((0 0, 30 0, 30 20, 0 20, 0 0), (5 5, 6 5, 6 6, 5 5))")
    b = Part.from_file(tmp_path / "b.wkt")
    assert b.area == 600 and any("hole" in n for n in b.notes)
    gj = {
        "type": "Feature",
        "properties": {"name": "g"},
        "geometry": {"type": "Polygon", "coordinates": [verts + [verts[0]]]},
    }
    (tmp_path / "c.geojson").write_text(json.dumps(gj))
    assert Part.from_file(tmp_path / "c.geojson").name == "g"


@pytest.mark.parametrize(
    "content, suffix, message",
    [
        ("{", ".json", "not valid JSON"),
        ('{"x": 1}', ".json", "expected"),
        ("POLYGON ((0 0, 1", ".wkt", "not valid WKT"),
        ("", ".stl", "unknown part file type"),
    ],
)
def test_loader_errors(tmp_path, content, suffix, message):
    path = tmp_path / f"p{suffix}"
    path.write_text(content)
    with pytest.raises(PartError, match=message):
        Part.from_file(path)


def test_missing_file(tmp_path):
    with pytest.raises(PartError, match="no such file"):
        Part.from_file(tmp_path / "missing.dxf")


def _dxf_rounded_plate(path, shuffle_seed=0):
    """A 40 x 20 plate with rounded right corners, as unordered, mixed-direction pieces."""
    doc = ezdxf.new()
    msp = doc.modelspace()
    r = 5.0
    pieces = [
        ("line", (0, 0), (35, 0)),
        ("arc", (35, 5), r, 270, 360),
        ("line", (40, 5), (40, 15)),
        ("arc", (35, 15), r, 0, 90),
        ("line", (0, 20), (35, 20)),  # reversed relative to the loop
        ("line", (0, 0), (0, 20)),  # reversed too
    ]
    order = np.random.default_rng(shuffle_seed).permutation(len(pieces))
    for k in order:
        kind, *args = pieces[k]
        if kind == "line":
            msp.add_line(args[0], args[1])
        else:
            msp.add_arc(args[0], args[1], args[2], args[3])
    msp.add_circle((10, 10), 2.0)  # a hole: a smaller closed loop
    doc.saveas(path)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dxf_unordered_lines_and_arcs_chain_to_the_outline(tmp_path, seed):
    path = tmp_path / "plate.dxf"
    _dxf_rounded_plate(path, seed)
    p = Part.from_file(path)
    exact_area = 40 * 20 - 2 * (5 * 5 - np.pi * 25 / 4)
    assert_allclose(p.area, exact_area, rtol=2e-3)
    assert_allclose(p.vertices.min(0), [0, 0], atol=1e-9)
    assert_allclose(p.vertices.max(0), [40, 20], atol=1e-3)
    assert any("1 hole(s)" in n for n in p.notes)


def test_dxf_without_closed_loop(tmp_path):
    doc = ezdxf.new()
    doc.modelspace().add_line((0, 0), (1, 0))
    doc.modelspace().add_line((1, 0), (1, 1))
    doc.saveas(tmp_path / "open.dxf")
    with pytest.raises(PartError, match="no closed loop"):
        Part.from_file(tmp_path / "open.dxf")


def test_dxf_lwpolyline(tmp_path):
    doc = ezdxf.new()
    doc.modelspace().add_lwpolyline([(0, 0), (10, 0), (10, 10), (0, 10)], close=True)
    doc.saveas(tmp_path / "sq.dxf")
    assert Part.from_file(tmp_path / "sq.dxf").area == pytest.approx(100)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(3, 40),
    seed=st.integers(0, 10_000),
    scale=st.floats(0.1, 1000),
)
def test_hypothesis_radial_polygons_validate_and_keep_their_area(n, seed, scale):
    rng = np.random.default_rng(seed)
    a = np.sort(rng.uniform(0, 2 * np.pi, n))
    if np.diff(np.concatenate([a, [a[0] + 2 * np.pi]])).max() >= np.pi:
        a = 2 * np.pi * (np.arange(n) + 0.5 * rng.random(n)) / n
    r = scale * rng.uniform(0.5, 1.5, n)
    pts = np.column_stack([r * np.cos(a), r * np.sin(a)])
    try:
        p = Part(pts)
    except PartError as exc:
        assert "collinear" in str(exc) or "zero area" in str(exc)
        return
    import shapely

    assert_allclose(p.area, shapely.Polygon(pts).area, rtol=1e-9)
    assert p.polygon.is_valid


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: shapes.gear(True), "must be an integer, got bool"),
        (lambda: shapes.gear(5.0), "must be an integer, got float"),
        (lambda: shapes.gear(10**9), "must be in 3..100000"),
        (lambda: shapes.gear(5, -2.0), "module must be a positive"),
        (
            lambda: shapes.random_polygon(5, -1),
            "SEED must be in 0..",
        ),
        (
            lambda: shapes.random_polygon(5, 1, radius=np.nan),
            "radius must be a positive",
        ),
    ],
)
def test_shape_builders_check_their_arguments(call, message):
    with pytest.raises(PartError, match=message):
        call()


@pytest.mark.parametrize(
    "args, message",
    [
        (([[0, 0], [1, 0], [0, 1]], [[np.inf, 0]], [[1, 0]]), "ray starts must be finite"),
        (([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 1]], [[1, 0]]), "2 ray starts but 1"),
        (([[0, 0]], [[0, 0]], [[1, 0]]), "at least 2 rows"),
        (([[0, np.nan], [1, 0]], [[0, 0]], [[1, 0]]), "vertices must be finite"),
    ],
)
def test_first_hit_rejects_bad_arrays_without_warnings(args, message):
    from planner.errors import PlanError
    from planner.raycast import first_hit

    with pytest.raises((PartError, PlanError), match=message):
        first_hit(*(np.asarray(a, float) for a in args))


@pytest.mark.parametrize(
    "n, sigma, radius, message",
    [(-1, 0.5, 1.0, "n must be"), (3, np.nan, 1.0, "sigma must be"), (3, 0.5, 0.0, "radius")],
)
def test_sample_ball_rejects_bad_parameters(n, sigma, radius, message):
    from planner.errors import PlanError
    from planner.raycast import sample_ball

    with pytest.raises(PlanError, match=message):
        sample_ball(np.random.default_rng(0), n, sigma, radius)


def _disc_part(r=10.0, n=400, units="mm"):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return Part(np.column_stack([np.cos(t), np.sin(t)]) * r, units=units, curves=1e-3 * r)


def test_converted_scales_arcs_and_keeps_them():
    mm = _disc_part()
    inch = mm.converted("in")
    assert inch.units == "in" and [f.kind for f in inch.boundary] == ["arc"]
    assert inch.boundary[0].radius == pytest.approx(10 / 25.4, rel=1e-12)
    assert_allclose(inch.vertices, mm.vertices / 25.4, rtol=1e-12)
    with pytest.raises(PartError, match="unknown length unit"):
        mm.converted("furlong")


def test_fine_vertices_lie_on_the_arcs_and_keep_the_polygon_vertices():
    p = _disc_part(n=60)  # chords sag 0.0137: within 3 fit tolerances of 0.01
    assert p.has_arcs
    fine = p.fine_vertices(1e-5)
    assert_allclose(np.hypot(*fine.T), 10.0, rtol=1e-12)
    # Every polygon vertex is kept, in order; the chords now sag at most 1e-5.
    assert set(map(tuple, p.vertices.round(12))) <= set(map(tuple, fine.round(12)))
    half = np.hypot(*np.diff(np.vstack([fine, fine[:1]]), axis=0).T).max() / 2
    assert 10 - math.sqrt(100 - half * half) <= 1e-5 * (1 + 1e-9)
    square = Part([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert square.fine_vertices(1e-9) is square.vertices


def test_fine_vertices_leave_off_circle_vertices_out_of_the_arcs():
    # A slot whose rounded ends are drawn with vertices jittered off their circles (as a
    # CAD export flattened within a tolerance): inside each arc only circle points are
    # meshed, so a simulated beam reads the arc model, not the jitter.
    rng = np.random.default_rng(3)
    t = np.linspace(-np.pi / 2, np.pi / 2, 25)
    cap = np.column_stack([np.cos(t), np.sin(t)]) * 5.0
    jitter = 1.0 + rng.uniform(-1e-3, 1e-3, (len(t), 1))
    jitter[[0, -1]] = 1.0  # the junctions with the straight sides
    right = cap * jitter + [10.0, 0.0]
    p = Part(np.vstack([right, -right]), curves=0.01)  # the left cap: right turned 180 deg
    assert sum(f.kind == "arc" for f in p.boundary) == 2
    fine = p.fine_vertices(1e-6)
    corners = {tuple(v) for v in p.vertices[p.edge_feature != np.roll(p.edge_feature, 1)]}
    for f in (f for f in p.boundary if f.kind == "arc"):
        d = np.abs(np.hypot(*(fine - f.center).T) - f.radius)
        near = np.hypot(*(fine - f.center).T) < f.radius + 0.5
        off = [tuple(v) for v in fine[near & (d > 1e-9 * p.radius)]]
        assert set(off) <= corners, "only junction vertices may lie off a circle"
    assert shapely.Polygon(fine).is_valid


@pytest.mark.parametrize(
    "boundary, fragment",
    [
        ([{"kind": "spline"}], "boundary feature must be"),
        (
            [{"kind": "arc", "center": [0, 0], "radius": -1, "start_angle": 0, "end_angle": 1}],
            "radius > 0",
        ),
        ([{"kind": "line", "start": [0, "a"], "end": [1, 0]}], "2 finite numbers"),
    ],
)
def test_bad_boundary_features_are_one_line_errors(boundary, fragment):
    from planner.planar.features import feature_from_dict

    with pytest.raises(PartError, match=fragment):
        [feature_from_dict(f) for f in boundary]
