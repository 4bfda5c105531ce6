"""Review findings on campaign verdicts: damaged rows on resume, unchecked trials."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from probe_cli.commands.validate import exit_code, summary_table
from probe_cli.main import main
from sim.campaigns.campaign import run_campaign
from sim.campaigns.integrity import simulate_kill
from sim.campaigns.trial import CSV_FIELDS
from sim.errors import SimError
from sim.physics.beams import NoiseModel

TRIALS = 30


@pytest.fixture(scope="module")
def full_run(rectangle, tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    return out, run_campaign(rectangle, TRIALS, out, seed=3, progress=False, chunk=7)


def _edit(full, tmp_path, row: int, column: str, value: str, keep: int):
    """A copy of the campaign whose row ``row`` has ``column`` set, cut after ``keep`` rows."""
    out = tmp_path / "edited"
    shutil.copytree(full, out)
    lines = (out / "trials.csv").read_bytes().split(b"\r\n")
    fields = lines[1 + row].split(b",")
    fields[CSV_FIELDS.index(column)] = value.encode()
    lines[1 + row] = b",".join(fields)
    text = b"\r\n".join(lines[: 1 + keep]) + b"\r\n"
    (out / "trials.csv").write_bytes(text)
    simulate_kill(out, len(text))  # campaign.json as a run killed there leaves it
    return out


@pytest.mark.parametrize(
    "column, value, word",
    [
        ("error", "9.99", "error is not what its pose columns give"),
        ("violation", "True", "violation flag disagrees with error/gamma_certified"),
        ("ratio", "0.001", "ratio disagrees with error/gamma"),
    ],
)
def test_a_resumed_row_whose_flags_disagree_with_its_numbers_is_refused(
    rectangle, full_run, tmp_path, column, value, word
):
    # Review F-C1: the stored flags were counted as they stood, so an error of 9.99
    # beside violation=False gave exit 0 and violations 0 with max_certified_ratio 177.
    full, _ = full_run
    out = _edit(full, tmp_path, 12, column, value, keep=20)
    with pytest.raises(SimError, match=f"line 14 \\(trial 12\\): {word}: .*edited or damaged"):
        run_campaign(rectangle, TRIALS, out, seed=3, progress=False)


def test_the_refusal_is_one_line_and_exit_2(full_run, tmp_path, capsys):
    full, _ = full_run
    out = _edit(full, tmp_path, 5, "error", "9.99", keep=10)
    code = main(["validate", "--plan", str(full / "plan.json"), "--trials", str(TRIALS),
                 "--seed", "3", "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "trial 5" in err and "Traceback" not in err


def test_an_undamaged_file_resumes_to_the_uninterrupted_one(rectangle, full_run, tmp_path):
    full, summary = full_run
    out = _edit(full, tmp_path, 3, "trial", "3", keep=11)  # the same value: no edit
    again = run_campaign(rectangle, TRIALS, out, seed=3, progress=False, chunk=7)
    assert (out / "trials.csv").read_bytes() == (full / "trials.csv").read_bytes()
    assert {k: v for k, v in again.items() if k != "trials_per_s"} == {
        k: v for k, v in summary.items() if k != "trials_per_s"
    }


@pytest.fixture(scope="module")
def dropped(rectangle, tmp_path_factory):
    """Trials that lose almost every reading: none reads enough probes to be bounded."""
    out = tmp_path_factory.mktemp("dropped")
    noise = NoiseModel(rectangle.eps, dropout=0.97)
    return out, run_campaign(rectangle, 40, out, seed=1, noise=noise, progress=False)


def test_trials_with_too_few_readings_are_unbounded_not_inconsistent(dropped):
    # Review F-C2: every such trial was also counted inconsistent, though readings too
    # few to fix a pose are not readings that no pose explains.
    out, summary = dropped
    assert summary["unbounded"] == summary["trials"] == 40
    assert summary["inconsistent"] == 0 and summary["violations"] == 0
    stored = json.loads((out / "summary.json").read_text())
    assert stored["inconsistent"] == 0


def test_a_campaign_that_checked_no_trial_is_no_pass_and_says_why(dropped):
    _, summary = dropped
    assert summary["max_ratio"] is None and summary["max_certified_ratio"] is None
    assert "all 40 trials unbounded" in summary["ratio_note"]
    assert exit_code(summary) == 4
    table = summary_table(summary)
    assert "unbounded  40" in table and "ratio_note" in table


def test_a_checked_campaign_has_no_ratio_note_and_shows_unbounded(full_run):
    _, summary = full_run
    assert summary["ratio_note"] is None and summary["unbounded"] == 0
    assert exit_code(summary) == 0
    table = summary_table(summary)
    assert "unbounded  0" in table and "ratio_note" not in table


def test_some_unbounded_trials_leave_the_verdict_to_the_others(rectangle, tmp_path):
    noise = NoiseModel(rectangle.eps, dropout=0.5)
    summary = run_campaign(rectangle, 40, tmp_path, seed=2, noise=noise, progress=False)
    assert 0 < summary["unbounded"] < 40
    assert summary["violations"] == 0 and exit_code(summary) == 0
    assert summary["inconsistent"] <= 40 - summary["unbounded"]
    assert np.isfinite(summary["max_ratio"]) and summary["ratio_note"] is None
