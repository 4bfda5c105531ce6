"""The text reports say what reading the part lost or assumed (the notes of the JSON).

Holes and other loops ignored, the largest of several polygons taken, millimetres
assumed for a file without units: each was in ``--json``'s ``notes`` only, and a part
drawn in inches got a plan 25.4 times off without a word.
"""

from __future__ import annotations

import json
from pathlib import Path

from probe_cli import main

CAD = Path(__file__).resolve().parents[2] / "shared" / "data" / "cad2d"
NO_UNITS = "note  the file gives no units: millimetres assumed"
TWO_SQUARES = "MULTIPOLYGON (((0 0, 10 0, 10 10, 0 10, 0 0)), ((20 0, 25 0, 25 5, 20 5, 20 0)))"
# A tetrahedron as ASCII STL: the format has no units at all.
TETRA_STL = """solid tet
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 0 20 0
vertex 20 0 0
endloop
endfacet
facet normal 0 -1 0
outer loop
vertex 0 0 0
vertex 20 0 0
vertex 0 0 20
endloop
endfacet
facet normal -1 0 0
outer loop
vertex 0 0 0
vertex 0 0 20
vertex 0 20 0
endloop
endfacet
facet normal 0.577 0.577 0.577
outer loop
vertex 20 0 0
vertex 0 20 0
vertex 0 0 20
endloop
endfacet
endsolid tet
"""


def _notes(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("note  ")]


def _run(argv, capsys) -> str:
    assert main(argv) == 0
    return capsys.readouterr().out


def test_plan_of_a_drawing_says_which_loops_it_ignored(capsys):
    # sliding-base.dxf holds four plates; the plan probes one of them.
    out = _run(["plan", str(CAD / "sliding-base.dxf"), "--method", "greedy"], capsys)
    notes = _notes(out)
    assert "note  1 hole(s) ignored: a probe from outside never meets a hole" in notes
    assert "note  7 other closed loop(s) outside the outline ignored" in notes
    assert any("loops joined where ends meet within" in n for n in notes)
    # After the probe table, which keeps its format: its last row is still a probe.
    table = out.split("\n\n")[1].splitlines()
    assert table[0].split()[:2] == ["#", "edge"] and table[-1].split()[0] == "3"


def test_plan_of_a_multipolygon_says_the_largest_is_the_part(tmp_path, capsys):
    path = tmp_path / "two.wkt"
    path.write_text(TWO_SQUARES)
    notes = _notes(_run(["plan", str(path), "--method", "greedy"], capsys))
    assert "note  2 polygons in the file; the largest is the part" in notes
    assert NO_UNITS in notes  # WKT cannot declare units


def test_compare_prints_the_part_notes_after_its_tables(tmp_path, capsys):
    path = tmp_path / "two.wkt"
    path.write_text(TWO_SQUARES)
    out = _run(["compare", str(path), "--k", "4"], capsys)
    assert out.rstrip().splitlines()[-2:] == [
        NO_UNITS,
        "note  2 polygons in the file; the largest is the part",
    ]
    assert main(["compare", str(path), "--k", "4", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert "2 polygons in the file; the largest is the part" in json.loads(captured.out)["notes"]
    assert NO_UNITS in _notes(captured.err)


def test_json_part_without_units_is_noted_as_millimetres(tmp_path, capsys):
    path = tmp_path / "nounits.json"
    path.write_text('{"name": "x", "vertices": [[0, 0], [10, 0], [10, 10], [0, 10]]}')
    assert NO_UNITS in _notes(_run(["plan", str(path), "--method", "greedy"], capsys))
    # With --json - the report (notes too) goes to stderr and the JSON says it as well.
    assert main(["plan", str(path), "--method", "greedy", "--json", "-"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["part"]["units"] == "mm"
    assert "the file gives no units: millimetres assumed" in data["notes"]
    assert NO_UNITS in _notes(captured.err)


def test_json_part_units_from_the_file_or_units_option_are_not_noted(tmp_path, capsys):
    bare = tmp_path / "bare.json"
    bare.write_text('{"vertices": [[0, 0], [1, 0], [1, 1], [0, 1]]}')
    out = _run(["plan", str(bare), "--units", "in", "--method", "greedy"], capsys)
    assert "R = 0.7071 in" in out and not any("units" in n for n in _notes(out))
    declared = tmp_path / "declared.json"
    declared.write_text('{"units": "in", "vertices": [[0, 0], [1, 0], [1, 1], [0, 1]]}')
    out = _run(["plan", str(declared), "--method", "greedy"], capsys)
    assert "R = 0.7071 in" in out and not any("units" in n for n in _notes(out))


def test_mesh_plan_without_units_says_millimetres_assumed(tmp_path, capsys):
    path = tmp_path / "tet.stl"
    path.write_text(TETRA_STL)
    out = _run(["plan", str(path), "--method", "greedy"], capsys)
    assert NO_UNITS in _notes(out)
    # The probe table keeps its format; the notes follow it after a blank line.
    assert out.split("\n\n")[1].splitlines()[0].split()[:2] == ["#", "facet"]


def test_stored_plan_reports_the_notes_of_its_file(tmp_path, capsys):
    path = tmp_path / "two.wkt"
    path.write_text(TWO_SQUARES)
    plan = tmp_path / "plan.json"
    _run(["plan", str(path), "--method", "greedy", "--json", str(plan)], capsys)
    notes = _notes(_run(["plan", "--plan", str(plan)], capsys))
    # Said as the file's (nothing re-read the part), never as the tool's own.
    assert "note  plan file says: 2 polygons in the file; the largest is the part" in notes
    # With the part beside the plan it is read again: its own notes replace the file's.
    again = _notes(_run(["plan", str(path), "--plan", str(plan)], capsys))
    assert "note  2 polygons in the file; the largest is the part" in again
    assert not any("plan file says" in n for n in again)
    # The certified row says the certificate; its note is not repeated.
    assert not any(n.startswith("note  certified") for n in notes)


def test_validate_of_a_drawing_says_which_loops_it_ignored(tmp_path, capsys):
    argv = ["validate", str(CAD / "sliding-base.dxf"), "--method", "greedy", "--trials", "20"]
    out = _run([*argv, "--out", str(tmp_path / "v")], capsys)
    notes = _notes(out)
    assert "note  7 other closed loop(s) outside the outline ignored" in notes
    assert not any(n.startswith("note  auto: ") for n in notes)
