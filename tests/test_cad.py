"""Real CAD drawings: the six files of ../shared/data/cad2d, units, blocks and gaps."""

from __future__ import annotations

import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from planner import Part, plan
from planner.core.units import INSUNITS, MM_PER_UNIT, Length, convert, dxf_units, parse_length
from planner.errors import MissingUnitsError, PartError, UnobservableError
from planner.io.dxf import join_loops

CAD = Path(__file__).resolve().parents[2] / "shared" / "data" / "cad2d"
# CI lays shared/ beside the clone: a missing drawing is a failure, not a skip (a check
# that switches itself off proves nothing).
needs_cad = pytest.mark.usefixtures("cad_drawings")


@pytest.fixture
def cad_drawings() -> Path:
    assert CAD.is_dir(), f"the shared CAD drawings are missing: expected them in {CAD}"
    return CAD


def _note(part: Part, fragment: str) -> str:
    found = [n for n in part.notes if fragment in n]
    assert found, (fragment, part.notes)
    return found[0]


# -- the six drawings, as their README says ---------------------------------------------
@needs_cad
def test_wrench_loads_in_inches_with_its_hole():
    p = Part.from_file(CAD / "wrench.dxf")
    assert p.units == "in"
    assert "1 hole(s)" in _note(p, "hole")
    # The arcs are flattened finely: many more vertices than its 35 LINEs.
    assert p.n_edges > 39


@needs_cad
def test_cycloidal_loads_in_inches_with_holes():
    p = Part.from_file(CAD / "125_cycloidal.DXF")
    assert p.units == "in" and p.n_edges >= 400
    assert int(_note(p, "hole").split()[0]) >= 1
    # A disc about 1.71 in across: the outline's bounding box, in inches.
    assert_allclose(np.ptp(p.vertices, axis=0), [1.711, 1.712], atol=2e-3)


@needs_cad
def test_insert_expands_the_block_reference():
    p = Part.from_file(CAD / "insert.dxf")
    # The block's rectangle is 175 x 154.5 mm, placed by INSERT at an offset.
    assert p.units == "mm"
    assert_allclose(p.area, 175 * 154.5, rtol=1e-9)
    assert p.vertices[:, 0].min() > 300  # moved by the insert point, not at the block's


@needs_cad
def test_spline_1_falls_back_to_trimesh():
    p = Part.from_file(CAD / "spline_1.dxf")
    assert "trimesh" in _note(p, "read by")
    assert p.units == "in" and p.area > 0


@needs_cad
def test_sliding_base_outer_loop_and_holes_reported():
    p = Part.from_file(CAD / "sliding-base.dxf")
    assert p.units == "in"
    assert "hole(s)" in _note(p, "hole")


@needs_cad
def test_broken_loop_is_refused_in_one_line():
    with pytest.raises(PartError) as info:
        Part.from_file(CAD / "broken_loop.dxf")
    message = str(info.value)
    assert "\n" not in message and "no closed loop" in message
    assert "0.1 mm apart" in message  # the gap that does not close, measured


@needs_cad
def test_wrench_default_plan_uses_millimetre_defaults_in_inches():
    s = plan(Part.from_file(CAD / "wrench.dxf"), Length(0.5, "mm"), Length(0.025, "mm"))
    assert s.sigma == pytest.approx(0.5 / 25.4, rel=1e-12)
    assert s.eps == pytest.approx(0.025 / 25.4, rel=1e-12)
    assert math.isfinite(s.gamma) and s.to_dict()["units"] == "in"


@needs_cad
def test_units_mm_converts_the_drawing():
    inch = Part.from_file(CAD / "wrench.dxf")
    mm = Part.from_file(CAD / "wrench.dxf", units="mm")
    assert mm.units == "mm"
    assert_allclose(mm.vertices, inch.vertices * 25.4, rtol=1e-12)
    assert_allclose(mm.radius, inch.radius * 25.4, rtol=1e-12)


# -- units ----------------------------------------------------------------------------
def test_every_insunits_code_is_mapped_to_a_known_unit():
    assert set(INSUNITS) == set(range(25))
    for code, unit in INSUNITS.items():
        assert (unit is None) == (code == 0)
        assert unit is None or unit in MM_PER_UNIT
    assert [INSUNITS[c] for c in (3, 8, 9, 10, 14)] == ["mi", "uin", "mil", "yd", "dm"]


