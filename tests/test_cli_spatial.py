"""`probe plan` on meshes: 6-DOF plans from the command line."""

from __future__ import annotations

import json

from planner.mesh import Mesh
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
    Mesh.builtin("block-pocket").trimesh.export(stl)
    assert main(["plan", str(stl), "--units", "mm", "--sigma", "0.02in", "--method", "bg"]) == 0
    assert "probes" in capsys.readouterr().out


def test_bad_mesh_input_is_one_line_exit_2(tmp_path, capsys):
    broken = tmp_path / "broken.stl"
    broken.write_text("solid x\nendsolid x\n")
    for argv in (
        ["plan", str(broken)],
        ["plan", "mesh:nosuch"],
        ["plan", "mesh:tetrahedron", "--dofs", "xy"],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("probe: error: ") and err.count("\n") == 1, err
