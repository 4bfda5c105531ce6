"""STEP solids: reading, exact readings against Open CASCADE, the cylinder drift, refusals."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner.brep.candidates import brep_candidates
from planner.brep.drift import cylinder_drift
from planner.brep.part import BrepPart
from planner.brep.reading_model import BrepReadingModel
from planner.brep.samples import write_sample
from planner.errors import PartError
from planner.spatial.so3 import rotation_matrices

ROOT = Path(__file__).resolve().parents[1]
# CI lays shared/ beside the clone; a worktree of this machine finds it at /work/shared.
DATA = ROOT.parent / "shared" / "data" / "step3d"
if not DATA.is_dir():
    DATA = Path("/work/shared/data/step3d")


@pytest.fixture(autouse=True, scope="module")
def _step_data():
    # A missing data set fails, as the CAD drawings' do (test_check_plan), never skips.
    assert DATA.is_dir(), f"the shared STEP parts are missing: expected them in {DATA}"


@pytest.fixture(scope="module")
def bracket():
    return BrepPart.from_file(DATA / "angle_bracket.step")


def _shape(path):
    from OCP.STEPControl import STEPControl_Reader

    r = STEPControl_Reader()
    r.ReadFile(str(path))
    r.TransferRoots()
    return r.OneShape()


def test_reads_faces_units_volume(bracket):
    kinds = list(bracket.surfaces.kind)
    assert kinds.count("plane") == 14 and kinds.count("cylinder") == 3
    radii = sorted(bracket.surfaces.radius[bracket.surfaces.is_cylinder].round(3))
    assert radii == [3.3, 3.3, 4.2]
    assert bracket.units == "mm" and "units from the STEP file: mm" in bracket.notes
    assert bracket.volume == pytest.approx(23016.95, abs=0.01)
    # The tessellation is watertight and within its deflection of the exact volume.
    assert abs(bracket._tm.volume - bracket.volume) < 1e-4 * bracket.volume
    holes = [r["outward"] for r in bracket.surfaces.records if r["kind"] == "cylinder"]
    assert holes == [False, False, False]


def test_exact_readings_match_open_cascade_intersector(bracket):
    """Valid candidates at poses in the ball, against Open CASCADE's intersector and
    classifier: the exact reading, the first hit on the probe's face, the start outside."""
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.gp import gp_Dir, gp_Lin, gp_Pnt
    from OCP.IntCurvesFace import IntCurvesFace_ShapeIntersector
    from OCP.TopAbs import TopAbs_FACE, TopAbs_OUT
    from OCP.TopExp import TopExp_Explorer

    shape = _shape(DATA / "angle_bracket.step")
    faces, ex = [], TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():  # the reader's order: a face's index is its surface record's
        faces.append(ex.Current())
        ex.Next()
    c = brep_candidates(bracket, 0.5)
    rng = np.random.default_rng(1)
    cyl = np.flatnonzero(bracket.surfaces.is_cylinder[c.surface])
    pl = np.flatnonzero(bracket.surfaces.is_plane[c.surface])
    pick = np.concatenate([rng.choice(cyl, 12, replace=False), rng.choice(pl, 12, replace=False)])
    model = BrepReadingModel(bracket, c.starts[pick], c.directions[pick], sigma=0.5)
    poses = rng.normal(size=(4, 6)) * 0.15
    poses[:, 3:] /= bracket.radius
    got = model.readings(poses)
    inter = IntCurvesFace_ShapeIntersector()
    inter.Load(shape, 1e-9)
    Q = rotation_matrices(poses[:, 3:])
    cen = bracket.centroid
    for b in range(len(poses)):
        for j, i in enumerate(pick):
            # The beam in the part's frame (the part moved by the pose).
            s = Q[b].T @ (c.starts[i] - cen - poses[b, :3]) + cen
            d = Q[b].T @ c.directions[i]
            inter.Perform(gp_Lin(gp_Pnt(*s), gp_Dir(*d)), 0.0, 1e6)
            ts = [inter.WParameter(k) for k in range(1, inter.NbPnt() + 1)]
            assert got[b, j] == pytest.approx(min(ts), abs=1e-9)
            # The first hit is on the probe's own face, and the start is outside the solid.
            first = 1 + int(np.argmin(ts))
            assert faces[int(c.surface[i])].IsSame(inter.Face(first))
            inside = BRepClass3d_SolidClassifier(shape, gp_Pnt(*s), 1e-9)
            assert inside.State() == TopAbs_OUT