@pytest.mark.parametrize(
    "text, mm",
    [("0.5mm", 0.5), ("0.02in", 0.508), ("20mil", 0.508), ("1e-3 m", 1.0), ("2 um", 0.002)],
)
def test_parse_length_with_units(text, mm):
    assert parse_length(text).in_units("mm") == pytest.approx(mm, rel=1e-12)


@pytest.mark.parametrize("text", ["", "mm", "1 furlong", "nan", "inf mm", "1..2"])
def test_parse_length_refuses_junk(text):
    with pytest.raises(ValueError):
        parse_length(text)


def test_conversion_round_trips():
    for unit in MM_PER_UNIT:
        assert convert(convert(1.5, "mm", unit), unit, "mm") == pytest.approx(1.5, rel=1e-12)


def test_dxf_units_fall_back_to_measurement():
    assert dxf_units(0, 0) == "in" and dxf_units(0, 1) == "mm"
    assert dxf_units(None, None) is None and dxf_units(14, 0) == "dm"


def _save(doc, path: Path) -> Path:
    doc.saveas(path)
    return path


def _plate(msp, dx=0.0, dy=0.0, w=40.0, h=20.0):
    return msp.add_lwpolyline([(dx, dy), (dx + w, dy), (dx + w, dy + h), (dx, dy + h)], close=True)


@pytest.mark.parametrize("code", [1, 3, 9, 10, 14])
def test_insunits_label_the_part(tmp_path, code):
    doc = ezdxf.new(units=code)
    _plate(doc.modelspace())
    p = Part.from_file(_save(doc, tmp_path / "p.dxf"))
    assert p.units == INSUNITS[code]
    mm = Part.from_file(tmp_path / "p.dxf", units="mm")
    assert_allclose(mm.area, 800 * MM_PER_UNIT[INSUNITS[code]] ** 2, rtol=1e-12)


def test_unitless_drawing_without_measurement_asks_for_units(tmp_path):
    doc = ezdxf.new(units=0)
    _plate(doc.modelspace())
    del doc.header["$MEASUREMENT"]
    path = _save(doc, tmp_path / "p.dxf")
    with pytest.raises(MissingUnitsError, match="declares no units.*give units=UNIT"):
        Part.from_file(path)
    assert Part.from_file(path, units="in").units == "in"


