"""`probe plan` on meshes: 6-DOF plans from the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner.spatial.mesh import Mesh
from probe_cli import main


def test_plan_a_builtin_mesh_writes_a_dim_3_plan(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["plan", "mesh:tetrahedron", "--json", str(out), "--method", "bg"]) == 0
    data = json.loads(out.read_text())
    assert data["schema"] == "probe-plan/2" and data["dim"] == 3
    assert all(len(p["gradient"]) == 6 for p in data["probes"])
    assert "(6-DOF)" in capsys.readouterr().out


def test_plan_a_mesh_file_in_other_units(tmp_path, capsys):
    stl = tmp_path / "block.stl"
    block = Mesh.builtin("block-pocket")
    block.trimesh.export(stl)
    argv = ["plan", str(stl), "--units", "mm", "--sigma", "0.02in", "--method", "bg"]
    assert main([*argv, "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["part"]["units"] == "mm" and data["sigma"] == pytest.approx(0.508)
    # The same block drawn in inches: its numbers are read as inches and the millimetre
    # defaults converted into them. The same candidates, up to scale; which of them the
    # cover takes can still turn on near-ties that float32 rounds afresh in each unit
    # (this symmetric block: 9 probes in mm, 8 in inches with bg).
    inches = tmp_path / "block_in.stl"
    scaled = block.trimesh.copy()
    scaled.apply_scale(1 / 25.4)
    scaled.export(inches)
    argv = ["plan", str(inches), "--units", "in", "--sigma", "0.508mm", "--method", "bg"]
    assert main([*argv, "--json", "-"]) == 0
    d_in = json.loads(capsys.readouterr().out)
    assert d_in["part"]["units"] == "in" and d_in["sigma"] == pytest.approx(0.02)
    assert d_in["eps"] == pytest.approx(0.025 / 25.4)
    radius_mm = max(np.linalg.norm(np.array(p["start"])) for p in data["probes"])
    radius_in = max(np.linalg.norm(np.array(p["start"])) for p in d_in["probes"])
    assert radius_in == pytest.approx(radius_mm / 25.4, rel=0.05)  # starts in inches
    assert 0 < d_in["gamma"] < d_in["sigma"] and d_in["certified"]
    assert d_in["candidates"] == data["candidates"]


def test_bad_mesh_input_is_one_line_exit_2(tmp_path, capsys):
    broken = tmp_path / "broken.stl"
    broken.write_text("solid x\nendsolid x\n")
    for argv in (
        ["plan", str(broken)],
        ["plan", "mesh:nosuch"],
        ["plan", "mesh:tetrahedron", "--dofs", "theta"],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("probe: error: ") and err.count("\n") == 1, err


def test_plan_and_compare_read_dim_3_plan_files(tmp_path, capsys):
    plan = tmp_path / "t.json"
    assert main(["plan", "mesh:tetrahedron", "--json", str(plan), "--method", "bg"]) == 0
    first = capsys.readouterr().out
    again = tmp_path / "again.json"
    png = tmp_path / "t.png"
    assert main(["plan", "--plan", str(plan), "--json", str(again), "--plot", str(png)]) == 0
    assert "(6-DOF)" in capsys.readouterr().out and png.stat().st_size > 10_000
    a, b = json.loads(plan.read_text()), json.loads(again.read_text())
    assert b["dim"] == 3 and len(a["probes"]) == len(b["probes"])
    for key in ("start", "direction", "contact", "gradient"):  # re-derived: equal to rounding
        x = np.array([p[key] for p in a["probes"]])
        assert np.allclose(x, [p[key] for p in b["probes"]], rtol=0, atol=1e-12 * np.abs(x).max())
    assert b["gamma"] == pytest.approx(a["gamma"], rel=1e-12)
    assert "Gamma" in first
    assert main(["plan", "mesh:tetrahedron", "--plan", str(plan)]) == 0  # the same mesh
    capsys.readouterr()


def test_bad_plan_files_are_one_line_exit_2(tmp_path, capsys):
    plan = tmp_path / "t.json"
    assert main(["plan", "mesh:tetrahedron", "--json", str(plan), "--method", "bg"]) == 0
    capsys.readouterr()
    data = json.loads(plan.read_text())
    cases = {
        "garbage.json": "{",
        "dim4.json": json.dumps(dict(data, dim=4)),
        "moved.json": json.dumps(
            dict(data, probes=[dict(data["probes"][0], start=[99.0, 99.0, 99.0])])
        ),
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
    for argv in (
        *(["plan", "--plan", str(tmp_path / n)] for n in cases),
        ["compare", "--plan", str(tmp_path / "dim4.json")],
        ["plan", "--plan", str(tmp_path / "missing.json")],
        ["plan", "--plan", str(plan), "--sigma", "0.3"],
        ["plan", "mesh:l-bracket", "--plan", str(plan)],
        ["plan", "star", "--plan", str(plan)],
        ["compare", "--plan", str(plan), "--dofs", "x,y,z"],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("probe: error: ") and err.count("\n") == 1, (argv, err)


def test_an_unobservable_spin_exits_2_naming_it_and_dofs_plans(monkeypatch, tmp_path, capsys):
    from test_spatial_plan import _spinning_candidates

    import planner.spatial.strategy as sp

    cands = _spinning_candidates(Mesh.builtin("stepped-shaft"))
    monkeypatch.setattr(sp, "spatial_candidates", lambda *a, **k: cands)
    assert main(["plan", "mesh:stepped-shaft"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rotation about the axis (0, 0, 1) through the centroid" in err
    assert "--dofs x,y,z,rx,ry" in err
    out = tmp_path / "s.json"
    argv = ["plan", "mesh:stepped-shaft", "--dofs", "x,y,z,rx,ry", "--json", str(out)]
    assert main(argv) == 0
    assert "(over x,y,z,rx,ry)" in capsys.readouterr().out
    assert json.loads(out.read_text())["dofs"] == ["x", "y", "z", "rx", "ry"]


def test_compare_a_mesh_and_a_spatial_plan(tmp_path, capsys):
    plan = tmp_path / "t.json"
    argv = ["plan", "mesh:tetrahedron", "--json", str(plan), "--max-probes", "8"]
    assert main([*argv, "--method", "bg"]) == 0
    capsys.readouterr()
    out = tmp_path / "c.json"
    # k = 8 only (the plan's count); tolerance 1 keeps the counts' covers small.
    argv = ["compare", "--plan", str(plan), "--k", "8", "--time-limit", "1", "--tolerance", "1"]
    assert main([*argv, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| 3-2-1 |" in text and "| plan file |" in text
    c = json.loads(out.read_text())
    assert c["ks"] == [8] and c["gamma"]["plan file"]["8"] == json.loads(plan.read_text())["gamma"]
    peers = [c["gamma"][m]["8"] for m in ("3-2-1", "d-optimal", "e-optimal", "a-optimal")]
    peers += [c["gamma"][m]["8"] for m in ("max-min", "random", "joshi-boyd")]
    assert c["gamma"]["planner"]["8"] <= min(peers) * (1 + 1e-9)
    assert main(["compare", "mesh:tetrahedron", "--k", "4"]) == 2  # below the 6 DOF
    assert "at least 6" in capsys.readouterr().err


def test_compare_takes_units_as_plan_does(tmp_path, capsys):
    """A metre mesh compares in its own units: bare lengths in metres, unit lengths
    converted; its Gamma_all is the millimetre part's over 1000."""
    from planner.cover import CoverProblem
    from planner.spatial.probes import spatial_candidates

    tet = Mesh.builtin("tetrahedron")
    tm = tet.trimesh.copy()
    tm.apply_scale(1e-3)
    stl = tmp_path / "tet_m.stl"
    tm.export(stl)
    g_mm = CoverProblem(spatial_candidates(tet, 0.5).gradients, 0.025).gamma_all
    out = tmp_path / "c.json"
    argv = ["compare", str(stl), "--units", "m", "--sigma", "0.0005", "--eps", "0.025mm"]
    argv += ["--k", "6", "--time-limit", "1", "--tolerance", "1", "--json", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    c = json.loads(out.read_text())
    assert c["gamma_all"] == pytest.approx(g_mm / 1000, rel=1e-9)
    assert main(["compare", "mesh:tetrahedron", "--units", "furlong", "--k", "6"]) == 2
    err = capsys.readouterr().err
    assert "unknown units 'furlong'" in err and err.count("\n") == 1


def test_units_convert_a_builtin_mesh_or_fail_in_one_line(capsys):
    # Found by review: --units was ignored for mesh:NAME.
    argv = ["plan", "mesh:tetrahedron", "--method", "greedy", "--json", "-"]
    assert main([*argv, "--units", "in"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["part"]["units"] == "in"
    assert main(["plan", "mesh:tetrahedron", "--units", "furlong"]) == 2
    err = capsys.readouterr().err
    assert "unknown units 'furlong'" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    "scale,unit,size",
    [(1e-3, "m", "0.04 mm across"), (1 / 25.4, "in", "1.57 mm across")],
)
def test_a_mesh_without_units_too_small_in_mm_is_refused_with_its_size_and_units(
    tmp_path, capsys, scale, unit, size
):
    # A 40 x 30 x 20 mm block written in metres or inches: the STL says nothing about
    # units, so it reads as a 0.04 (or 1.57) mm part, and the refusal must say so.
    import trimesh

    path = tmp_path / "block.stl"
    trimesh.creation.box((40 * scale, 30 * scale, 20 * scale)).export(path)
    assert main(["plan", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert size in err and "(the file gives no units)" in err
    assert err.endswith(f"give --units {unit}")
    # And with the unit given, it plans.
    assert main(["plan", str(path), "--units", unit]) == 0


def test_a_plausible_mesh_refused_for_another_reason_gets_no_units_advice(tmp_path, capsys):
    import trimesh

    path = tmp_path / "block.stl"
    trimesh.creation.box((40, 30, 20)).export(path)
    assert main(["plan", str(path), "--max-probes", "2"]) == 2
    assert "--units" not in capsys.readouterr().err
