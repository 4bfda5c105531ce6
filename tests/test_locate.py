"""planner.locate and ``probe locate``: readings in, poses out, for every kind of plan.

Readings are simulated with the exact casters of :mod:`planner.testing` (the part's real
boundary, arcs included; the mesh's triangles; a conveyor beam's crossings), not the
estimator's own model, at poses uniform in the sigma-ball with noise uniform within eps.
"""

from __future__ import annotations

import copy
import csv
import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import planner.kinds as kinds
from planner import Mesh, Part, locate, plan, plan_conveyor, plan_mesh
from planner.certificate.bound import certified_for_subsets
from planner.conveyor.beams import belt_axes
from planner.core.pose import PLANAR_POSE
from planner.estimation.locate import subset_bounds
from planner.planar.reading_model import ReadingModel
from planner.testing import (
    beam_crossings,
    displaced_vertices,
    feature_hits,
    first_hits,
    sample_ball,
)
from probe_cli.errors import INTERRUPTS
from probe_cli.main import main

RNG_SEED = 21


def rounded_rectangle(w=40.0, h=24.0, r=6.0, sag=1e-7) -> Part:
    hw, hh = w / 2, h / 2
    pts = []
    for cx, cy, a0 in [(hw - r, -hh + r, -0.5), (hw - r, hh - r, 0.0),
                       (-hw + r, hh - r, 0.5), (-hw + r, -hh + r, 1.0)]:  # fmt: skip
        n = max(4, math.ceil(0.5 * math.pi / (2 * math.acos(1 - sag / r))))
        t = math.pi * (a0 + 0.5 * np.arange(n + 1) / n)
        pts.append(np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)]))
    return Part(np.vstack(pts), name="rounded-rectangle", curves=1e-6)


# -- exact readings, independent of the estimator's model -------------------------------
def planar_readings(s, poses):
    S = np.array([p.start for p in s.probes])
    L = np.array([p.direction for p in s.probes])
    return np.array([feature_hits(s.part, o, S, L)[0] for o in poses])


def mesh_readings(s, poses):
    S = np.array([p.start for p in s.probes])
    L = np.array([p.direction for p in s.probes])
    out = []
    for o in poses:
        w = np.concatenate([o[:3], o[3:] * s.part.radius])
        out.append(first_hits(displaced_vertices(s.part, w), s.part.faces, S, L)[0])
    return np.array(out)


def conveyor_readings(layout, poses):
    belt, _ = belt_axes(layout.direction_deg)
    position = {k: j for b in layout.beams for j, k in enumerate(b["readings"])}
    out = np.full((len(poses), len(layout.probes)), np.nan)
    for r, o in enumerate(poses):
        moved = layout.part.transformed(o)
        for i, p in enumerate(layout.probes):
            t, _, _ = beam_crossings(moved, p.start, p.direction, belt)
            out[r, i] = t[position[i]]
    return out


def true_poses(s, n, rng, dim):
    """Poses uniform in 0.9 sigma (unweighted coordinates)."""
    w = sample_ball(rng, n, 0.9 * s.sigma, s.norm, dim)
    return w / kinds.kind_of(s).pose.scale(s.part.radius)


def pose_errors(found, truth, s):
    """Weighted pose errors (rotations times R), in the plan's pose space."""
    w = kinds.kind_of(s).pose.scale(s.part.radius)
    return np.linalg.norm((found.poses - truth) * w, axis=1)


@pytest.fixture(scope="module")
def lbracket():
    return plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025)


@pytest.fixture(scope="module")
def arcs():
    s = plan(rounded_rectangle(sag=1e-6), sigma=0.3, eps=0.025, tolerance=1e-6)
    assert s.part.has_arcs and any(s.part.boundary[p.feature].kind == "arc" for p in s.probes)
    return s


def _check_located(s, truth, readings, dim):
    found = locate(s, readings)
    assert found.consistent.all() and found.identified.all()
    assert (found.hypotheses == 1).all()
    assert np.isfinite(found.bound).all()
    assert (pose_errors(found, truth, s) <= found.bound).all()
    assert found.poses.shape == (len(truth), dim)
    return found