@pytest.mark.parametrize(
    "name, norm",
    [
        ("angle_bracket", "2"),
        pytest.param("flanged_bushing", "2", marks=pytest.mark.slow),
        pytest.param("flanged_bushing", "inf", marks=pytest.mark.slow),
    ],
)
def test_cylinder_drift_bounds_gradient_motion(name, norm):
    """The gradient of every cylinder probe at poses in the ball stays within its drift."""
    part = BrepPart.from_file(DATA / f"{name}.step")
    sigma = 0.5 if norm == "2" else 0.25
    c = brep_candidates(part, sigma, norm)
    S = part.surfaces
    cyl = np.flatnonzero(S.is_cylinder[c.surface])[::5]
    k = c.surface[cyl]
    comps, total = cylinder_drift(
        part.centroid, part.radius, c.contacts[cyl], c.directions[cyl], c.normals[cyl],
        S.radius[k], sigma, norm, axes=S.vector[k], origins=S.point[k],
    )  # fmt: skip
    model = BrepReadingModel(part, c.starts[cyl], c.directions[cyl], sigma=sigma, norm=norm)
    rng = np.random.default_rng(2)
    if norm == "2":
        w = rng.normal(size=(400, 6))
        w *= sigma / np.linalg.norm(w, axis=1, keepdims=True)  # on the sphere: the worst poses
    else:
        w = rng.choice([-sigma, sigma], size=(400, 6))  # the cube's corners
    o = w.copy()
    o[:, 3:] /= part.radius
    G = model.weighted_jacobian(o)
    dev = np.abs(G - c.gradients[cyl][None])
    assert np.isfinite(total).all()
    assert (dev <= comps[None] + 1e-12).all()
    assert (np.linalg.norm(G - c.gradients[cyl][None], axis=2) <= total[None] + 1e-12).all()
    # ... and the bound is not vacuous: the gradients do move, by a good part of it.
    assert (dev.max(axis=0) > 0.2 * comps).any()


@pytest.mark.slow
def test_dowel_pin_refused_naming_the_axis(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "probe_cli", "plan", str(DATA / "dowel_pin.step")],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "rotation about the axis (0, 0, 1) through the centroid" in r.stderr
    assert "--dofs x,y,z,rx,ry" in r.stderr


def test_without_open_cascade_one_line_naming_the_extra(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ocp(name, *a, **k):
        if name == "OCP" or name.startswith("OCP."):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ocp)
    with pytest.raises(PartError, match=r"dowel_pin.step: .*pip install 'probe-testbed\[step\]'"):
        BrepPart.from_file(DATA / "dowel_pin.step")


def test_solid_out_of_range_is_one_line():
    with pytest.raises(PartError, match="solid 3 is not in the file: it holds 1 solid"):
        BrepPart.from_file(DATA / "dowel_pin.step", solid=3)


@pytest.mark.slow
def test_bracket_plan_certifies_and_round_trips(bracket, tmp_path):
    from planner.brep.strategy import BrepStrategy, plan_brep
    from planner.kinds import load_plan

    s = plan_brep(bracket)
    assert s.certified and np.isfinite(s.gamma_certified)
    data = json.loads(s.to_json())
    part = data["part"]
    assert len(part["surfaces"]) == 17 and part["volume"] == pytest.approx(23016.95, abs=0.01)
    assert {"kind", "point", "axis", "radius", "outward"} <= set(
        next(r for r in part["surfaces"] if r["kind"] == "cylinder")
    )
    assert all(isinstance(p["surface"], int) for p in data["probes"])
    back = load_plan(s.to_json())
    assert isinstance(back, BrepStrategy) and back.gamma_certified == pytest.approx(
        s.gamma_certified, rel=1e-9
    )
    # A forged contact is refused.
    data["probes"][0]["contact"][0] += 0.01
    with pytest.raises(Exception, match="stored contact"):
        load_plan(json.dumps(data))


