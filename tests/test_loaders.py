"""Every bad part input ends as one PartError with a one-line message naming the problem."""

from __future__ import annotations

import json
import math
import warnings

import ezdxf
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.errors import PartError
from planner.io import loaders, registry
from planner.planar.outline import MAX_COORDINATE
from planner.planar.part import Part
from planner.planar.part import PartError as PartErrorFromPart

SQUARE = [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]
POLY = {"type": "Polygon", "coordinates": [SQUARE]}


def _feature(geometry=POLY, **extra):
    return {"type": "Feature", "properties": {}, "geometry": geometry, **extra}


def _raise_one_line(call) -> str:
    """The PartError message of ``call()``, checked to be one line and warning-free."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(PartError) as exc:
            call()
    message = str(exc.value)
    assert "\n" not in message and message.strip() == message and message
    return message


# (suffix, file content, fragment the message must contain). JSON content is a Python
# object dumped with allow_nan, so float("nan") becomes the NaN token json.loads accepts.
BAD_FILES = [
    # GeoJSON structure
    (".geojson", {"type": "Feature", "properties": {}}, "has no 'geometry' member"),
    (".geojson", _feature(properties=[]), "properties must be an object or null, got list"),
    (".geojson", {"type": "FeatureCollection", "features": {}}, "'features' must be a list"),
    (".geojson", {"type": "FeatureCollection", "features": []}, "has no features"),
    (".geojson", {"type": "FeatureCollection", "features": [1]}, "feature 0 is not a GeoJSON"),
    (".geojson", {"type": "Banana"}, "unknown GeoJSON geometry type 'Banana'"),
    (".geojson", {"type": 5}, "unknown GeoJSON geometry type 5"),
    (".geojson", _feature(None), "the Feature has a null geometry"),
    (
        ".geojson",
        {"type": "FeatureCollection", "features": [_feature(None)]},
        "no feature of the FeatureCollection has a Polygon",
    ),
    (".geojson", _feature([1, 2]), "a geometry must be an object, got list"),
    (".geojson", {"type": "Point", "coordinates": [1, 2]}, "is a Point, not a Polygon"),
    (".geojson", {"type": "Polygon", "coordinates": []}, "the polygon is empty"),
    (".geojson", {"type": "Polygon", "coordinates": 7}, "coordinates must be a list of rings"),
    (".geojson", {"type": "Polygon", "coordinates": [7]}, "ring 0 must be a list of positions"),
    (".geojson", {"type": "MultiPolygon", "coordinates": []}, "the polygon is empty"),
    (".geojson", {"type": "MultiPolygon", "coordinates": {}}, "must be a list of polygons"),
    (
        ".geojson",
        {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [math.nan, 1], [0, 0]]]},
        "ring 0: vertex 2 is not finite",
    ),
    (
        ".geojson",
        {"type": "Polygon", "coordinates": [[[0, 0], [1e308, 0], [1e308, 1e308], [0, 0]]]},
        "vertex 1 is out of range",
    ),
    (
        ".geojson",
        {"type": "Polygon", "coordinates": [[[0, 0], [1, 0, 0, 0], [0, 1]]]},
        "N x 2",
    ),
    (".geojson", _feature(properties={"units": 25.4}), "'units' must be a string, got float"),
    (".geojson", _feature(properties={"name": ""}), "'name' must be a non-empty single line"),
    # WKT
    (".wkt", "MULTIPOLYGON EMPTY", "the polygon is empty"),
    (".wkt", "POLYGON EMPTY", "the polygon is empty"),
    (".wkt", "POINT (1 2)", "expected a POLYGON or MULTIPOLYGON, got Point"),
    (".wkt", "POLYGON ((0 0, 1 0, nan 1, 0 0))", "vertex 2 is not finite"),
    (".wkt", "POLYGON ((0 0, 1e308 0, 1e308 1e308, 0 0))", "vertex 1 is out of range"),
    (".wkt", "POLYGON ((0 0, 1e400 0, 0 1, 0 0))", "vertex 1 is not finite"),
    (".wkt", "POLYGON ((0 0, 2 2, 2 0, 0 2, 0 0))", "self-intersection: edge 0"),
    (".wkt", "POLYGON ((0 0, 1", "not valid WKT"),
    (".wkt", "", "not valid WKT"),
    # JSON parts
    (".json", {"vertices": [["0", "0"], ["1", "0"], ["0", "1"]]}, "vertex 0 must be a pair of"),
    (".json", {"vertices": [[True, False], [1, 0], [0, 1]]}, "vertex 0 must be a pair of"),
    (".json", {"vertices": [[0, 0], [1, 0], [0, None]]}, "vertex 2 must be a pair of"),
    (".json", {"vertices": [[[0, 0]], [1, 0], [0, 1]]}, "N x 2 array of numbers: vertex 0"),
    (".json", {"vertices": [[0, 0], [1, 0], [0, 1, 2]]}, "N x 2 array of numbers: vertex 2"),
    (".json", {"vertices": [0, 1, 2]}, "N x 2 array of numbers: vertex 0 is 0"),
    (".json", {"vertices": "abc"}, "must be a list of [x, y] pairs of numbers, got str"),
    (".json", {"vertices": {"x": 1}}, "got dict"),
    (".json", {"vertices": None}, "got NoneType"),
    (".json", {"vertices": True}, "got bool"),
    (".json", {"vertices": []}, "at least 3 vertices, got 0"),
    (".json", {"vertices": [[0, 0], [1, 0]]}, "at least 3 vertices, got 2"),
    (".json", {"vertices": [[0, 0], [0, 0], [0, 0]]}, "at least 3 distinct vertices, got 1"),
    (".json", {"vertices": [[0, 0], [1, 0], [1, 0], [0, 0]]}, "3 distinct vertices, got 2"),
    (
        ".json",
        {"vertices": [[0, 0], [2, 0], [1, 1], [2, 2], [0, 2], [1, 1]]},
        "self-intersection: vertices 2 and 5 are the same point (1, 1)",
    ),
    (".json", {"vertices": [[0, 0], [1e308, 0], [1e308, 1e308]]}, "vertex 1 is out of range"),
    (".json", {"vertices": [[0, 0], [10**400, 0], [0, 1]]}, "vertex 1 is out of range"),
    (".json", {"vertices": [[0, 0], [math.inf, 0], [0, 1]]}, "vertex 1 is not finite"),
    (".json", {"vertices": [[0, 0], [1, 0], [math.nan, 1]]}, "vertex 2 is not finite"),
    (".json", {"vertices": [[0, 0], [1, 1], [3, 3]]}, "zero area: all vertices are collinear"),
    (".json", {"vertices": [[0, 0], [2, 2], [2, 0], [0, 2]]}, "self-intersection: edge 0"),
    (".json", {"vertices": SQUARE, "units": 5}, "'units' must be a string, got int"),
    (".json", {"vertices": SQUARE, "units": ""}, "'units' must be a non-empty single line"),
    (".json", {"vertices": SQUARE, "units": "mm\nin"}, "'units' must be a non-empty single"),
    (".json", {"vertices": SQUARE, "name": ["a"]}, "'name' must be a string, got list"),
    (".json", [1, 2], "expected {"),
    (".json", {"x": 1}, "got an object without them"),
    # Text that is not JSON at all
    (".json", "{", "not valid JSON"),
    (".json", "[" * 100_000, "not valid JSON"),
    (".json", '{"vertices": [[0, 0], [1' + "0" * 5000 + ", 0], [0, 1]]}", "not valid JSON"),
]


@pytest.mark.parametrize("suffix, content, fragment", BAD_FILES)
def test_every_bad_file_is_one_part_error_naming_the_problem(tmp_path, suffix, content, fragment):
    path = tmp_path / f"p{suffix}"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    message = _raise_one_line(lambda: Part.from_file(path))
    assert fragment in message
    assert message.startswith(f"{path}: ")


def test_part_error_is_defined_once_and_still_importable_from_part():
    assert PartErrorFromPart is PartError
    assert PartError.__module__ == "planner.errors"


def test_coordinates_at_the_range_limit_are_accepted_and_exact():
    """The bound rejects only what could overflow: a square at the limit still works."""
    big = MAX_COORDINATE
    p = Part([[-big, -big], [big, -big], [big, big], [-big, big]])
    # The shoelace sum in float is exact for these powers of ten to 1 ulp.
    assert p.area == pytest.approx(4 * big * big, rel=1e-15)
    with pytest.raises(PartError, match="out of range"):
        Part([[-big, -big], [2 * big, -big], [big, big]])


def test_good_geojson_variants_still_load(tmp_path):
    z = [[x, y, 5.0] for x, y in SQUARE]  # a height coordinate is allowed and dropped
    big = [[0, 0], [30, 0], [30, 30], [0, 30], [0, 0]]
    collection = {
        "type": "FeatureCollection",
        "features": [
            _feature(None),  # unlocated features are skipped, not fatal
            _feature({"type": "Point", "coordinates": [0, 0]}),
            {"type": "Feature", "properties": {"name": "small"}, "geometry": POLY},
            {
                "type": "Feature",
                "properties": {"name": "big", "units": "in"},
                "geometry": {"type": "Polygon", "coordinates": [big]},
            },
        ],
    }
    (tmp_path / "c.geojson").write_text(json.dumps(collection))
    p = Part.from_file(tmp_path / "c.geojson")
    # The part's name and units come from the feature whose polygon was chosen.
    assert (p.name, p.units, p.area) == ("big", "in", 900.0)
    assert any("2 feature(s) without a polygon" in n for n in p.notes)
    (tmp_path / "z.json").write_text(json.dumps({"type": "Polygon", "coordinates": [z]}))
    assert Part.from_file(tmp_path / "z.json").area == 100.0
    multi = {"type": "MultiPolygon", "coordinates": [[SQUARE], [], [big]]}
    (tmp_path / "m.geojson").write_text(json.dumps(multi))
    m = Part.from_file(tmp_path / "m.geojson")
    assert m.area == 900.0 and any("2 polygons" in n for n in m.notes)


def test_wkt_multipolygon_with_an_empty_member_uses_the_largest(tmp_path):
    (tmp_path / "m.wkt").write_text(
        "MULTIPOLYGON (EMPTY, ((0 0, 1 0, 1 1, 0 0)), ((0 0, 4 0, 4 4, 0 4, 0 0)))"
    )
    assert Part.from_file(tmp_path / "m.wkt").area == 16.0


def test_json_with_a_byte_order_mark_loads(tmp_path):
    (tmp_path / "b.json").write_text("\ufeff" + json.dumps({"vertices": SQUARE}), "utf-8")
    assert Part.from_file(tmp_path / "b.json").area == 100.0


@pytest.mark.parametrize(
    "spec, fragment",
    [
        ("gear:x", "N must be a decimal integer, got 'x'"),
        ("gear:1_0", "decimal integer"),
        ("gear:", "decimal integer"),
        ("gear", "expected gear:N"),
        ("gear:5:5", "expected gear:N"),
        ("gear:2", "gear teeth must be in 3..100000, got 2"),
        ("gear:1000000000", "gear teeth must be in 3..100000"),
        ("random:-3:1", "N must be in 3..1000000, got -3"),
        ("random:5", "expected random:N:SEED[:star|:twist]"),
        ("random:5:1:2:3", "expected random:N:SEED"),
        ("random:5:-1", "SEED must be in 0.."),
        ("random:5:" + "9" * 5000, "5000 digits, too large"),
        ("random:10000000:1", "N must be in 3..1000000"),
        ("random:10:1:odd", "kind must be 'star' or 'twist'"),
        ("nosuch", "unknown part 'nosuch'"),
        ("x" * 500, "unknown part 'xxxxxxxx"),
        ("", "unknown part ''"),
        ("missing.json", "no such file"),
        ("dir/missing", "unknown part 'dir/missing': not a file"),
        ("a\0b.json", "a\\x00b.json: no such file"),  # the NUL is shown escaped
        ("n" * 5000 + ".json", "nnn...nnn"),
    ],
)
def test_resolve_rejects_malformed_specs(spec, fragment):
    message = _raise_one_line(lambda: Part.resolve(spec))
    assert fragment in message
    assert len(message) < 400  # a 5000-character spec is not echoed back whole


def test_resolve_rejects_a_non_string():
    assert "must be a string" in _raise_one_line(lambda: Part.resolve(12))


def test_directory_with_a_part_suffix(tmp_path):
    (tmp_path / "d.json").mkdir()
    assert "not a regular file" in _raise_one_line(lambda: Part.resolve(str(tmp_path / "d.json")))


def _dxf(path, add):
    doc = ezdxf.new()
    add(doc.modelspace())
    doc.saveas(path)
    return path


@pytest.mark.parametrize(
    "add, tolerance, fragment",
    [
        (lambda m: m.add_circle((0, 0), 1e30), 0.01, "spans more than"),
        (lambda m: m.add_line((0, 0), (1e300, 0)), 0.01, "out of range"),
        (lambda m: m.add_circle((0, 0), 5), 0.0, "chord tolerance must be a positive"),
        (lambda m: m.add_circle((0, 0), 5), math.nan, "chord tolerance must be a positive"),
        (lambda m: m.add_circle((0, 0), 5), "0.1", "chord tolerance must be a number"),
        (lambda m: m.add_text("hi"), 0.01, "no LINE, ARC, CIRCLE or polyline"),
    ],
)
def test_bad_dxf_inputs(tmp_path, add, tolerance, fragment):
    path = _dxf(tmp_path / "d.dxf", add)
    assert fragment in _raise_one_line(lambda: Part.from_file(path, chord_tolerance=tolerance))


def test_junk_dxf_text(tmp_path):
    (tmp_path / "j.dxf").write_text("0\nSECTION\n2\nENTITIES\n0\nLINE\n10\nbanana\n")
    assert "j.dxf" in _raise_one_line(lambda: Part.from_file(tmp_path / "j.dxf"))


# -- counterexample search: junk in, a valid Part or a PartError out ---------------------

_NUMBERS = st.one_of(
    st.integers(-(10**3), 10**3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 1e-300, 1e100, 1e101, 1e308, 10**400]),
)
_POSITION = st.lists(_NUMBERS, min_size=0, max_size=4)
# Small integer points make valid parts often enough that both outcomes are exercised.
_PLAIN = st.lists(st.tuples(st.integers(-4, 4), st.integers(-4, 4)), min_size=3, max_size=7)
_RING = st.one_of(_PLAIN.map(lambda r: [list(p) for p in r]), st.lists(_POSITION, max_size=7))
_KEYS = ["type", "coordinates", "features", "geometry", "properties", "vertices", "name"]
_JSON = st.recursive(
    st.none() | st.booleans() | _NUMBERS | st.text(max_size=4),
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from([*_KEYS, "units"]) | st.text(max_size=2), inner, max_size=4
        )
    ),
    max_leaves=12,
)
_TYPES = ["Polygon", "MultiPolygon", "Feature", "FeatureCollection", "Point", "Banana", None]


@st.composite
def _geojsonish(draw):
    """Nearly-GeoJSON: the right keys with random or nearly-right values."""
    rings = st.lists(_RING, min_size=1, max_size=3)
    coords = draw(st.one_of(rings, rings, _JSON, st.lists(rings, max_size=3)))
    kind = st.sampled_from(["Polygon", "MultiPolygon"]) | st.sampled_from(_TYPES)
    geom = {"type": draw(kind), "coordinates": coords}
    props = draw(st.one_of(st.none(), _JSON, st.fixed_dictionaries({"units": _JSON})))
    feature = {
        "type": "Feature",
        "properties": props,
        "geometry": draw(st.one_of(st.just(geom), _JSON)),
    }
    kind = draw(st.sampled_from(["geometry", "feature", "collection", "part"]))
    if kind == "geometry":
        return geom
    if kind == "feature":
        return feature
    if kind == "collection":
        return {"type": "FeatureCollection", "features": draw(st.lists(st.just(feature) | _JSON))}
    return {"vertices": draw(st.one_of(_RING, _JSON)), "units": draw(_JSON)}


_WKT_TOKENS = [
    "POLYGON", "MULTIPOLYGON", "POINT", "EMPTY", "Z", "(", "((", ")", "))", ",",
    "0", "1", "-1", "2.5", "1e308", "1e400", "nan", "inf", "-inf", "1e-320",
]  # fmt: skip
_WKT = st.one_of(
    st.lists(st.sampled_from(_WKT_TOKENS), max_size=30).map(" ".join),
    st.one_of(_PLAIN, st.lists(st.tuples(_NUMBERS, _NUMBERS), max_size=6)).map(
        lambda pts: "POLYGON ((" + ", ".join(f"{x} {y}" for x, y in [*pts, *pts[:1]]) + "))"
    ),
    st.text(max_size=30),
)


@pytest.fixture(scope="module")
def junk_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("junk")


def _loads_or_part_error(path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            part = loaders.load(path)
        except PartError as exc:
            assert "\n" not in str(exc) and str(exc)
            return
    v = part.vertices
    assert v.shape[0] >= 3 and np.isfinite(v).all() and (np.abs(v) <= MAX_COORDINATE).all()
    assert part.area > 0 and part.polygon.is_valid


@settings(max_examples=300, deadline=None)
@given(
    data=st.one_of(_geojsonish(), _JSON),
    suffix=st.sampled_from([".json", ".geojson"]),
)
def test_hypothesis_junk_json_is_a_part_or_a_part_error(junk_dir, data, suffix):
    path = junk_dir / f"j{suffix}"
    path.write_text(json.dumps(data))
    _loads_or_part_error(path)


@settings(max_examples=300, deadline=None)
@given(text=st.one_of(_WKT, st.text(max_size=40)), suffix=st.sampled_from([".wkt", ".json"]))
def test_hypothesis_junk_text_is_a_part_or_a_part_error(junk_dir, text, suffix):
    path = junk_dir / f"t{suffix}"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _loads_or_part_error(path)


# -- one registry of readers by suffix --------------------------------------------------
def test_the_registry_reads_exactly_the_advertised_suffixes():
    from planner.defaults import ALL_PART_SUFFIXES
    from planner.spatial.mesh import MESH_SUFFIXES

    # The CLI's help and Part.resolve use these tuples: each must match what is read.
    assert registry.PART_SUFFIXES == ALL_PART_SUFFIXES
    assert registry.MESH_SUFFIXES == MESH_SUFFIXES
    from planner.io.step import STEP_SUFFIXES

    assert registry.SOLID_SUFFIXES == STEP_SUFFIXES
    assert set(registry.FORMATS) == {*ALL_PART_SUFFIXES, *MESH_SUFFIXES, *STEP_SUFFIXES}


@pytest.mark.parametrize("suffix", [".stl", ".glb"])
def test_a_mesh_file_given_as_a_planar_part_says_what_it_is(tmp_path, suffix):
    path = tmp_path / f"bracket{suffix}"
    path.write_bytes(b"")
    message = _raise_one_line(lambda: Part.from_file(path))
    assert "unknown part file type" in message
    assert f"{suffix} is a mesh file" in message
    assert ", ".join(registry.PART_SUFFIXES) in message  # lists what a part is read from


@pytest.mark.parametrize("suffix", [".dxf", ".json"])
def test_a_drawing_given_as_a_mesh_says_what_it_is(tmp_path, suffix):
    from planner.spatial.mesh import Mesh

    path = tmp_path / f"plate{suffix}"
    path.write_text("{}")
    message = _raise_one_line(lambda: Mesh.from_file(path))
    assert "not a mesh file" in message and f"{suffix} is a part file" in message


def test_a_reader_refusal_and_a_bad_outline_both_name_the_file(tmp_path):
    bowtie = tmp_path / "bowtie.json"
    bowtie.write_text(json.dumps({"vertices": [[0, 0], [2, 2], [2, 0], [0, 2]]}))
    # The crossing is found when the part is built, after the reader returned.
    assert _raise_one_line(lambda: Part.from_file(bowtie)).startswith(f"{bowtie}: self-inter")
    broken = tmp_path / "broken.wkt"
    broken.write_text("POLYGON ((0 0, 1")
    assert _raise_one_line(lambda: loaders.load(broken)).startswith(f"{broken}: not valid WKT")
