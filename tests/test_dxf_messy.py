"""Messy DXF drawings: entities drawn twice, self-crossing outlines, far-off coordinates.

Each drawing is built with ezdxf in tmp_path, as real exports come: the same LINE or
polyline twice (AutoCAD's OVERKILL exists for this), a bowtie, a part placed at 1e9 mm.
"""

from __future__ import annotations

import ezdxf
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import Part
from planner.errors import PartError
from planner.io.dxf import load_dxf, outline_from_pieces
from planner.planar.outline import signed_area

RECT = [(0, 0), (10, 0), (10, 5), (0, 5)]


def _drawing(tmp_path, name, draw):
    doc = ezdxf.new(units=4)  # millimetres
    draw(doc.modelspace())
    path = tmp_path / f"{name}.dxf"
    doc.saveas(path)
    return path


def _lines(msp, points=RECT):
    for k in range(len(points)):
        msp.add_line(points[k], points[(k + 1) % len(points)])


def _refusal(path) -> str:
    with pytest.raises(PartError) as info:
        load_dxf(path)
    message = str(info.value)
    assert "\n" not in message and "inf" not in message
    return message


# -- F12: duplicates are dropped, with a note ------------------------------------------
@pytest.mark.parametrize(
    "extra", [((0, 0), (10, 0)), ((10, 0), (0, 0))], ids=["same-direction", "reversed"]
)
def test_a_line_drawn_twice_is_dropped(tmp_path, extra):
    def draw(msp):
        _lines(msp)
        msp.add_line(*extra)

    part = load_dxf(_drawing(tmp_path, "dupline", draw))
    assert part.area == 50.0 and part.n_edges == 4
    assert "1 duplicate entity dropped: the same geometry drawn again" in " ".join(part.notes)
    assert not any("in no closed loop" in n for n in part.notes)


@pytest.mark.parametrize("copies", [2, 3])
def test_a_closed_polyline_drawn_again_is_dropped(tmp_path, copies):
    def draw(msp):
        for _ in range(copies):
            msp.add_lwpolyline(RECT, close=True)

    part = load_dxf(_drawing(tmp_path, "dup", draw))
    assert part.area == 50.0 and part.n_edges == 4
    dropped = "1 duplicate entity" if copies == 2 else "2 duplicate entities"
    assert any(n.startswith(f"{dropped} dropped") for n in part.notes), part.notes


def test_a_copy_starting_elsewhere_and_reversed_is_still_a_copy(tmp_path):
    def draw(msp):
        msp.add_lwpolyline(RECT, close=True)
        msp.add_lwpolyline((RECT[2:] + RECT[:2])[::-1], close=True)

    part = load_dxf(_drawing(tmp_path, "rotated", draw))
    assert part.area == 50.0 and part.n_edges == 4
    assert any(n.startswith("1 duplicate entity dropped") for n in part.notes)


def test_circles_and_arcs_drawn_twice_are_dropped(tmp_path):
    def draw(msp):
        _lines(msp, [(0, 0), (40, 0), (40, 30), (0, 30)])
        for _ in range(2):
            msp.add_circle((10, 10), 3)
            msp.add_arc((30, 30), 5, 180, 360)  # a notch's arc, twice: breaks the loop

    part = load_dxf(_drawing(tmp_path, "arcs", draw))
    assert any(n.startswith("2 duplicate entities dropped") for n in part.notes), part.notes
    assert any(n.startswith("1 hole(s)") for n in part.notes), part.notes


def test_a_duplicated_hole_still_loads(tmp_path):
    def draw(msp):
        msp.add_lwpolyline(RECT, close=True)
        for _ in range(2):
            msp.add_lwpolyline([(2, 2), (4, 2), (4, 3), (2, 3)], close=True)

    part = load_dxf(_drawing(tmp_path, "duphole", draw))
    assert part.area == 50.0 and part.n_edges == 4
    assert any(n.startswith("1 duplicate entity dropped") for n in part.notes)
    assert any(n.startswith("1 hole(s) ignored") for n in part.notes)


def test_a_piece_with_more_vertices_along_the_same_line_is_a_copy():
    pieces = [np.array(p, float) for p in ([[0, 0], [10, 0]], [[10, 0], [10, 5], [0, 5]])]
    pieces += [np.array([[0.0, 5], [0, 0]]), np.array([[10.0, 0], [5, 0], [0, 0]])]
    part = outline_from_pieces(pieces, "p", "mm", 0.01, "hand")
    assert part.area == 50.0 and part.n_edges == 4
    assert any(n.startswith("1 duplicate entity dropped") for n in part.notes)


def test_same_vertices_different_edges_is_not_a_copy(tmp_path):
    # The bowtie has the square's vertices and ends: only its edges differ (a check by
    # vertices alone would drop it and load the square).
    def draw(msp):
        msp.add_lwpolyline(RECT, close=True)
        msp.add_lwpolyline([RECT[0], RECT[2], RECT[1], RECT[3]], close=True)

    message = _refusal(_drawing(tmp_path, "square-bowtie", draw))
    assert "duplicate" not in message
    assert "every end meets another, but 4 ends meet at (0, 0): a branch" in message