@pytest.mark.parametrize("which", ["lbracket", "arcs"])
def test_planar_plans_locate_exact_noisy_readings_within_their_bound(which, request):
    s = request.getfixturevalue(which)
    rng = np.random.default_rng(RNG_SEED)
    truth = true_poses(s, 60, rng, 3)
    R = planar_readings(s, truth) + rng.uniform(-1, 1, (60, s.count)) * 0.999 * s.eps
    found = _check_located(s, truth, R, 3)
    assert (found.bound == s.gamma_certified).all()
    assert found.coordinates == ("x", "y", "theta") and found.part.tolist() == [None] * 60


def test_a_spatial_plan_locates_exact_mesh_readings_within_its_bound():
    s = plan_mesh(Mesh.builtin("tetrahedron"), 0.5, 0.025, method="greedy")
    assert s.certified
    rng = np.random.default_rng(RNG_SEED)
    truth = true_poses(s, 30, rng, 6)
    R = mesh_readings(s, truth) + rng.uniform(-1, 1, (30, s.count)) * 0.999 * s.eps
    found = _check_located(s, truth, R, 6)
    assert found.coordinates == ("x", "y", "z", "rx", "ry", "rz")


def test_a_conveyor_layout_locates_exact_beam_crossings_within_its_bound():
    layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    assert layout.certified
    rng = np.random.default_rng(RNG_SEED)
    truth = true_poses(layout, 40, rng, 3)
    R = conveyor_readings(layout, truth)
    R += rng.uniform(-1, 1, R.shape) * 0.999 * layout.eps
    _check_located(layout, truth, R, 3)


def test_missing_readings_give_the_bound_of_the_probes_read(lbracket):
    s = lbracket
    rng = np.random.default_rng(RNG_SEED + 1)
    truth = true_poses(s, 40, rng, 3)
    R = planar_readings(s, truth) + rng.uniform(-1, 1, (40, s.count)) * 0.999 * s.eps
    R[::4, 0] = np.nan  # rows 0, 4, ... lose probe 0
    R[1::4, 1] = np.nan
    R[2, :2] = np.nan  # two probes left: nothing bounds the pose
    found = locate(s, R)
    used = np.isfinite(R)
    expected = certified_for_subsets(s, used)
    expected[used.sum(axis=1) < 3] = np.inf
    np.testing.assert_array_equal(found.bound, expected)
    lost = np.isfinite(found.bound) & (found.bound > s.gamma_certified)
    assert lost.sum() >= 15  # the subsets do cost bound, so the check above can fail
    ok = np.isfinite(found.bound)
    assert (pose_errors(found, truth, s)[ok] <= found.bound[ok]).all()
    assert not found.consistent[2] and not found.identified[2] and found.hypotheses[2] == 0


def test_subset_bounds_of_a_conveyor_layout_certify_the_probes_read():
    layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    sets = np.ones((2, len(layout.probes)), bool)
    sets[1, 0] = False
    b = subset_bounds(layout, sets, 3)
    assert b[0] == layout.gamma_certified
    assert b[1] > b[0] or math.isinf(b[1])


def test_blind_and_bumped_beams_are_inconsistent(lbracket):
    s = lbracket
    R = planar_readings(s, np.zeros((3, 3)))
    R[1, 2] = np.inf  # saw nothing, where every pose of the ball meets the part
    R[2, 0] += 10 * s.eps
    found = locate(s, R)
    assert found.consistent.tolist() == [True, False, False]
    assert found.identified.tolist() == [True, False, False]
    assert found.hypotheses.tolist() == [1, 0, 0]


# -- a fake global plan: the contract of issue 21's plans with a prior -------------------
class _FoldedModel:
    """The rectangle's exact readings with theta taken modulo pi: what a first-hit model of
    a part of symmetry 2 reads (the plan's edge-line model alone is not periodic)."""

    def __init__(self, base: ReadingModel) -> None:
        self.base, self.part, self.starts, self.dim = base, base.part, base.starts, 3

    def __len__(self) -> int:
        return len(self.base)

    @staticmethod
    def _fold(o):
        o = np.array(o, float, copy=True)
        o[..., 2] = (o[..., 2] + math.pi / 2) % math.pi - math.pi / 2
        return o

    def readings(self, o):
        return self.base.readings(self._fold(o))

    def weighted_jacobian(self, o):
        return self.base.weighted_jacobian(self._fold(o))


