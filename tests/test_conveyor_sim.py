"""Conveyor validation in pybullet (issue 11): quantised scans, jitter, the certified bound."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner import Part
from planner.conveyor.plan import plan_conveyor
from planner.planar.reading_model import ReadingModel
from planner.raycast import sample_ball
from sim.errors import SimError
from sim.physics.conveyor import ray_slack, scan_readings, validate_conveyor
from sim.physics.scene import Scene

SPEED, RATE, DEG = 200.0, 1000.0, 20.0


def _plan(name, **kw):
    return plan_conveyor(Part.builtin(name), DEG, 0.3, speed=SPEED, scan_rate=RATE, **kw)


def _model(plan):
    P = plan.probes
    return ReadingModel(
        plan.part, [p.start for p in P], [p.direction for p in P], [p.edge for p in P]
    )


@pytest.mark.parametrize("name", ["star", "l-bracket"])
def test_scan_readings_are_quantised_within_eps_and_fill_it(name):
    plan = _plan(name, jitter=3e-5, encoder=50.0)
    part = plan.part
    rng = np.random.default_rng(2)
    poses = sample_ball(rng, 200, plan.sigma, part.radius)
    with Scene(part, table=False) as scene:
        readings, matched = scan_readings(plan, scene, poses, rng)
        fuzz = ray_slack(part, scene.thickness)
    assert matched.all()
    err = readings - _model(plan).readings(poses)
    slope = min(abs(float(p.normal @ p.direction)) for p in plan.probes)
    assert np.abs(err).max() <= plan.eps + fuzz / slope
    # Quantisation is real: errors spread over most of [-eps, eps], on both sides.
    assert err.max() > 0.8 * plan.eps and err.min() < -0.8 * plan.eps


def test_fine_scans_without_jitter_match_the_exact_model():
    plan = plan_conveyor(Part.builtin("t-slot"), DEG, 0.3, speed=10.0, scan_rate=1e4)
    assert plan.eps == pytest.approx(5e-4)
    rng = np.random.default_rng(0)
    poses = sample_ball(rng, 4, plan.sigma, plan.part.radius)
    with Scene(plan.part, table=False) as scene:
        readings, matched = scan_readings(plan, scene, poses, rng)
        fuzz = ray_slack(plan.part, scene.thickness)
    assert matched.all()
    err = np.abs(readings - _model(plan).readings(poses))
    slope = min(abs(float(p.normal @ p.direction)) for p in plan.probes)
    assert err.max() <= plan.eps + fuzz / slope


def test_validation_holds_the_bound_and_can_fail():
    plan = _plan("t-slot", jitter=2e-5)
    v = validate_conveyor(plan, trials=300, seed=4)
    assert v.violations == 0 and v.mismatched == 0 and v.inconsistent == 0 and v.certified
    assert 0.2 < v.max_ratio <= 1.0
    assert v.max_reading_error <= v.eps_used
    json.dumps(v.to_dict(), allow_nan=False)
    # The same scans held to a quarter of the timing eps: the check must catch it.
    tight = dataclasses.replace(plan, eps=plan.eps / 4)
    assert validate_conveyor(tight, trials=100, seed=4).violations > 0


def test_validation_is_seeded():
    plan = _plan("rectangle")
    a = validate_conveyor(plan, trials=40, seed=9)
    b = validate_conveyor(plan, trials=40, seed=9)
    np.testing.assert_array_equal(a.errors, b.errors)


def test_validation_refuses_plans_it_cannot_simulate():
    plan = plan_conveyor(Part.builtin("star"), DEG, 0.3, eps=0.1)
    with pytest.raises(SimError, match="speed and scan_rate"):
        validate_conveyor(plan, trials=5)
    unknown = _plan("star", speed_tolerance=0.01)
    with pytest.raises(SimError, match="known belt speed"):
        validate_conveyor(unknown, trials=5)
    with pytest.raises(SimError, match="trials"):
        validate_conveyor(_plan("star"), trials=0)


# About 1-2 s each here (2000 trials of ~300 scans): not slow by the 20 s rule.
@pytest.mark.parametrize(
    "name", ["triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12"]
)
def test_2000_quantised_conveyor_trials_give_no_violation(name):
    plan = _plan(name, jitter=2e-5)
    v = validate_conveyor(plan, trials=2000, seed=0)
    assert v.violations == 0 and v.trials == 2000
    assert v.max_ratio <= 1.0


def test_demo_script_prints_the_tables_and_fails_cleanly(tmp_path):
    script = Path(__file__).resolve().parents[1] / "scripts" / "conveyor_demo.py"
    cmd = [sys.executable, str(script), "--out", str(tmp_path)]
    r = subprocess.run(
        [*cmd, "--parts", "l-bracket", "--trials", "50", "--draws", "3"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "| l-bracket | 50 | 0 |" in r.stdout and "entry only" in r.stdout
    assert json.loads((tmp_path / "conveyor.json").read_text())["l-bracket"]["validation"]
    bad = subprocess.run([*cmd, "--parts", "nosuch"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_light_grid_plans_validate_with_surface_poses_and_other_norms():
    grid = _plan("l-bracket", array=8, pitch=2.5, min_spacing=1.0, jitter=1e-5, encoder=20.0)
    assert grid.arrays and grid.count >= 4
    v = validate_conveyor(grid, trials=300, seed=0, surface=True)
    assert v.violations == 0 and v.certified and v.max_reading_error <= v.eps_used
    inf = _plan("star", norm="inf")
    assert validate_conveyor(inf, trials=300, seed=1, surface=True).violations == 0
