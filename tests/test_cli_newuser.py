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


# -- §5: the envs take the planner's range checks -------------------------------------------
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"eps": 1e10}, "eps=1e+10 mm is not below the part radius"),
        ({"eps": 1e154}, "eps=1e+154 mm is not below the part radius"),
        ({"sigma": 0.3, "eps": 0.3}, "eps=0.3 mm is not below sigma=0.3 mm"),
        ({"sigma": 1e300}, "sigma=1e+300 allows rotations"),
    ],
)
def test_envs_refuse_what_probe_plan_refuses_in_its_words(kwargs, message):
    import warnings

    from envs.active import ActiveProbingEnv
    from envs.placement import ProbePlacementEnv

    for cls in (ProbePlacementEnv, ActiveProbingEnv):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no numpy overflow on the way
            with pytest.raises(ValueError, match="^" + message.replace("+", r"\+")):
                cls(parts=["triangle", "random"], **kwargs)
    # The same line as the command line's, from the same function.
    from planner import Part, plan

    with pytest.raises(ValueError, match="^" + message.replace("+", r"\+")):
        plan(Part.builtin("triangle"), kwargs.get("sigma", 0.3), kwargs.get("eps", 0.025))


def test_a_plan_in_other_units_names_the_units(tmp_path, capsys):
    stored = tmp_path / "inch.json"
    argv = ["plan", "l-bracket", "--units", "in", "--sigma", "0.02", "--eps", "0.001"]
    assert main([*argv, "--method", "greedy", "--json", str(stored)]) == 0
    capsys.readouterr()
    assert main(["plan", "l-bracket", "--plan", str(stored)]) == 2
    err = capsys.readouterr().err
    assert "'l-bracket' (6 edges) in in, not for 'l-bracket' (6 edges) in mm" in err
    assert "the units differ (in, not mm)" in err


def test_a_mesh_plan_in_other_units_names_the_units():
    from planner.spatial.mesh import Mesh
    from planner.spatial.strategy import plan_mesh

    mesh = Mesh.builtin("tetrahedron")
    s = plan_mesh(mesh.converted("in"), sigma=0.01, eps=0.001, method="greedy")
    with pytest.raises(ValueError, match=r"in in, not for 'tetrahedron' \(4 faces\) in mm"):
        s.check_matches(mesh)