def test_the_command_line_asks_for_units_with_its_flag(tmp_path, capsys):
    from probe_cli import main

    doc = ezdxf.new(units=0)
    _plate(doc.modelspace())
    del doc.header["$MEASUREMENT"]
    path = _save(doc, tmp_path / "p.dxf")
    assert main(["plan", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.endswith("give --units UNIT (the unit its numbers are in)\n"), err
    assert str(path) in err and err.count("\n") == 1


# -- blocks and gaps ------------------------------------------------------------------
def test_nested_scaled_rotated_mirrored_inserts(tmp_path):
    doc = ezdxf.new(units=4)
    inner = doc.blocks.new("INNER")
    inner.add_line((0, 0), (10, 0))
    inner.add_line((10, 0), (10, 5))
    inner.add_arc((5, 5), 5, 0, 180)  # the top: a half disc of radius 5
    inner.add_line((0, 5), (0, 0))
    outer = doc.blocks.new("OUTER")
    outer.add_blockref("INNER", (0, 0), dxfattribs={"xscale": 2, "yscale": 2})
    doc.modelspace().add_blockref(
        "OUTER", (100, 50), dxfattribs={"rotation": 90, "xscale": -1, "yscale": 1}
    )
    p = Part.from_file(_save(doc, tmp_path / "b.dxf"))
    # Scale 2 both ways: area 4 x (50 + 12.5 pi); rotation and mirroring keep it.
    assert_allclose(p.area, 4 * (50 + 12.5 * math.pi), rtol=1e-3)
    # Mirror x, then rotate 90 degrees: block x -> world -y... the part sits below y=50.
    lo, hi = p.vertices.min(0), p.vertices.max(0)
    assert_allclose([lo[1], hi[1]], [50 - 20, 50], atol=1e-9)
    assert_allclose([lo[0], hi[0]], [100 - 20, 100], atol=1e-3)


def test_gaps_of_1e4_on_a_40_unit_part_are_joined(tmp_path):
    doc = ezdxf.new(units=4)
    msp = doc.modelspace()
    gap = 1e-4
    corners = [(0, 0), (40, 0), (40, 20), (0, 20)]
    for k, a in enumerate(corners):
        b = corners[(k + 1) % 4]
        msp.add_line(a, (b[0] + gap, b[1] - gap))  # each end misses the next start
    p = Part.from_file(_save(doc, tmp_path / "g.dxf"))
    assert_allclose(p.area, 800, rtol=1e-4)
    assert "joined" in _note(p, "joined")


def test_join_loops_matches_a_brute_force_pairing():
    # Shuffled and reversed pieces of a hexagon, plus an open piece: one loop, 1 dangling.
    rng = np.random.default_rng(3)
    hexagon = np.array([[math.cos(a), math.sin(a)] for a in np.arange(6) * math.pi / 3])
    pieces = [np.array([hexagon[k], hexagon[(k + 1) % 6]]) for k in range(6)]
    pieces = [p[::-1] if rng.random() < 0.5 else p for p in pieces]
    order = rng.permutation(6)
    loops, dangling = join_loops([pieces[k] for k in order] + [np.array([[5, 5], [6, 6]])], 1e-9)
    assert len(loops) == 1 and dangling == 1
    # Brute force: every hexagon vertex appears once, consecutive ones are neighbours.
    lp = loops[0]
    assert len(lp) == 6
    idx = [int(np.argmin(np.linalg.norm(hexagon - v, axis=1))) for v in lp]
    assert sorted(idx) == list(range(6))
    steps = {(b - a) % 6 for a, b in zip(idx, idx[1:] + idx[:1], strict=True)}
    assert steps in ({1}, {5})


# -- unobservable motion ----------------------------------------------------------------
def _disc(tmp_path: Path) -> Path:
    doc = ezdxf.new(units=4)
    doc.modelspace().add_circle((5, 5), 20)
    return _save(doc, tmp_path / "disc.dxf")


def test_a_circle_is_one_arc_not_a_polygon(tmp_path):
    p = Part.from_file(_disc(tmp_path))
    assert [f.kind for f in p.boundary] == ["arc"]
    assert_allclose(p.boundary[0].radius, 20.0, rtol=1e-9)
    assert_allclose(p.boundary[0].span, 2 * math.pi, rtol=1e-12)


def test_disc_rotation_is_said_not_invented(tmp_path):
    p = Part.from_file(_disc(tmp_path))
    with pytest.raises(UnobservableError, match=r"rotation \(theta\) .* not observable") as e:
        plan(p)
    assert e.value.observable == ("x", "y")
    s = plan(p, dofs="xy")
    assert s.dofs == (0, 1) and s.dof_gradients.shape[1] == 2
    # Radial probes on a disc: translation only, Gamma near the axis-pair value.
    assert s.gamma <= 2 * 0.025 * math.sqrt(2) * (1 + 1e-9)
    assert s.certified


def test_dofs_in_the_command_line(tmp_path, capsys):
    from probe_cli import main

    path = _disc(tmp_path)
    assert main(["plan", str(path)]) == 2
    err = capsys.readouterr().err
    assert "plan the other coordinates with --dofs x,y" in err and err.count("\n") == 1
    assert main(["plan", str(path), "--dofs", "xy", "--json", "-"]) == 0
    out = capsys.readouterr().out
    import json

    data = json.loads(out)
    assert data["dofs"] == ["x", "y"] and data["part"]["boundary"][0]["kind"] == "arc"


# -- SVG ----------------------------------------------------------------------------------
_SVG = '<svg xmlns="http://www.w3.org/2000/svg" {size} viewBox="0 0 100 60">{body}</svg>'


def _svg(tmp_path: Path, body: str, size: str = 'width="100mm" height="60mm"') -> Path:
    path = tmp_path / "p.svg"
    path.write_text(_SVG.format(size=size, body=body))
    return path


def test_svg_path_with_an_arc_keeps_the_arc(tmp_path):
    # A 40 x 20 plate whose right end is a half disc of radius 10, in a translated group.
    body = (
        '<g transform="translate(10,10)"><path d="M 0 0 L 40 0 A 10 10 0 0 1 40 20 L 0 20 Z"/></g>'
    )
    p = Part.from_file(_svg(tmp_path, body))
    assert p.units == "mm"
    # The polygon lies within the 0.01 mm chord tolerance inside the arc of length 10 pi.
    assert 0 <= 40 * 20 + math.pi * 100 / 2 - p.area <= 0.01 * 10 * math.pi
    arcs = [f for f in p.boundary if f.kind == "arc"]
    assert len(arcs) == 1 and abs(arcs[0].radius - 10) < 1e-6
    assert_allclose(arcs[0].span, math.pi, rtol=1e-4)


def test_svg_bezier_outline_and_holes(tmp_path):
    body = '<path d="M 10 10 C 40 0 60 0 90 10 L 90 50 L 10 50 Z"/><circle cx="50" cy="30" r="5"/>'
    p = Part.from_file(_svg(tmp_path, body))
    assert "1 hole(s)" in _note(p, "hole")
    # The Bezier bulges above y = 10 (mirrored: below -10): area above the trapezoid.
    assert p.area > 80 * 40


def test_svg_without_physical_size_needs_units(tmp_path):
    path = _svg(tmp_path, '<rect x="0" y="0" width="30" height="20"/>', size="")
    with pytest.raises(MissingUnitsError, match="no physical size.*give units=UNIT"):
        Part.from_file(path)
    p = Part.from_file(path, units="in")
    assert p.units == "in" and p.area == pytest.approx(600, rel=1e-9)


def test_svg_in_inches_converts_to_mm(tmp_path):
    # 1 user unit = 0.1 in here: width 10in over a 100-unit viewBox.
    path = _svg(tmp_path, '<rect x="0" y="0" width="30" height="20"/>', 'width="10in" height="6in"')
    p = Part.from_file(path)
    assert p.units == "mm" and p.area == pytest.approx(600 * 2.54**2, rel=1e-9)
    assert Part.from_file(path, units="in").area == pytest.approx(6.0, rel=1e-9)


# -- the plan as a drawing -----------------------------------------------------------------
def test_plan_dxf_output_round_trips_the_outline(tmp_path, capsys):
    from probe_cli import main

    src = tmp_path / "slot.dxf"
    doc = ezdxf.new(units=4)
    msp = doc.modelspace()
    msp.add_line((0, 0), (30, 0))
    msp.add_arc((30, 8), 8, -90, 90)
    msp.add_line((30, 16), (0, 16))
    msp.add_arc((0, 8), 8, 90, 270)
    doc.saveas(src)
    out = tmp_path / "plan.dxf"
    assert main(["plan", str(src), "--dxf", str(out), "--json", str(tmp_path / "p.json")]) == 0
    plan_data = __import__("json").loads((tmp_path / "p.json").read_text())
    drawing = ezdxf.readfile(out)
    assert drawing.header["$INSUNITS"] == 4
    msp = drawing.modelspace()
    assert len(msp.query('ARC[layer=="OUTLINE"]')) == 2
    assert len(msp.query('LINE[layer=="OUTLINE"]')) == 2
    beams = [e for e in msp.query("LINE") if e.dxf.layer.startswith("PROBE_")]
    assert len(beams) == len(plan_data["probes"])
    for e in beams:
        k = int(e.dxf.layer.split("_")[1])
        assert_allclose(tuple(e.dxf.end)[:2], plan_data["probes"][k]["contact"], atol=1e-9)
    # The drawing reads back as the same part.
    back = Part.from_file(out)
    # Within the 0.01 mm chord tolerance along the arcs' 16 pi of length.
    assert 0 <= 30 * 16 + math.pi * 64 - back.area <= 0.01 * 16 * math.pi
    assert sorted(round(f.radius, 9) for f in back.boundary if f.kind == "arc") == [8.0, 8.0]


@needs_cad
def test_cycloidal_default_plan_probes_its_curved_lobes():
    p = Part.from_file(CAD / "125_cycloidal.DXF")
    assert sum(f.kind == "arc" for f in p.boundary) >= 40
    s = plan(p, Length(0.5, "mm"), Length(0.025, "mm"))
    assert math.isfinite(s.gamma) and s.count >= 3
    assert all(p.boundary[q.feature].kind == "arc" for q in s.probes)
    # Each contact lies on its arc, the beam along the arc's normal there.
    for q in s.probes:
        f = p.boundary[q.feature]
        rel = q.contact - np.asarray(f.center)
        assert abs(np.hypot(*rel) - f.radius) <= 1e-12 * p.radius
        assert_allclose(q.normal, rel / f.radius, atol=1e-12)
    # Honest about the certificate: these lobes curve too much at 0.5 mm.
    assert s.certified or "arc probes" in s.certificate.note


@given(
    seed=st.integers(0, 10_000),
    n=st.integers(3, 30),
    noise=st.floats(0.0, 0.4),
)
@settings(max_examples=60, deadline=None)
def test_join_loops_recovers_any_shuffled_noisy_polygon(seed, n, noise):
    rng = np.random.default_rng(seed)
    # A star-shaped polygon: distinct vertices at sorted angles.
    ang = np.sort(rng.uniform(0, 2 * math.pi, n))
    if np.diff(np.concatenate([ang, ang[:1] + 2 * math.pi])).min() < 1e-3:
        return
    poly = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(5, 10, n)[:, None]
    tol = 1e-6
    pieces = []
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        jitter = rng.normal(size=(2, 2)) * noise * tol / 3  # ends miss by under tol
        piece = np.array([a, b]) + jitter
        pieces.append(piece[::-1] if rng.random() < 0.5 else piece)
    order = rng.permutation(n)
    loops, dangling = join_loops([pieces[k] for k in order], tol)
    assert len(loops) == 1 and dangling == 0
    lp = loops[0]
    assert len(lp) == n
    # Brute force: each loop vertex is one polygon vertex, each used once, in cyclic order.
    idx = [int(np.argmin(np.hypot(*(poly - v).T))) for v in lp]
    assert sorted(idx) == list(range(n))
    steps = {(b - a) % n for a, b in zip(idx, idx[1:] + idx[:1], strict=True)}
    assert steps in ({1}, {n - 1})


@given(
    value=st.floats(1e-6, 1e6, allow_nan=False, allow_infinity=False),
    unit=st.sampled_from(sorted(MM_PER_UNIT)),
    space=st.sampled_from(["", " "]),
)
@settings(max_examples=100, deadline=None)
def test_parse_length_round_trips_every_unit(value, unit, space):
    parsed = parse_length(f"{value!r}{space}{unit}")
    assert float(parsed) == value and parsed.unit == unit
    assert parsed.in_units(unit) == value
    assert parsed.in_units("mm") == pytest.approx(value * MM_PER_UNIT[unit], rel=1e-12)


# -- the cycloidal disc certifies, at the largest sigma that allows it ----------------------
def _cycloid_certified():
    from planner.certificate.closing import plan_certified

    p = Part.from_file(CAD / "125_cycloidal.DXF")
    return p, plan_certified(p, Length(0.5, "mm"), Length(0.025, "mm"))


@needs_cad
@pytest.mark.slow
def test_cycloidal_certified_plan_names_the_largest_sigma_and_validates(tmp_path):
    # One plan for both claims: plan_certified bisects on sigma (about 20 s).
    p, s = _cycloid_certified()
    default = convert(0.5, "mm", "in")
    assert s.certified and math.isfinite(s.gamma_certified)
    assert 0.5 * default < s.sigma < default
    line = s.certificate.note.split(". ")[0]
    assert line.startswith(f"no sigma-valid plan certifies at sigma {default:.4g} in")
    assert f"is {s.sigma:.4g} in" in line and "mm)" in line
    # Planned for that sigma: candidates valid over its ball, probes on the lobes.
    assert s.candidates.sigma == s.sigma
    assert all(p.boundary[q.feature].kind == "arc" for q in s.probes)
    # The certificate is a bound the trivial one (the ball's diameter) does not give.
    assert s.gamma <= s.gamma_certified < 2 * s.sigma
    # And it holds in pybullet.
    import pybullet  # noqa: F401  (declared: never skipped)

    from sim.campaigns.campaign import run_campaign

    summary = run_campaign(s, 1000, tmp_path / "run", 0, workers=1)
    assert summary["violations"] == 0 and summary["inconsistent"] == 0
    assert summary["outside_noise_model"] == 0


@needs_cad
def test_cycloidal_noisy_readings_at_the_default_sigma_are_consistent():
    # At 0.5 mm the lobes' contacts slide ~24 degrees: Gauss-Newton iterates can leave
    # the circles; the arc model stays finite there, so the estimator still finds a pose
    # that explains readings the true pose explains.
    from planner.estimation.estimate import estimate_batch
    from planner.planar.arc_model import reading_model_of

    p = Part.from_file(CAD / "125_cycloidal.DXF")
    s = plan(p, Length(0.5, "mm"), Length(0.025, "mm"))
    m = reading_model_of(s)
    rng = np.random.default_rng(0)
    # Poses of the ball with large negative rotations, where the estimator had failed.
    o = np.array([[0.0038, -0.01055, -0.01364], [0.00121, -0.00598, -0.01798]])
    for pose in o:
        R = m.readings(pose) + rng.uniform(-s.eps, s.eps, (400, s.count))
        eb = estimate_batch(m, R, s.eps, s.norm, sigma=s.sigma, gamma=False)
        assert np.asarray(eb.consistent).all()