class FakeGlobalPlan:
    """A plan with a prior: seeds per row, a symmetry, its own sigma_local."""

    def __init__(self, s, seeds, symmetry=1):
        self.__dict__.update(copy.copy(s.__dict__))
        self.model = _FoldedModel(ReadingModel.of(s))
        self.seeds = np.asarray(seeds, float)
        self.symmetry = symmetry
        self.sigma_local = s.sigma
        self.gamma_certified, self.certified = s.gamma_certified, s.certified

    def locate_seeds(self, readings):
        return [self.seeds for _ in range(len(readings))]


@pytest.fixture
def fake_kind(monkeypatch):
    fake = kinds.Kind("fake-global", PLANAR_POSE, Part, FakeGlobalPlan, (), 2,
                      None, None, None, lambda p: p.model)  # fmt: skip
    monkeypatch.setattr(kinds, "KINDS", (*kinds.KINDS, fake))
    monkeypatch.setattr(kinds, "ALL_KINDS", (*kinds.ALL_KINDS, fake))
    return fake


@pytest.fixture(scope="module")
def rectangle():
    return plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)


def test_two_far_clusters_leave_the_pose_unidentified(fake_kind, rectangle):
    s = rectangle
    g = FakeGlobalPlan(s, [[0.0, 0.0, 0.0], [0.0, 0.0, math.pi]], symmetry=1)
    truth = np.array([[0.1, -0.1, 0.002], [0.0, 0.2, -0.003]])
    R = planar_readings(s, truth)
    found = locate(g, R)
    assert found.consistent.all()
    assert found.hypotheses.tolist() == [2, 2]
    assert not found.identified.any()


def test_seeds_a_turn_of_the_symmetry_apart_are_one_hypothesis(fake_kind, rectangle):
    s = rectangle
    g = FakeGlobalPlan(s, [[0.0, 0.0, 0.0], [0.0, 0.0, math.pi]], symmetry=2)
    truth = np.array([[0.1, -0.1, 0.002], [0.0, 0.2, -0.003]])
    R = planar_readings(s, truth)
    found = locate(g, R)
    assert found.identified.all() and found.hypotheses.tolist() == [1, 1]
    # Reported in the image nearest the nominal rotation, within the bound of the truth.
    assert (np.abs(found.poses[:, 2]) <= math.pi / 2).all()
    assert (pose_errors(found, truth, s) <= found.bound).all()
    # A truth turned by pi is the same pose: reported near the nominal one.
    turned = truth + [0.0, 0.0, math.pi]
    again = locate(g, g.model.readings(turned))
    assert again.identified.all()
    assert (pose_errors(again, truth, s) <= again.bound).all()


def test_seeds_that_explain_nothing_leave_no_hypothesis(fake_kind, rectangle):
    s = rectangle
    g = FakeGlobalPlan(s, [[3.0, 0.0, 0.0]])  # a seed far from the truth: sigma_local misses
    found = locate(g, planar_readings(s, np.zeros((1, 3))))
    assert found.hypotheses.tolist() == [0] and not found.consistent[0]


def test_bad_plan_attributes_and_widths_are_refused(fake_kind, rectangle):
    from planner.errors import PlanError

    g = FakeGlobalPlan(rectangle, [[0.0, 0.0, 0.0]], symmetry=0)
    with pytest.raises(PlanError, match="symmetry"):
        locate(g, np.zeros((1, rectangle.count)))
    with pytest.raises(PlanError, match="readings per row"):
        locate(rectangle, np.zeros((1, rectangle.count + 1)))


# -- the command line ----------------------------------------------------------------------
def _write_readings(path, R, header=None):
    header = header or [f"r{i}" for i in range(R.shape[1])]
    rows = [",".join("" if np.isnan(v) else repr(v) for v in r) for r in R.tolist()]
    path.write_text(",".join(header) + "\n" + "\n".join(rows) + "\n")


