"""Global identification (planner.identify): symmetry, the proof, its witness, the plan
file, the seeds, the command line. Oracles: an independent exact ray caster
(planner.raycast.first_hit on the moved outline) and brute-force random pose pairs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planner import Part, plan
from planner.errors import PlanError
from planner.identify.beams import BeamEnclosure, BeamModel, beam_candidates
from planner.identify.plan import GlobalPlan, plan_global
from planner.identify.prior import PosePrior, pose_distance
from planner.identify.proof import prove
from planner.identify.symmetry import symmetry_order
from planner.kinds import load_plan, plan_kind
from planner.raycast.polygon import first_hit
from probe_cli.main import main

EPS = 0.025


def independent_readings(part, starts, dirs, poses):
    """Readings by casting each beam on the outline moved to each pose (world frame)."""
    out = np.empty((len(poses), len(starts)))
    for i, p in enumerate(poses):
        out[i] = first_hit(part.transformed(p), starts, dirs)[0]
    return out


@pytest.fixture(scope="module")
def small_plan():
    return plan_global(
        Part.builtin("l-bracket"), PosePrior(20.0, 1.0), sigma_local=6.0, directions=12, offsets=7
    )


@pytest.mark.parametrize(
    "name, order", [("rectangle", 2), ("gear:12", 12), ("l-bracket", 1), ("star", 5)]
)
def test_symmetry_orders(name, order):
    assert symmetry_order(Part.builtin(name))[0] == order


def test_near_symmetric_outline_counts_within_tolerance_only():
    v = Part.builtin("rectangle").vertices.copy()
    v[1] += [1e-9, 0.0]  # far below eps: still symmetric, with its deviation reported
    n, dev = symmetry_order(Part(v))
    assert n == 2 and 0 < dev < 1e-8
    v[1] += [1e-3, 0.0]  # 1 um: not symmetric at the default tolerance (1e-7 R)
    assert symmetry_order(Part(v))[0] == 1


def test_enclosures_hold_the_exact_readings():
    part = Part.builtin("t-slot")
    s, d = beam_candidates(part, 5.0, 8, 5)
    enc, rng = BeamEnclosure(part, s, d), np.random.default_rng(3)
    h = np.array([0.3, 0.3, 0.02])
    C = np.column_stack([rng.uniform(-5, 5, (200, 2)), rng.uniform(0, 2 * np.pi, 200)])
    lo, hi = enc.enclose(C, h)
    for _ in range(5):
        P = C + rng.uniform(-1, 1, C.shape) * h
        r = independent_readings(part, s, d, P)
        assert ((r >= lo - 1e-9) & (r <= hi + 1e-9)).all()


def test_beam_model_matches_independent_caster():
    part = Part.builtin("gear:12")
    s, d = beam_candidates(part, 3.0, 6, 5)
    poses = PosePrior(None, 3.0).sample(np.random.default_rng(1), 50, 1)
    assert np.allclose(
        BeamModel(part, s, d).readings(poses), independent_readings(part, s, d, poses),
        rtol=0, atol=1e-9,
    )  # fmt: skip


def test_one_beam_on_a_rectangle_is_refuted_with_a_real_witness():
    rect = Part.builtin("rectangle")
    s, d = np.array([[-60.0, 12.5]]), np.array([[1.0, 0.0]])
    proof = prove(rect, s, d, PosePrior(None, 1.0), 2, EPS, 5.0)
    assert not proof.identifies and proof.exact_witness
    a, b = proof.witness
    ra, rb = independent_readings(rect, s, d, proof.witness)
    assert np.abs(ra - rb).max() <= 2 * EPS
    assert pose_distance(a, b, rect.radius, 2) > 5.0


def test_proven_layout_survives_brute_force_pairs(small_plan):
    assert small_plan.identifies and math.isfinite(small_plan.gamma_certified)
    part, prior = small_plan.part, small_plan.prior
    rng = np.random.default_rng(7)
    A, B = prior.sample(rng, 5000, 1), prior.sample(rng, 5000, 1)
    s, d = small_plan.starts, small_plan.directions
    ra, rb = independent_readings(part, s, d, A), independent_readings(part, s, d, B)
    with np.errstate(invalid="ignore"):
        diff = np.where(np.isinf(ra) & np.isinf(rb), 0.0, np.abs(ra - rb)).max(axis=1)
    far = pose_distance(A, B, part.radius, 1) > small_plan.sigma_local
    assert far.sum() > 100 and (diff[far] > 2 * EPS).all()


def test_global_plan_round_trips_and_loads_by_kind(small_plan):
    text = small_plan.to_json()
    data = json.loads(text)
    assert data["schema"] == "probe-plan/3" and data["identifies"] is True
    for key in ("prior", "symmetry", "identifies", "separation", "sigma_local"):
        assert key in data
    back = load_plan(text)
    assert isinstance(back, GlobalPlan) and plan_kind(data).name == "global"
    assert back.to_dict()["probes"] == data["probes"]
    assert back.gamma_certified == small_plan.gamma_certified
    data["symmetry"] = 3
    with pytest.raises(PlanError, match="symmetry"):
        GlobalPlan.from_json(data)


def test_older_plans_still_load():
    s = plan(Part.builtin("rectangle"), sigma=0.5, eps=EPS, method="greedy")
    d = s.to_dict()
    assert type(load_plan(d)).__name__ == "Strategy"
    d1 = {k: v for k, v in d.items() if k != "dofs"} | {"schema": "probe-plan/1"}
    d1["part"] = {k: v for k, v in d["part"].items() if k != "boundary"}
    assert load_plan(d1).count == s.count


def test_seeds_find_the_true_pose(small_plan):
    rng = np.random.default_rng(11)
    truth = small_plan.prior.sample(rng, 200, 1)
    R = small_plan.reading_model().readings(truth)
    R[::7, 0] = np.nan  # missing readings are skipped
    seeds = small_plan.locate_seeds(R)
    near = [
        pose_distance(sd, t, small_plan.part.radius, 1).min() <= small_plan.sigma_local
        for sd, t in zip(seeds, truth, strict=True)
    ]
    assert all(len(sd) >= 1 for sd in seeds) and all(near)


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "l-bracket", "--rotation", "any", "--window", "-1mm"],
        ["plan", "l-bracket", "--rotation", "181", "--window", "1mm"],
        ["plan", "l-bracket", "--rotation", "any", "--window", "1km"],
        ["plan", "mesh:tetrahedron", "--rotation", "any", "--window", "1mm"],
        ["plan", "rectangle", "--conveyor", "30", "--rotation", "any", "--window", "1mm"],
    ],
)
def test_bad_prior_input_is_one_line_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1


def test_cli_global_plan(tmp_path, capsys):
    out = tmp_path / "g.json"
    argv = ["plan", "l-bracket", "--rotation", "20", "--window", "1mm", "--sigma-local", "6mm"]
    assert main([*argv, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "identifies       true" in text and "symmetry         1" in text
    assert json.loads(out.read_text())["schema"] == "probe-plan/3"
