"""Each kind of part parses with its own parser: argparse refuses another kind's options.

`probe plan`, `compare` and `validate` pick the parser by the kind of part (a mesh by
its file suffix or `mesh:NAME`, a planar part otherwise, a conveyor layout with
`--conveyor`). An option of another kind is refused by argparse in one line with exit
2, before anything is read, planned or written, and the line names the kinds that take
it; a misspelt option gets the nearest one. `--help` without a part lists every kind's
options, grouped by the kinds each applies to.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys

import pytest

from planner.kinds import KINDS
from probe_cli.commands import COMMANDS
from probe_cli.main import main

PLANAR_PART = ["l-bracket"]
MESH_PART = ["mesh:tetrahedron"]
MESH_FILE = ["part.stl"]  # never read: the suffix alone picks the mesh parser
CONVEYOR_PART = ["l-bracket", "--conveyor", "20"]


def _refused_in_one_line(argv, capsys) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err
    assert err.startswith("probe: error: ") and err.count("\n") == 1, err
    return err.strip()


@pytest.mark.parametrize(
    "command, part, option, takers",
    [
        # a planar part, given a conveyor's or a mesh's option
        ("plan", PLANAR_PART, ["--speed", "100"], "conveyor layouts, with --conveyor DEG"),
        ("compare", PLANAR_PART, ["--array", "3"], "conveyor layouts, with --conveyor DEG"),
        ("validate", PLANAR_PART, ["--readings", "entry"], "conveyor layouts"),
        ("plan", PLANAR_PART, ["--slivers", "keep"], "meshes"),
        ("compare", PLANAR_PART, ["--slivers", "keep"], "meshes"),
        ("validate", PLANAR_PART, ["--slivers", "keep"], "meshes"),
        # a mesh, given a planar part's or a conveyor's option
        ("plan", MESH_PART, ["--interior", "1"], "planar parts"),
        ("plan", MESH_PART, ["--dxf", "t.dxf"], "planar parts"),
        ("compare", MESH_PART, ["--interior", "1"], "planar parts"),
        ("validate", MESH_FILE, ["--interior", "1"], "planar parts"),
        ("plan", MESH_FILE, ["--speed", "100"], "conveyor layouts"),
        ("validate", MESH_PART, ["--scan-rate", "100"], "conveyor layouts"),
        # a conveyor layout, given a planar part's or a mesh's option
        ("plan", CONVEYOR_PART, ["--dxf", "b.dxf"], "planar parts"),
        ("plan", CONVEYOR_PART, ["--plan", "p.json"], "planar parts and meshes"),
        ("compare", CONVEYOR_PART, ["--k", "3,4"], "planar parts and meshes"),
        ("validate", CONVEYOR_PART, ["--pose", "settle"], "planar parts and meshes"),
        ("plan", CONVEYOR_PART, ["--slivers", "keep"], "meshes"),
        ("validate", CONVEYOR_PART, ["--slivers", "keep"], "meshes"),
    ],
)
def test_an_option_of_another_kind_is_refused_by_argparse(
    command, part, option, takers, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    line = _refused_in_one_line([command, *part, *option], capsys)
    assert line.startswith(f"probe: error: unrecognized arguments: {' '.join(option)} (")
    assert f"({option[0]} is for {takers}" in line
    assert list(tmp_path.iterdir()) == []  # nothing planned, run or written


def test_a_plan_file_parses_as_the_kind_it_holds(tmp_path, capsys):
    # A mesh plan read with --plan parses as a mesh: --dxf is a planar part's. (Given as
    # "--dxf t.dxf", argparse would take t.dxf for the optional PART.)
    plan = tmp_path / "tet.json"
    assert main(["plan", "mesh:tetrahedron", "--method", "greedy", "--json", str(plan)]) == 0
    capsys.readouterr()
    line = _refused_in_one_line(["plan", "--plan", str(plan), "--dxf=t.dxf"], capsys)
    assert line.endswith("unrecognized arguments: --dxf=t.dxf (--dxf is for planar parts)")
    assert main(["plan", "--plan", str(plan), "--slivers", "keep"]) == 0


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["plan", "triangle", "--sigam", "0.3"], "--sigam 0.3 (did you mean --sigma?)"),
        (["plan", "triangle", "--sigam=0.3"], "--sigam=0.3 (did you mean --sigma?)"),
        (["validate", "star", "--trails", "5"], "--trails 5 (did you mean --trials?)"),
        (["compare", "mesh:tetrahedron", "--slivres", "keep"], "(did you mean --slivers?)"),
        (["plan", "star", "--conveyor", "20", "--sped", "9"], "(did you mean --speed?)"),
        (["demo", "--trails", "5"], "--trails 5 (did you mean --trials?)"),
    ],
)
def test_a_misspelt_option_suggests_the_nearest(argv, expected, capsys):
    line = _refused_in_one_line(argv, capsys)
    assert "unrecognized arguments: " in line and line.endswith(expected), line


def test_an_option_no_kind_has_gets_no_note(capsys):
    line = _refused_in_one_line(["plan", "star", "--frobnicate-widely"], capsys)
    assert line == "probe: error: unrecognized arguments: --frobnicate-widely"


def _help(argv) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 0
    return out.getvalue()


def _flags(parser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings if s.startswith("--")}


@pytest.mark.parametrize("module", [m for m in COMMANDS if len(m.KINDS) > 1], ids=lambda m: m.NAME)
def test_help_lists_every_option_of_every_kind_under_the_kinds_it_applies_to(module):
    text = _help([module.NAME, "--help"])
    heads = [line for line in text.splitlines() if line.startswith("options for ")]
    assert "options for every kind of part:" in heads
    for kind in KINDS:
        for flag in _flags(module.build(kind)) - {"--help"}:
            assert f"  {flag} " in text or f"  {flag}\n" in text, (module.NAME, flag)
    # Each option appears once, under the group of exactly the kinds whose parser has it.
    groups, current = {}, None
    for line in text.splitlines():
        if line.startswith("options for "):
            current = line
        elif current and line.startswith("  --"):
            groups[line.split()[0]] = current
    for flag, head in groups.items():
        names = {k.name for k in KINDS if flag in _flags(module.build(k))}
        if len(names) == len(KINDS):
            assert head == "options for every kind of part:", flag
        else:
            said = {"planar": "planar parts", "spatial": "meshes", "conveyor": "conveyor"}
            assert {n for n, word in said.items() if word in head} == names, (flag, head)


def test_help_with_a_part_lists_that_kinds_options_only():
    mesh = _help(["plan", "mesh:tetrahedron", "--help"])
    assert "--slivers" in mesh and "--dxf" not in mesh and "--speed" not in mesh
    belt = _help(["plan", "l-bracket", "--conveyor", "20", "--help"])
    assert "--speed" in belt and "--dxf" not in belt and "--max-probes" not in belt


def test_the_program_refuses_in_one_line_without_a_traceback():
    r = subprocess.run(
        [sys.executable, "-m", "probe_cli", "plan", "l-bracket", "--speed", "100"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == (
        "probe: error: unrecognized arguments: --speed 100 "
        "(--speed is for conveyor layouts, with --conveyor DEG)\n"
    )