def _run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_round_trip_matches_the_library(tmp_path, capsys, lbracket):
    s = lbracket
    s.save(tmp_path / "plan.json")
    rng = np.random.default_rng(RNG_SEED + 2)
    truth = true_poses(s, 25, rng, 3)
    R = planar_readings(s, truth) + rng.uniform(-1, 1, (25, s.count)) * 0.999 * s.eps
    R[3, 1] = np.nan
    _write_readings(tmp_path / "r.csv", R)
    code, out, err = _run([
        "locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv"),
        "--out", str(tmp_path / "out.csv"),
    ], capsys)  # fmt: skip
    assert code == 0 and out == "" and err == ""
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out.csv").read_text())))
    assert list(rows[0]) == ["x", "y", "theta", "bound", "consistent", "identified", "hypotheses"]
    got = np.array([[float(r[k]) for k in ("x", "y", "theta", "bound")] for r in rows])
    found = locate(s, R)
    np.testing.assert_allclose(got[:, :3], found.poses, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(got[:, 3], found.bound, rtol=1e-10)
    assert all(r["identified"] == "True" and r["hypotheses"] == "1" for r in rows)
    # stdout (not a terminal): the same CSV
    code, out, _ = _run(["locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv")], capsys)
    assert code == 0 and out == (tmp_path / "out.csv").read_text()
    assert not list(tmp_path.glob("*.tmp"))


def test_cli_in_chunks_writes_what_one_batch_writes(tmp_path, capsys, monkeypatch, lbracket):
    import probe_cli.commands.locate as command

    s = lbracket
    s.save(tmp_path / "plan.json")
    rng = np.random.default_rng(RNG_SEED + 3)
    R = planar_readings(s, true_poses(s, 7, rng, 3))
    R[2, 0] = np.nan
    R[5, 1] += 1.0
    _write_readings(tmp_path / "r.csv", R)
    args = ["locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv")]
    whole = _run(args, capsys)
    monkeypatch.setattr(command, "CHUNK_ROWS", 3)
    assert _run(args, capsys) == whole and whole[0] == 1


def test_cli_prints_a_table_on_a_terminal(tmp_path, capsys, monkeypatch, lbracket):
    lbracket.save(tmp_path / "plan.json")
    _write_readings(tmp_path / "r.csv", planar_readings(lbracket, np.zeros((2, 3))))
    monkeypatch.setattr("sys.stdout.isatty", lambda: True)
    args = ["locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv")]
    code, out, _ = _run(args, capsys)
    lines = out.splitlines()
    assert code == 0 and lines[0].split()[:4] == ["row", "x", "y", "theta"]
    assert len(lines) == 3 and lines[1].split()[-3:] == ["yes", "yes", "1"]
    code, out, _ = _run([*args, "--out", "-"], capsys)  # the CSV, even on a terminal
    assert code == 0 and out.splitlines()[0] == "x,y,theta,bound,consistent,identified,hypotheses"


def test_cli_exit_code_one_on_an_inconsistent_row(tmp_path, capsys, lbracket):
    s = lbracket
    s.save(tmp_path / "plan.json")
    R = planar_readings(s, np.zeros((3, 3)))
    R[1, 0] += 1.0
    _write_readings(tmp_path / "r.csv", R)
    code, out, _ = _run(["locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv")], capsys)
    assert code == 1
    flags = [line.split(",")[4:7] for line in out.splitlines()[1:]]
    assert flags == [["True", "True", "1"], ["False", "False", "0"], ["True", "True", "1"]]


@pytest.mark.parametrize(
    "text, message",
    [
        ("r0,r1,r2\n1,2,3\n", "columns do not match the plan's 4 probes (r0 ... r3): missing r3"),
        ("r0,r1,r2,r3,r4\n1,2,3,4,5\n", "extra r4"),
        ("r0,r1,r2,r3\n1,2,3,4\n1,2,abc,4\n", "row 2, column r2 (line 3): 'abc' is not a number"),
        ("r0,r1,r2,r3\n1,2,3,4\n\n1,2,3,4\n5,6,7\n", "row 3 (line 5): column r3 is missing"),
        ("r0,r1,r2,r3\n1,2,3,4,5\n", "row 1 (line 2): a cell past the last column"),
        ("r0,r1,r2,r3\n1,2,3,1_0\n", "row 1, column r3 (line 2): '1_0' is not a number"),
        ("", "empty file"),
        ("r0,r1,r2,r3\n", "no rows of readings after the header"),
        ("r0,r0,r1,r2,r3\n1,1,2,3,4\n", "repeated r0"),
    ],
)
def test_cli_bad_readings_are_one_line_and_exit_2(tmp_path, capsys, lbracket, text, message):
    lbracket.save(tmp_path / "plan.json")
    (tmp_path / "r.csv").write_text(text)
    code, out, err = _run(["locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv")], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err, err


