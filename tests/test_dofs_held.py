"""Plans on fewer degrees of freedom (``--dofs``): what the bound holds the other
coordinates to, and validation of such plans (issue 23 section 3, issue 22 section 3).

An l-bracket planned over x, y sees its rotation: its bound assumes the rotation known
(and says so), and a pair search with the rotation free beats it by 10x, the review's
reproduction. A disc's rotation changes no reading: its bound over x, y holds with the
rotation anywhere in the ball. Both validate, as does a mesh planned over x, y, z.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import Part, plan
from planner.certificate.bound import certified_for_subsets
from planner.errors import PlanError
from planner.kinds import reading_model_of
from planner.planar.strategy import Strategy
from planner.testing.oracles import worst_pair
from probe_cli import main


def _disc(tmp_path: Path) -> Path:
    doc = ezdxf.new(units=4)
    doc.modelspace().add_circle((5, 5), 20)
    path = tmp_path / "disc.dxf"
    doc.saveas(path)
    return path


def _pairs(s, starts=4, **kw) -> float:
    return worst_pair(
        reading_model_of(s),
        s.gradients,
        s.sigma,
        s.eps,
        s.part.radius,
        s.norm,
        np.random.default_rng(5),
        starts=starts,
        dofs=s.dofs,
        **kw,
    )


def test_an_observable_rotation_not_planned_is_said_known_and_no_known_pair_beats_it():
    s = plan(Part.builtin("l-bracket"), dofs="xy")
    assert s.held == (2,) and s.held_as == "known"
    assert s.to_dict()["held"] == {"coordinates": ["theta"], "as": "known"}
    note = s.certificate.note
    assert "theta assumed known" in note and "were it free over the ball, no bound closes" in note
    # The review's reproduction: the rotation free in the ball, readings agreeing within
    # 2 eps, the x-y distance 10x the bound; the plan now claims no bound for that case.
    assert _pairs(s) > 5 * s.gamma_certified
    # With the rotation known (nominal in both poses), as the plan says, nothing beats it.
    known = _pairs(s, nominal=(2,))
    assert 0.9 * s.gamma <= known <= s.gamma_certified


def test_an_unobservable_rotation_is_covered_anywhere_in_the_ball(tmp_path):
    s = plan(Part.from_file(_disc(tmp_path)), dofs="xy")
    assert s.held_as == "unobservable" and s.certified
    assert s.to_dict()["held"] == {"coordinates": ["theta"], "as": "unobservable"}
    assert "theta not observed" in s.certificate.note
    # The rotation free in both poses: the x-y distance stays within the bound.
    free = _pairs(s)
    assert 0.9 * s.gamma <= free <= s.gamma_certified
    # Its slack is rounding only, and a subset of the probes read keeps it.
    assert np.abs(s.certificate.held_slack).max() < 1e-12 * s.eps
    used = np.ones((2, s.count), bool)
    used[1, 0] = False
    bounds = certified_for_subsets(s, used)
    assert bounds[0] == s.gamma_certified and bounds[1] >= s.gamma_certified


def test_a_held_coordinate_unseen_to_first_order_is_paid_for_by_its_drift():
    # t-slot over y, theta: both probes travel along y, so x moves no reading to first
    # order, but the rotation turns their edges and x then does: the slack (0.7 eps
    # here) pays for x anywhere in the ball, and a pair search with x free stays within.
    s = plan(Part.builtin("t-slot"), dofs="y,theta")
    assert s.held == (0,) and s.held_as == "unobservable"
    assert np.abs(s.gradients[:, 0]).max() == 0.0 and s.certificate.held_slack.min() > 0.1 * s.eps
    free = _pairs(s)
    assert free <= s.gamma_certified <= 2 * free  # the slack costs, but not without end


def test_held_is_rederived_on_load_and_a_forged_one_refused(tmp_path):
    s = plan(Part.builtin("l-bracket"), dofs="xy")
    d = s.to_dict()
    old = {k: v for k, v in d.items() if k != "held"}  # a file from before the key
    assert Strategy.from_json(old).held_as == "known"
    d["held"]["as"] = "unobservable"
    with pytest.raises(PlanError, match="held .* is not what its probes give"):
        Strategy.from_json(d)


def test_plans_of_every_coordinate_keep_their_keys_and_notes():
    for name in ("triangle", "l-bracket", "star"):
        s = plan(Part.builtin(name))
        d = s.to_dict()
        assert "held" not in d and s.held == () and s.held_as is None
        assert "known" not in s.certificate.note and "observed" not in s.certificate.note


def _rows(out: Path) -> list[dict]:
    with open(out / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


def _validate(argv, out: Path, capsys) -> tuple[int, dict, str]:
    dest = out.with_suffix(".json")
    code = main([*argv, "--out", str(out), "--json", str(dest)])
    text = capsys.readouterr().out
    return code, json.loads(dest.read_text()), text


def test_a_disc_plan_over_xy_validates_naming_the_unobserved_rotation(tmp_path, capsys):
    part = _disc(tmp_path)
    plan_file = tmp_path / "plan.json"
    assert main(["plan", str(part), "--dofs", "xy", "--json", str(plan_file)]) == 0
    assert "theta: not observable" in capsys.readouterr().out
    out = tmp_path / "v"
    argv = ["validate", str(part), "--plan", str(plan_file), "--trials", "60"]
    code, summary, text = _validate(argv, out, capsys)
    assert code == 0 and summary["violations"] == 0 and summary["inconsistent"] == 0
    assert summary["dofs"] == ["x", "y"]
    assert summary["held"] == {"coordinates": ["theta"], "as": "unobservable"}
    assert "theta not observed" in summary["held_note"] and "theta not observed" in text
    rows = _rows(out)
    # The rotation moved freely in the trials; the estimator held it at nominal, and
    # the error is over x and y alone.
    assert np.ptp([float(r["theta_true"]) for r in rows]) > 0
    assert all(float(r["theta_est"]) == 0.0 for r in rows)
    r = rows[0]
    dx = float(r["x_est"]) - float(r["x_true"])
    dy = float(r["y_est"]) - float(r["y_true"])
    assert float(r["error"]) == pytest.approx(math.hypot(dx, dy), rel=1e-12)
    assert summary["max_certified_ratio"] <= 1.0


def test_an_l_bracket_plan_over_xy_validates_with_the_rotation_known(tmp_path, capsys):
    out = tmp_path / "v"
    argv = ["validate", "l-bracket", "--dofs", "xy", "--trials", "60"]
    code, summary, _ = _validate(argv, out, capsys)
    assert code == 0 and summary["violations"] == 0 and summary["inconsistent"] == 0
    assert summary["held"]["as"] == "known" and "assumed known" in summary["held_note"]
    # Two probes bound x, y: trials are checked (not "unbounded" for reading 2 < 3).
    assert summary["unbounded"] == 0 and summary["probes"] == 2
    assert all(float(r["theta_true"]) == 0.0 for r in _rows(out))
    # A settled pose would move the rotation the bound assumes known.
    code = main(["validate", "l-bracket", "--dofs", "xy", "--pose", "settle", "--trials", "3",
                 "--out", str(tmp_path / "w")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "assumes theta known" in err and err.count("\n") == 1


def test_a_mesh_plan_over_xyz_validates(tmp_path, capsys):
    out = tmp_path / "v"
    argv = ["validate", "mesh:block-pocket", "--dofs", "x,y,z", "--trials", "40"]
    code, summary, _ = _validate(argv, out, capsys)
    assert code == 0 and summary["violations"] == 0 and summary["inconsistent"] == 0
    assert summary["dofs"] == ["x", "y", "z"]
    assert summary["held"] == {"coordinates": ["rx", "ry", "rz"], "as": "known"}
    rows = _rows(out)
    assert all(float(r[f"{c}_true"]) == 0.0 for r in rows for c in ("rx", "ry", "rz"))


@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    n=st.integers(6, 60),
    seed=st.integers(0, 10_000),
    dofs=st.sampled_from(["xy", "x,theta", "y,theta"]),
    norm=st.sampled_from(["1", "2", "inf"]),
)
def test_property_no_pair_beats_what_a_dofs_plan_claims(n, seed, dofs, norm):
    try:
        s = plan(Part.resolve(f"random:{n}:{seed}"), norm=norm, dofs=dofs, method="bg")
    except (PlanError, ValueError):
        return  # no valid probes, or the kept coordinates unobservable: nothing claimed
    if not s.certified:
        return
    # Known: the held coordinate nominal in both poses; unobservable: free in the ball.
    nominal = s.held if s.held_as == "known" else ()
    worst = _pairs(s, starts=6, nominal=nominal)
    assert worst <= s.gamma_certified, (s.held_as, worst, s.gamma_certified)