def test_step_in_inches_keeps_its_unit(tmp_path):
    f = write_sample(tmp_path / "block_in.step", units="in")
    assert "INCH" in f.read_text()  # the file itself is in inches
    p = BrepPart.from_file(f)
    assert p.units == "in" and "units from the STEP file: in" in p.notes
    assert p.volume == pytest.approx((8000 - np.pi * 9 * 10) / 25.4**3, rel=1e-9)
    assert sorted(p.surfaces.radius[p.surfaces.is_cylinder]) == pytest.approx([3 / 25.4])
    mm = BrepPart.from_file(f, units="mm")
    assert mm.volume == pytest.approx(p.volume * 25.4**3, rel=1e-9)


@pytest.mark.slow
def test_step_in_inches_plans_and_validates(tmp_path):
    f = write_sample(tmp_path / "block_in.step", units="in")
    plan = tmp_path / "plan.json"
    run = [sys.executable, "-m", "probe_cli"]
    cmd = [*run, "plan", str(f), "--json", str(plan)]  # the defaults, converted to inches
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    data = json.loads(plan.read_text())
    assert data["part"]["units"] == "in" and data["sigma"] == pytest.approx(0.5 / 25.4)
    r = subprocess.run([*run, "validate", "--plan", str(plan), str(f), "--trials", "200"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert " violations  0" in r.stdout


@pytest.mark.slow
def test_pybullet_within_eps_over_20_of_the_exact_model(bracket, tmp_path):
    """The campaign measures the tessellation's readings against the exact model."""
    from planner.brep.strategy import TESSELLATION_GAP, plan_brep
    from sim.campaigns.campaign import run_campaign

    s = plan_brep(bracket, method="greedy")
    summary = run_campaign(s, 60, tmp_path, seed=0, progress=False)
    assert 0 < summary["tessellation_gap"] <= TESSELLATION_GAP * s.eps
    assert summary["violations"] == 0 and "within" in summary["tessellation_note"]


def _two_solids(path: Path) -> None:
    """A 40 x 20 x 10 mm block and a separate 5 mm cube, in one STEP file (an assembly)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Pnt
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer
    from OCP.TopoDS import TopoDS_Compound

    small = BRepPrimAPI_MakeBox(gp_Pnt(100, 0, 0), 5, 5, 5).Shape()
    big = BRepPrimAPI_MakeBox(40, 20, 10).Shape()
    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    b.Add(comp, small)  # the small one first: the default must still be the big one
    b.Add(comp, big)
    w = STEPControl_Writer()
    w.Transfer(comp, STEPControl_AsIs)
    w.Write(str(path))


def test_assembly_takes_the_largest_solid_and_solid_picks_another(tmp_path):
    import argparse

    from probe_cli.spatial import load_mesh

    f = tmp_path / "two.step"
    _two_solids(f)
    big = BrepPart.from_file(f)
    assert big.volume == pytest.approx(8000.0, rel=1e-9)
    assert any("holds 2 solids: planned solid 1, the largest by volume" in n for n in big.notes)
    small = load_mesh(argparse.Namespace(part=str(f), units=None, solid=0))
    assert small.volume == pytest.approx(125.0, rel=1e-9)
    assert small.centroid == pytest.approx([102.5, 2.5, 2.5])
    with pytest.raises(PartError, match="solid 2 is not in the file: it holds 2 solids"):
        BrepPart.from_file(f, solid=2)