def test_cli_refuses_a_plan_file_that_is_not_a_plan_and_an_out_over_an_input(
    tmp_path, capsys, lbracket
):
    (tmp_path / "r.csv").write_text("r0,r1,r2,r3\n1,2,3,4\n")
    code, _, err = _run(["locate", str(tmp_path / "r.csv"), str(tmp_path / "r.csv")], capsys)
    assert code == 2 and err.count("\n") == 1 and "r.csv" in err and "plan" in err
    lbracket.save(tmp_path / "plan.json")
    args = ["locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv")]
    code, _, err = _run([*args, "--out", str(tmp_path / "r.csv")], capsys)
    assert code == 2 and "would be overwritten" in err
    code, _, err = _run([*args, "--out", str(tmp_path / "no" / "o.csv")], capsys)
    assert code == 2 and "there is no folder" in err
    code, _, err = _run(["locate", str(tmp_path / "plan.json"), str(tmp_path / "no.csv")], capsys)
    assert code == 2 and "no such file" in err


def test_cli_interrupted_writes_nothing(tmp_path, capsys, monkeypatch, lbracket):
    import probe_cli.commands.locate as command

    lbracket.save(tmp_path / "plan.json")
    _write_readings(tmp_path / "r.csv", planar_readings(lbracket, np.zeros((2, 3))))

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(command, "locate", interrupted)
    out = tmp_path / "out.csv"
    try:
        code, stdout, err = _run(
            ["locate", str(tmp_path / "plan.json"), str(tmp_path / "r.csv"), "--out", str(out)],
            capsys,
        )
    finally:
        INTERRUPTS.clear()  # main keeps the interrupts it saw; the next in-process run must not
    assert code == 130 and stdout == "" and "interrupted" in err
    assert not out.exists() and not list(tmp_path.glob("*.tmp"))


def _brute_clusters(points, radius, R, n):
    """Connected components of poses within radius, turns by 2 pi / n folded (a union-find)."""
    parent = list(range(len(points)))

    def find(i):
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(len(points)):
        for j in range(i):
            best = math.inf
            for k in range(n):
                d = points[i] - points[j]
                turn = d[2] - 2 * math.pi * k / n
                turn = (turn + math.pi) % (2 * math.pi) - math.pi
                best = min(best, math.hypot(d[0], d[1], R * turn))
            if best <= radius:
                parent[find(i)] = find(j)
    return len({find(i) for i in range(len(points))})


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(0, 4), min_size=1, max_size=6),
    st.integers(1, 4),
    st.integers(0, 2**31),
)
def test_hypotheses_match_a_brute_force_union_find(counts, n, seed):
    from planner.estimation.locate import _Folding, _hypotheses

    rng = np.random.default_rng(seed)
    R, radius = 5.0, 0.5
    rows = np.repeat(np.arange(len(counts)), counts)
    # Poses near a few centres (so that some link and some do not), angles anywhere.
    centres = rng.uniform(-1, 1, (3, 3)) * [1.0, 1.0, math.pi]
    sols = centres[rng.integers(0, 3, len(rows))] + rng.normal(0, 0.15, (len(rows), 3))
    ok = rng.random(len(rows)) < 0.8
    worst = rng.random(len(rows))
    folding = _Folding(PLANAR_POSE, n, R, "2")
    radii = np.full(len(counts), radius)
    poses, consistent, hyp = _hypotheses(rows, sols, ok, worst, len(counts), radii, folding)
    for i in range(len(counts)):
        mine = np.flatnonzero((rows == i) & ok)
        assert hyp[i] == (_brute_clusters(sols[mine], radius, R, n) if mine.size else 0)
        assert consistent[i] == bool(mine.size)
        if mine.size:  # the best-fitting consistent solution is reported
            np.testing.assert_array_equal(poses[i], sols[mine[np.argmin(worst[mine])]])


