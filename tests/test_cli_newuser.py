"""A new user's path (issue 24): the inputs named where a newcomer looks first, real
drawings that load, tables and JSON that carry their units, the envs' range checks."""

from __future__ import annotations

import pytest

from probe_cli import main

#: Every input PART can be, as a newcomer would look for it.
INPUT_WORDS = (".dxf", ".svg", ".json", ".geojson", ".wkt", ".stl", ".obj", ".ply", "mesh:")


@pytest.mark.parametrize("argv", [["--help"], ["plan", "--help"]])
def test_help_names_every_input(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for word in (*INPUT_WORDS, ".step/.stp (with the [step] extra)"):
        assert word in text, word


def test_parts_names_every_input_and_the_mesh_builtins(capsys):
    assert main(["parts"]) == 0
    text = capsys.readouterr().out
    for word in (*INPUT_WORDS, "mesh:block-pocket", "mesh:tetrahedron", ".step"):
        assert word in text, word
