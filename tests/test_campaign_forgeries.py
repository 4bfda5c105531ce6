"""Campaign files that cannot be forged into a pass (issue 23, section 5).

A campaign with violations (a reading bias of 4 eps: exit 1) is edited the ways review
found turned exit 1 into exit 0: error, ratio and flag changed together while the pose
columns still give the old error; the violating rows deleted and the rest renumbered;
a forged row. Each is refused on resume, in one line naming the row, exit 2. The
consistent states a kill leaves (rows beyond campaign.json's record) still resume.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from probe_cli.main import main
from sim.campaigns.campaign import run_campaign
from sim.campaigns.integrity import CAMPAIGN_SCHEMA, LEDGER_KEYS, RowDigest
from sim.campaigns.records import read_block
from sim.campaigns.trial import CSV_FIELDS
from sim.errors import SimError
from sim.physics.beams import NoiseModel

TRIALS = 24
SEED = 4


def _noise(s) -> NoiseModel:
    return NoiseModel(s.eps, bias=4 * s.eps)


@pytest.fixture(scope="module")
def biased(rectangle, tmp_path_factory):
    out = tmp_path_factory.mktemp("biased")
    summary = run_campaign(
        rectangle, TRIALS, out, seed=SEED, noise=_noise(rectangle), progress=False, chunk=5
    )
    assert 0 < summary["violations"] < TRIALS  # some pass, some do not: exit 1
    return out, summary


def _copy(biased, tmp_path):
    out = tmp_path / "edited"
    shutil.copytree(biased[0], out)
    return out


def _rows(out) -> tuple[bytes, list[bytes]]:
    header, *rows = (out / "trials.csv").read_bytes().split(b"\r\n")
    assert rows[-1] == b""
    return header, rows[:-1]


def _write(out, header: bytes, rows: list[bytes]) -> None:
    (out / "trials.csv").write_bytes(b"\r\n".join([header, *rows, b""]))


def _set(row: bytes, **values) -> bytes:
    cells = row.split(b",")
    for k, v in values.items():
        cells[CSV_FIELDS.index(k)] = repr(v).encode() if not isinstance(v, bytes) else v
    return b",".join(cells)


def _resume(rectangle, out):
    return run_campaign(
        rectangle, TRIALS, out, seed=SEED, noise=_noise(rectangle), progress=False, chunk=5
    )


def _violating(out) -> list[int]:
    return np.flatnonzero(read_block(out / "trials.csv")["violation"]).tolist()


def _forge_digest(out, rows: list[bytes]) -> None:
    """campaign.json rewritten to match edited rows, as a careful forger would."""
    record = json.loads((out / "campaign.json").read_text())
    d = RowDigest()
    d.update(b"".join(r + b"\r\n" for r in rows))
    record.update(d.ledger())
    (out / "campaign.json").write_text(json.dumps(record))


def test_error_ratio_and_flag_changed_together_are_refused(rectangle, biased, tmp_path):
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    i = _violating(out)[0]
    block = read_block(out / "trials.csv")
    g = float(block["gamma"][i])
    rows[i] = _set(rows[i], error=0.001, ratio=0.001 / g, violation=b"False")
    _write(out, header, rows)
    _forge_digest(out, rows)  # even with the digest recomputed
    with pytest.raises(SimError, match=f"line {i + 2} \\(trial {i}\\): error is not what its pose"):
        _resume(rectangle, out)


def test_violating_rows_deleted_and_the_rest_renumbered_are_refused(rectangle, biased, tmp_path):
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    bad = set(_violating(out))
    kept = [r for k, r in enumerate(rows) if k not in bad]
    renumbered = [_set(r, trial=k) for k, r in enumerate(kept)]
    first = next(k for k, r in enumerate(kept) if int(r.split(b",")[0]) != k)
    _write(out, header, renumbered)
    with pytest.raises(SimError, match=f"\\(trial {first}\\): true pose is not the one its seed"):
        _resume(rectangle, out)
    # Without renumbering, the first row after the gap is out of its place.
    _write(out, header, kept)
    orig = int(kept[first].split(b",")[0])
    with pytest.raises(SimError, match=f"\\(trial {orig}\\): is not in its place"):
        _resume(rectangle, out)


def test_deleted_last_rows_are_refused(rectangle, biased, tmp_path):
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    _write(out, header, rows[:-3])
    with pytest.raises(
        SimError,
        match=f"holds {TRIALS - 3} rows where campaign.json records {TRIALS}: rows were deleted",
    ):
        _resume(rectangle, out)


def test_two_rows_swapped_are_refused(rectangle, biased, tmp_path):
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    rows[3], rows[4] = rows[4], rows[3]
    _write(out, header, rows)
    with pytest.raises(SimError, match="line 5 \\(trial 4\\): is not in its place"):
        _resume(rectangle, out)


def test_a_fully_forged_row_is_refused(rectangle, biased, tmp_path):
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    i = _violating(out)[0]
    g = read_block(out / "trials.csv")["gamma"][i]
    forged = _set(
        rows[i], x_true=0.01, y_true=0.0, theta_true=0.0, x_est=0.01, y_est=0.0,
        theta_est=0.0, error=0.0, ratio=0.0 / float(g), violation=b"False",
        consistent=b"True", outside_noise=b"False",
    )  # fmt: skip
    rows[i] = forged
    _write(out, header, rows)
    _forge_digest(out, rows)
    with pytest.raises(SimError, match=f"\\(trial {i}\\): true pose is not the one its seed"):
        _resume(rectangle, out)


def test_a_forged_estimate_beside_the_true_pose_is_caught_by_the_digest(
    rectangle, biased, tmp_path
):
    # The true pose kept (its seed's), the estimate set to it, error 0: every column
    # re-derives, and only the digest tells (a forger who also rewrites campaign.json's
    # digest is not caught: only running the trial again tells an estimate).
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    i = _violating(out)[0]
    block = read_block(out / "trials.csv")
    true = {c: float(block[f"{c}_true"][i]) for c in ("x", "y", "theta")}
    rows[i] = _set(
        rows[i], **{f"{c}_est": v for c, v in true.items()}, error=0.0, ratio=0.0,
        violation=b"False",
    )  # fmt: skip
    _write(out, header, rows)
    lo = i // 5 * 5
    with pytest.raises(
        SimError,
        match=f"rows {lo + 1}-{lo + 5} \\(trials {lo}-{lo + 4}\\) do "
        "not hash to campaign.json's digest",
    ):
        _resume(rectangle, out)


def test_the_refusal_is_one_line_and_exit_2(rectangle, biased, tmp_path, capsys):
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    i = _violating(out)[0]
    rows[i] = _set(rows[i], error=0.0, ratio=0.0, violation=b"False")
    _write(out, header, rows)
    argv = ["validate", "--plan", str(out / "plan.json"), "--trials", str(TRIALS),
            "--seed", str(SEED), "--bias", str(4 * rectangle.eps), "--out", str(out)]  # fmt: skip
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"trial {i}" in err and "Traceback" not in err
    # The untouched campaign resumes to its verdict: exit 1.
    honest = tmp_path / "honest"
    shutil.copytree(biased[0], honest)
    assert main([*argv[:-1], str(honest)]) == 1


def test_rows_the_record_does_not_cover_are_run_again(rectangle, biased, tmp_path):
    # A kill after rows were appended but before campaign.json recorded them: the
    # record is at an earlier checkpoint; those rows are cut and run again.
    out = _copy(biased, tmp_path)
    record = json.loads((out / "campaign.json").read_text())
    assert record["schema"] == CAMPAIGN_SCHEMA and record["rows"] == TRIALS
    rows, digest = record["checkpoints"][1]
    record.update(rows=rows, digest=digest, checkpoints=record["checkpoints"][:2])
    (out / "campaign.json").write_text(json.dumps(record))
    again = _resume(rectangle, out)
    full = biased[0]
    assert (out / "trials.csv").read_bytes() == (full / "trials.csv").read_bytes()
    assert json.loads((out / "campaign.json").read_text()) == json.loads(
        (full / "campaign.json").read_text()
    )
    assert again["violations"] == biased[1]["violations"]


def test_a_version_1_campaign_resumes_with_its_rows_rederived(rectangle, biased, tmp_path):
    out = _copy(biased, tmp_path)
    record = json.loads((out / "campaign.json").read_text())
    old = {k: v for k, v in record.items() if k not in LEDGER_KEYS}
    (out / "campaign.json").write_text(json.dumps(old))
    header, rows = _rows(out)
    _write(out, header, rows[:10])  # an old campaign interrupted after 10 rows
    again = _resume(rectangle, out)
    assert again["unverified_rows"] == 10 and again["violations"] == biased[1]["violations"]
    assert (out / "trials.csv").read_bytes() == (biased[0] / "trials.csv").read_bytes()
    # Its rows are still held to what they re-derive to.
    (out / "campaign.json").write_text(json.dumps(old))
    header, rows = _rows(out)
    i = _violating(out)[0]
    rows[i] = _set(rows[i], error=0.0, ratio=0.0, violation=b"False")
    _write(out, header, rows)
    with pytest.raises(SimError, match=f"\\(trial {i}\\): error is not what its pose"):
        _resume(rectangle, out)


def test_a_raised_bound_is_refused(rectangle, biased, tmp_path):
    # The error and poses kept, the row's own bound raised above its error: its flags
    # then agree with its numbers, but a trial that read every probe has the plan's bound.
    out = _copy(biased, tmp_path)
    header, rows = _rows(out)
    i = _violating(out)[0]
    rows[i] = _set(rows[i], gamma_certified=100.0, violation=b"False")
    _write(out, header, rows)
    _forge_digest(out, rows)
    with pytest.raises(SimError, match=f"\\(trial {i}\\): gamma_certified is not the plan's bound"):
        _resume(rectangle, out)