def test_a_near_copy_beyond_the_tolerance_is_kept(tmp_path):
    def draw(msp):
        msp.add_lwpolyline(RECT, close=True)
        msp.add_lwpolyline([(x + 0.01, y) for x, y in RECT], close=True)

    part = load_dxf(_drawing(tmp_path, "shifted", draw))
    assert not any("duplicate" in n for n in part.notes)
    assert any(n.startswith("1 other closed loop(s)") for n in part.notes), part.notes


# -- F12: the refusal says what is wrong ------------------------------------------------
def test_an_open_chain_names_the_gap_between_two_unjoined_ends(tmp_path):
    def draw(msp):
        for a, b in [((0, 0), (10, 0)), ((10, 0), (10, 5)), ((10, 5), (0, 5)), ((0, 5), (0, 1))]:
            msp.add_line(a, b)

    message = _refusal(_drawing(tmp_path, "open", draw))
    assert (
        "4 pieces do not join end to end into an outline (2 ends meet no other end, "
        "the nearest unjoined ends 1 mm apart: (0, 0) and (0, 1); joined within" in message
    )


def test_a_branch_where_every_end_meets_another_says_so(tmp_path):
    # The outline as a polyline and as four LINEs: not exact copies piece by piece.
    def draw(msp):
        msp.add_lwpolyline(RECT, close=True)
        _lines(msp)

    message = _refusal(_drawing(tmp_path, "both", draw))
    assert "every end meets another, but 4 ends meet at (0, 0)" in message
    assert "apart" not in message  # no gap exists: claiming one was the bug


def test_a_line_over_a_polyline_edge_names_both_its_loose_end_and_the_branch(tmp_path):
    def draw(msp):
        msp.add_lwpolyline(RECT, close=True)
        msp.add_line((0, 0), (10, 0))  # ends at the polyline's start, and mid-outline

    message = _refusal(_drawing(tmp_path, "overlap", draw))
    assert "1 end meets no other end" in message
    assert "3 ends meet at (0, 0): a branch, or a piece drawn over part of another" in message


# -- F13: a crossing is named, far-off drawings keep their area -----------------------
def test_a_bowtie_is_refused_by_its_crossing_as_the_json_path_does(tmp_path):
    bowtie = [(0, 0), (10, 0), (0, 5), (10, 5)]
    path = _drawing(tmp_path, "bowtie", lambda m: m.add_lwpolyline(bowtie, close=True))
    message = _refusal(path)
    with pytest.raises(PartError) as direct:
        Part(np.array(bowtie, float))
    assert message.endswith(str(direct.value))
    assert "self-intersection: edge 1 (vertex 1 to 2) crosses edge 3" in message


@pytest.mark.parametrize("offset", [1e8, 1e9])
def test_a_drawing_far_from_the_origin_keeps_its_area(tmp_path, offset):
    far = [(x + offset, y + offset) for x, y in RECT]
    part = load_dxf(_drawing(tmp_path, "far", lambda m: m.add_lwpolyline(far, close=True)))
    # In absolute coordinates the shoelace read 48 at 1e8 and "no area" at 1e9.
    assert part.area == 50.0 and part.n_edges == 4
    assert part.vertices.min() == offset  # where it was drawn, not moved


def test_signed_area_is_exact_far_from_the_origin():
    square = np.array(RECT, float)
    for offset in (1e6, 1e8, 1e9, 1e12):
        assert signed_area(square + offset) == 50.0
        assert signed_area(square[::-1] + offset) == -50.0
    assert Part(square + 1e9).area == 50.0


@given(seed=st.integers(0, 10_000), n=st.integers(3, 30), copies=st.integers(1, 12))
@settings(max_examples=40, deadline=None)
def test_any_shuffled_polygon_with_copied_edges_loads_with_the_copies_counted(seed, n, copies):
    rng = np.random.default_rng(seed)
    # A star-shaped polygon (distinct vertices at sorted angles) as one piece per edge.
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    # Simple only if every gap is below a half turn: an edge across a wider one passes
    # the origin's far side and can cross another (seed 447, n 5 did).
    if gaps.min() < 1e-2 or gaps.max() > 0.9 * np.pi:
        return
    poly = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(5, 10, n)[:, None]
    pieces = [np.array([poly[k], poly[(k + 1) % n]]) for k in range(n)]
    # Copies of random edges, each drawn either way round, in random order among them.
    pieces += [pieces[k][:: rng.choice([1, -1])] for k in rng.integers(0, n, copies)]
    part = outline_from_pieces(
        [pieces[k] for k in rng.permutation(len(pieces))], "p", "mm", 1e-3, "hand"
    )
    assert part.area == pytest.approx(abs(signed_area(poly)), rel=1e-12)
    noun = "entity" if copies == 1 else "entities"
    assert any(note.startswith(f"{copies} duplicate {noun} dropped") for note in part.notes)