def test_bench_table_renders_the_locate_benchmark(tmp_path):
    import importlib.util
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("bench_table", root / "scripts/bench_table.py")
    table = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(table)
    row = {"plan": "l-bracket (lines)", "probes": 4, "rows": 1000, "sets_per_s_cpu": 25000.0,
           "sets_per_s_wall": 9000.0, "sets_per_s_marginal": 60000.0, "sim_sets_per_s": 4000.0,
           "locate_over_sim": 6.25}  # fmt: skip
    (tmp_path / "locate.json").write_text(json.dumps({"goal_sets_per_s": 20000, "results": [row]}))
    text = table.render(tmp_path)
    assert "`probe locate` through the command line" in text
    assert "| l-bracket (lines) | 4 | 1,000 | 25,000 | 9,000 | 60,000 | 4,000 | 6.25 |" in text


def test_a_spatial_symmetry_folds_turns_about_the_vertical():
    from scipy.spatial.transform import Rotation

    from planner.core.pose import SPATIAL_POSE
    from planner.estimation.locate import _Folding

    f = _Folding(SPATIAL_POSE, 4, 10.0, "2")
    pose = np.array([0.1, -0.2, 0.05, 0.01, -0.02, 0.03])
    turned = pose.copy()  # the same pose, the part turned a quarter about its vertical axis
    quarter = Rotation.from_rotvec([0, 0, math.pi / 2])
    turned[3:] = (Rotation.from_rotvec(pose[3:]) * quarter).as_rotvec()
    d = f.pairwise(np.array([[pose, turned]]))[0]
    assert d[0, 1] < 1e-9 and d[1, 0] < 1e-9
    np.testing.assert_allclose(f.canonical(np.array([turned]))[0], pose, atol=1e-12)
    assert _Folding(SPATIAL_POSE, 1, 10.0, "2").pairwise(np.array([[pose, turned]]))[0, 0, 1] > 10


_CELLS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=64).map(repr),
    st.sampled_from(["", " ", "nan", "NaN", "inf", "-inf", " 1.5 ", "1e-3"]),
    st.sampled_from(["abc", "1_0", "--1", "1.2.3", "0x10"]),
)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.lists(_CELLS, min_size=3, max_size=3), min_size=1, max_size=6))
def test_readings_files_parse_as_a_cell_by_cell_reader_would(tmp_path_factory, rows):
    from probe_cli.errors import CliError
    from probe_cli.readings import read_readings

    path = tmp_path_factory.mktemp("csv") / "r.csv"
    path.write_text("r0,r1,r2\n" + "\n".join(",".join(r) for r in rows) + "\n")
    # The reference: Python's float per cell, an empty cell missing, text refused.
    bad = None
    for i, row in enumerate(rows):
        for name, cell in zip(["r0", "r1", "r2"], row, strict=True):
            c = cell.strip()
            if c and ("_" in c or not _floats(c)):
                bad = bad or (i + 1, name)
    if bad:
        with pytest.raises(CliError) as err:
            read_readings(path, 3)
        assert f"row {bad[0]}, column {bad[1]} " in str(err.value)
        return
    want = [[float(c) if c.strip() else math.nan for c in row] for row in rows]
    np.testing.assert_array_equal(read_readings(path, 3), np.array(want))


def _floats(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def test_the_bound_of_a_row_is_the_bound_validate_holds_its_trials_to(lbracket):
    from sim.campaigns.trial import held_to

    mesh = plan_mesh(Mesh.builtin("tetrahedron"), 0.5, 0.025, method="greedy")
    for s in (lbracket, mesh):
        sets = np.ones((4, s.count), bool)
        sets[1, 0] = False
        sets[2, :2] = False
        sets[3, 1:] = False
        np.testing.assert_array_equal(subset_bounds(s, sets, kinds.kind_of(s).pose.dim),
                                      held_to(s, sets))  # fmt: skip
