"""The probe command line: output, JSON, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from probe_cli import main


def test_plan_prints_table_and_writes_json(tmp_path, capsys):
    out = tmp_path / "p.json"
    png = tmp_path / "p.png"
    assert main(["plan", "triangle", "--json", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    for word in ("probes", "Gamma", "Gamma_all", "lower bound", "time"):
        assert word in text
    assert json.loads(out.read_text())["schema"] == "probe-plan/2"
    assert png.exists()


def test_plan_json_to_stdout_is_pure_json(capsys):
    assert main(["plan", "rectangle", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["part"]["name"] == "rectangle"


def test_parts_lists_builtins(capsys):
    assert main(["parts"]) == 0
    out = capsys.readouterr().out
    assert "t-slot" in out and "gear:N" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "nosuch"],
        ["plan", "missing.json"],
        ["plan", "triangle", "--sigma", "-1"],
        ["plan", "triangle", "--eps", "0"],
        ["plan", "triangle", "--tolerance", "-0.5"],
        ["plan", "triangle", "--target-gamma", "0.001"],
        ["plan", "triangle", "--sigma", "40"],
        ["plan", "triangle", "--directions", "sideways"],
        ["plan", "triangle", "--tolerance", "0.1", "--max-probes", "3"],
        ["plan", "triangle", "--sigma", "abc"],
        ["plan", "triangle", "--sigma", "nan"],
        ["plan", "triangle", "--eps", "inf"],
        ["plan", "triangle", "--time-limit", "-1"],
        ["plan", "triangle", "--time-limit", "nan"],
        ["plan", "triangle", "--interior", "-2"],
        ["plan", "triangle", "--max-probes", "0"],
        ["compare", "triangle", "--k", "x"],
        ["compare", "triangle", "--k", "0,3"],
        ["compare", "triangle", "--method", "bg"],
        ["compare", "triangle", "--max-probes", "3"],
        ["compare", "triangle", "--target-gamma", "1"],
        ["validate", "rectangle", "--trials", "0"],
        ["validate", "rectangle", "--bias", "nan"],
        ["validate", "rectangle", "--bias", "inf"],
        ["validate", "rectangle", "--dropout", "1.5"],
        ["validate", "rectangle", "--workers", "0"],
        ["demo", "--trials", "-5"],
        ["frobnicate"],
        [],
    ],
)
def test_bad_input_one_line_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("probe: error: ") and err.count("\n") == 1


def test_unreadable_and_corrupt_files(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["plan", str(bad)]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    d = tmp_path / "dir.json"
    d.mkdir()
    assert main(["plan", str(d)]) == 2


def test_console_script_runs_as_module():
    r = subprocess.run(
        [sys.executable, "-m", "probe_cli", "plan", "nosuch"], capture_output=True, text=True
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "triangle", "--k", "x"],
        ["validate", "rectangle", "--trials", "0"],
        ["plan", "nosuch"],
    ],
)
def test_python_m_probe_cli_gives_one_line_and_exit_2(argv):
    r = subprocess.run(
        [sys.executable, "-m", "probe_cli", *argv], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("probe: error: ") and r.stderr.count("\n") == 1, r.stderr
    assert r.stdout == ""


def test_validate_refuses_plan_options_beside_a_plan_file(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    assert main(["plan", "rectangle", "--json", str(plan)]) == 0
    capsys.readouterr()
    argv = ["validate", "rectangle", "--plan", str(plan), "--sigma", "0.3", "--trials", "5"]
    assert main([*argv, "--out", str(tmp_path / "v")]) == 2
    err = capsys.readouterr().err
    assert "--sigma cannot be combined with --plan" in err and err.count("\n") == 1


def test_compare_table_states_the_tolerance_it_used(capsys):
    assert main(["compare", "rectangle", "--k", "4", "--tolerance", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "tolerance 0.3" in out and "tolerance 0.1" not in out


def test_broken_pipe_is_quiet():
    r = subprocess.run(
        f"{sys.executable} -m probe_cli parts | head -1",
        shell=True,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.stdout.count("\n") == 1 and r.stderr == ""


def _plan_json(argv, capsys) -> dict:
    assert main([*argv, "--json", "-"]) == 0
    return json.loads(capsys.readouterr().out)


def test_lengths_take_units_and_defaults_are_millimetres(capsys):
    # The rectangle in inches: the defaults are 0.5 mm and 0.025 mm converted.
    d = _plan_json(["plan", "rectangle", "--units", "in"], capsys)
    assert d["units"] == d["part"]["units"] == "in"
    assert d["sigma"] == pytest.approx(0.5 / 25.4, rel=1e-12)
    assert d["eps"] == pytest.approx(0.025 / 25.4, rel=1e-12)
    # A suffixed length is converted; a bare one is in the part's units.
    d = _plan_json(["plan", "rectangle", "--sigma", "20mil", "--eps", "0.001"], capsys)
    assert d["sigma"] == pytest.approx(0.508, rel=1e-12) and d["eps"] == 0.001


def test_units_mm_converts_the_part(capsys):
    mm = _plan_json(["plan", "rectangle"], capsys)
    inch = _plan_json(["plan", "rectangle", "--units", "in"], capsys)
    assert inch["part"]["radius"] == pytest.approx(mm["part"]["radius"] / 25.4, rel=1e-12)
    # Same physical inputs, same physical Gamma.
    assert inch["gamma"] * 25.4 == pytest.approx(mm["gamma"], rel=1e-9)


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["plan", "rectangle", "--sigma", "2furlong"], "unknown length unit"),
        (["plan", "rectangle", "--eps=-1mm"], "positive length"),
        (["plan", "rectangle", "--units", "parsec-ish"], "unknown length unit"),
    ],
)
def test_bad_lengths_are_one_line_exit_2(argv, fragment, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and "\n" not in err


NAN_STL = (
    "solid x\nfacet normal 0 0 1\nouter loop\nvertex nan 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
    "endloop\nendfacet\nendsolid x\n"
)


@pytest.mark.parametrize(
    "argv, expected",
    [
        # Found by review: each was refused, but in words that did not name the problem.
        (["plan", "rectangle", "--eps", "1e-320"], "eps=9.99989e-321 mm is below what readings"),
        (["plan", "mesh:tetrahedron", "--eps", "1e-320"], "below what readings resolve"),
        (["plan", "rectangle", "--sigma", "1e300"], "rotations of 2.43e+300 degrees"),
        (["plan", "rectangle", "--seed", "-1"], "argument --seed: expected an integer >= 0"),
        (["plan", "BOX", "--units", "parsec"], "unknown length unit 'parsec'"),
        (["plan", "NAN"], "a vertex coordinate is not a finite number"),
        # Found by review: numpy's overflow warnings, then a 5e-324 bound called certified.
        (["plan", "triangle", "--sigma", "1e-150"], "sigma=1e-150 mm is below what poses"),
        (["plan", "triangle", "--sigma", "1e-200"], "sigma=1e-200 mm is below what poses"),
        (["plan", "mesh:tetrahedron", "--sigma", "1e-200"], "below what poses resolve"),
        # Found by review: "target Gamma must be a positive number, got inf".
        (["plan", "l-bracket", "--eps", "1e308"], "eps=1e+308 mm is not below the part radius"),
    ],
)
def test_refusals_name_the_problem(argv, expected, tmp_path, capsys, recwarn):
    import trimesh

    box, nan = tmp_path / "box.stl", tmp_path / "nan.stl"
    trimesh.creation.box((10, 10, 10)).export(box)
    nan.write_text(NAN_STL)
    argv = [{"BOX": str(box), "NAN": str(nan)}.get(a, a) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("probe: error: ") and err.count("\n") == 1 and expected in err
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_an_output_that_is_the_input_file_is_refused_and_the_input_kept(tmp_path, capsys):
    """Found by review: ``--json part.json`` replaced the part with its plan, and
    ``--dxf`` onto the drawing replaced the drawing, with exit 0."""
    part = tmp_path / "sq.json"
    text = '{"name": "sq", "units": "mm", "vertices": [[0, 0], [10, 0], [10, 10], [0, 10]]}'
    part.write_text(text)
    other_spelling = str(tmp_path / "." / "sq.json")
    for option, dest in [("--json", str(part)), ("--json", other_spelling), ("--dxf", str(part))]:
        assert main(["plan", str(part), option, dest]) == 2
        err = capsys.readouterr().err
        assert "is the part file itself: it would be overwritten" in err and err.count("\n") == 1
        assert part.read_text() == text
    assert main(["plan", str(part), "--json", str(tmp_path / "plan.json")]) == 0


def test_a_conveyor_layout_given_to_plan_names_the_flag_that_reads_it(tmp_path, capsys):
    stored = tmp_path / "belt.json"
    belt = ["--conveyor", "30", "--speed", "200", "--scan-rate", "1000"]
    assert main(["plan", "rectangle", *belt, "--json", str(stored)]) == 0
    capsys.readouterr()
    assert main(["plan", "--plan", str(stored)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"probe: error: {stored}: a conveyor layout (schema probe-plan-conveyor/1): "
        f"only 'probe validate --conveyor 30 --plan {stored}' reads a stored layout"
    ]
    # The advice works: validate reads the stored layout.
    argv = ["validate", "--conveyor", "30", "--plan", str(stored), "--trials", "20"]
    assert main([*argv, "--out", str(tmp_path / "v")]) == 0


def test_output_paths_are_checked_before_any_work_and_the_plot_path_said_is_written(
    tmp_path, capsys
):
    assert main(["plan", "triangle", "--plot", str(tmp_path / "noext")]) == 0
    assert f"plot written to {tmp_path / 'noext.png'}" in capsys.readouterr().out
    assert (tmp_path / "noext.png").is_file() and not (tmp_path / "noext").exists()
    for argv, says in (
        (["--plot", str(tmp_path)], "is a directory: give a file name"),
        (["--json", str(tmp_path / "no" / "p.json")], "there is no folder"),
        (["--dxf", str(tmp_path / "no" / "p.dxf")], "there is no folder"),
    ):
        assert main(["plan", "random:3000:1", *argv]) == 2  # refused before planning
        err = capsys.readouterr().err
        assert says in err and err.count("\n") == 1, err
    (tmp_path / "file").write_text("")
    assert main(["validate", "triangle", "--trials", "3", "--out", str(tmp_path / "file")]) == 2
    assert "is a file: give a folder" in capsys.readouterr().err
