"""`probe validate --conveyor`: every option is applied or refused by name, none dropped.

The conveyor passes (sim.physics.conveyor) have no beam mode, pose mode or dropout of their own:
those options were parsed and then ignored (found by review: ``--bias 5 --noise none``
gave the same numbers to the last digit and exit 0). Their noise is the scan timing
(``--noise uniform``, or ``adversarial``), and they run through the shared campaign, so
``--workers`` and ``--executor`` apply. The conveyor's parser has only the options it
applies, so argparse refuses the rest ("unrecognized arguments", "invalid choice").
"""

from __future__ import annotations

import json

import pytest

from probe_cli import main

BELT = ["--conveyor", "20", "--speed", "200", "--scan-rate", "1000", "--sigma", "0.3"]


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("probe: error: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--noise", "none"], "argument --noise: invalid choice: 'none'"),
        (["--noise", "gaussian"], "argument --noise: invalid choice: 'gaussian'"),
        (["--dropout", "0.5"], "unrecognized arguments: --dropout 0.5"),
        (["--mode", "binary"], "unrecognized arguments: --mode binary"),
        (["--pose", "settle"], "unrecognized arguments: --pose settle"),
        (["--slivers", "keep"], "unrecognized arguments: --slivers keep"),
        (["--directions", "axis"], "unrecognized arguments: --directions axis"),
        (["--interior", "1"], "unrecognized arguments: --interior 1"),
        (["--max-probes", "3"], "unrecognized arguments: --max-probes 3"),
        (["--dofs", "xy"], "unrecognized arguments: --dofs xy"),
    ],
)
def test_an_option_the_passes_do_not_apply_is_refused_by_name(extra, message, tmp_path, capsys):
    out = tmp_path / "v"
    argv = ["validate", "l-bracket", *BELT, "--trials", "3", "--out", str(out), *extra]
    assert main(argv) == 2
    assert message in _one_line_error(capsys)
    assert not out.exists()  # refused before anything ran or was written


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    path = tmp_path_factory.mktemp("belt") / "tslot.json"
    assert main(["plan", "t-slot", *BELT, "--json", str(path)]) == 0
    return str(path)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--sigma", "1"], "--sigma cannot be combined with --plan"),
        (["--speed", "100"], "--speed cannot be combined with --plan"),
        (["--jitter", "0"], "--jitter cannot be combined with --plan"),
        (["--readings", "all"], "--readings cannot be combined with --plan"),
        (["--conveyor", "30"], "--conveyor 30 is not the plan file's belt (20 deg)"),
        (["--bias", "1", "--pose", "settle"], "unrecognized arguments: --pose"),
        (["star"], "the plan was made for part 't-slot'"),
    ],
)
def test_a_stored_plan_refuses_what_it_would_drop(stored, extra, message, tmp_path, capsys):
    argv = ["validate", "--plan", stored, "--conveyor", "20", "--trials", "3"]
    assert main([*argv, "--out", str(tmp_path / "v"), *extra]) == 2
    assert message in _one_line_error(capsys)


def test_the_stored_plan_validates_at_its_own_belt(stored, tmp_path, capsys):
    argv = ["validate", "t-slot", "--plan", stored, "--conveyor", "380", "--trials", "5"]
    assert main([*argv, "--out", str(tmp_path / "v")]) == 0  # 380 deg is the plan's 20


def test_plain_validate_writes_out_and_says_which_bound_it_held(tmp_path, capsys):
    out = tmp_path / "v"
    argv = ["validate", "l-bracket", *BELT, "--trials", "20", "--seed", "3", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert json.loads((out / "plan.json").read_text())["schema"] == "probe-plan-conveyor/1"
    assert summary["trials"] == 20 and summary["violations"] == 0 and summary["bias"] == 0
    assert summary["eps_used"] == pytest.approx(summary["eps"] + summary["ray_slack"])
    assert summary["eps"] == pytest.approx(0.1) and summary["ray_slack"] > 0
    held = [line for line in text.splitlines() if line.startswith("held to bound")]
    assert len(held) == 1
    assert f"{summary['bound']:.6g} mm" in held[0] and "Bullet's ray slack" in held[0]
    assert "the plan's eps 0.1 mm" in held[0]


def test_a_bias_is_injected_into_the_readings_and_shows_in_the_verdict(tmp_path, capsys):
    # No pose explains readings 5 mm off: every trial inconsistent, counted apart as
    # planar validate counts them; exit 1 only for an error above the bound (issue 23).
    argv = ["validate", "l-bracket", *BELT, "--trials", "20", "--bias", "5"]
    code = main([*argv, "--out", str(tmp_path / "v"), "--json", str(tmp_path / "s.json")])
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["bias"] == 5 and summary["inconsistent"] == 20
    assert summary["outside_noise_model"] == 20 and summary["max_reading_error"] > 4.9
    over = summary["max_error"] > summary["bound"] * (1 + 1e-9)
    assert code == (1 if over else 0) and (summary["violations"] > 0) == over


def test_a_bias_beyond_the_radius_is_refused(tmp_path, capsys):
    argv = ["validate", "l-bracket", *BELT, "--trials", "3", "--bias", "-100"]
    assert main([*argv, "--out", str(tmp_path / "v")]) == 2
    assert "--bias -100 is larger than the part's radius" in _one_line_error(capsys)


def test_an_out_holding_a_probe_campaign_is_refused(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["validate", "l-bracket", "--trials", "3", "--out", str(out)]) == 0
    rows = (out / "trials.csv").read_text()
    capsys.readouterr()
    argv = ["validate", "l-bracket", *BELT, "--trials", "3", "--out", str(out)]
    assert main(argv) == 2
    err = _one_line_error(capsys)
    assert "holds trials with other" in err and "world" in err and "use another --out" in err
    assert (out / "trials.csv").read_text() == rows  # the probe campaign's rows untouched


def test_an_adversarial_bias_is_refused(tmp_path, capsys):
    argv = ["validate", "l-bracket", *BELT, "--trials", "3", "--noise", "adversarial"]
    assert main([*argv, "--bias", "0.1", "--out", str(tmp_path / "v")]) == 2
    assert "--noise adversarial takes no --bias" in _one_line_error(capsys)
    assert not (tmp_path / "v").exists()


@pytest.mark.parametrize(
    "command, extra, flag",
    [
        ("plan", ["--dxf", "belt.dxf"], "--dxf"),
        ("plan", ["--max-probes", "1"], "--max-probes"),
        ("plan", ["--seed", "3"], "--seed"),
        ("plan", ["--interior", "2"], "--interior"),
        ("compare", ["--k", "3,4"], "--k"),
        ("compare", ["--plot", "k.png"], "--plot"),
        ("compare", ["--dofs", "x,y"], "--dofs"),
    ],
)
def test_plan_and_compare_refuse_what_a_layout_does_not_take(
    command, extra, flag, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main([command, "l-bracket", *BELT, *extra]) == 2
    err = _one_line_error(capsys)
    # argparse refuses it, and the note names the kinds of part that take it.
    assert f"unrecognized arguments: {' '.join(extra)} ({flag} is for planar parts" in err
    assert not list(tmp_path.iterdir())  # no drawing, no plot


def test_plan_and_compare_still_take_their_own_options(tmp_path, capsys):
    plot = tmp_path / "belt.png"
    argv = ["plan", "l-bracket", *BELT, "--method", "greedy", "--tolerance", "0.2"]
    assert main([*argv, "--time-limit", "5", "--plot", str(plot)]) == 0
    assert plot.exists()
    assert main(["compare", "l-bracket", *BELT, "--seed", "2", "--tolerance", "0.2"]) == 0
