"""Conveyor options without --conveyor, and conveyor numbers at the extremes (review F10, F11).

Each case is refused in one line naming the option, with exit code 2 and no numpy warning:
before, the options were dropped without --conveyor (an ordinary probe plan, exit 0), and
the extremes ran for minutes, leaked overflow warnings or blamed an option not given.
Without --conveyor the conveyor options are not in the parser: argparse refuses them,
and the note says they need --conveyor.
"""

from __future__ import annotations

import warnings

import pytest

from planner import Part
from planner.conveyor.layout import layout_candidates
from planner.conveyor.plan import plan_conveyor
from planner.errors import PlanError
from probe_cli.main import main

BELT = ["--conveyor", "20", "--speed", "200", "--scan-rate", "1000", "--sigma", "0.3"]


def _refused(capsys, recwarn, argv, *names):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for name in names:
        assert name in err[0], err[0]
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
    return err[0]


@pytest.mark.parametrize("command", ["plan", "validate", "compare"])
@pytest.mark.parametrize(
    "option",
    [
        ["--speed", "200"],
        ["--scan-rate", "5"],
        ["--zone", "0:1"],
        ["--readings", "entry"],
        ["--speed-tolerance", "0.5"],
        ["--array", "8"],
        ["--jitter", "0"],  # the default value, given: still a conveyor option
    ],
)
def test_conveyor_option_needs_conveyor(capsys, recwarn, command, option):
    line = _refused(capsys, recwarn, [command, "l-bracket", *option], option[0])
    assert f"unrecognized arguments: {' '.join(option)} " in line
    assert line.endswith(f"({option[0]} is for conveyor layouts, with --conveyor DEG)")


def test_first_conveyor_option_is_named(capsys, recwarn):
    argv = ["plan", "l-bracket", "--speed", "200", "--scan-rate", "5", "--zone", "0:1"]
    assert _refused(capsys, recwarn, argv, "(--speed is for conveyor layouts, with --conveyor")


def test_conveyor_given_after_its_options_is_accepted(capsys):
    argv = ["plan", "rectangle", "--speed", "200", "--scan-rate", "1000", "--sigma", "0.3"]
    assert main([*argv, "--conveyor", "20"]) == 0
    assert "belt  20 deg" in capsys.readouterr().out


def test_array_far_wider_than_the_part_is_refused(capsys, recwarn):
    argv = ["plan", "l-bracket", *BELT, "--array", "100000", "--pitch", "1"]
    line = _refused(capsys, recwarn, argv, "--array 100000", "--pitch 1 spans", "twice the part")
    assert "use 86 or fewer" in line  # 43 beams of pitch 1 cross the l-bracket at once


def test_array_pitch_finer_than_the_lattice_is_refused(capsys, recwarn):
    argv = ["plan", "l-bracket", *BELT, "--array", "4", "--pitch", "0.001"]
    _refused(capsys, recwarn, argv, "--pitch 0.001", "finer")


@pytest.mark.parametrize(
    "extra, names",
    [
        (["--speed", "1e308"], ["--speed 1e+308", "more than the part's radius"]),
        (["--scan-rate", "1e308"], ["--scan-rate 1e+308", "below what readings resolve"]),
        (["--encoder", "1e-300"], ["--encoder 1e-300", "more than the part's radius"]),
        # eps given: the timing still sets the scan step, longer than the part
        (["--speed", "1e5", "--eps", "0.1"], ["--speed 100000", "scan step"]),
    ],
)
def test_timing_out_of_range_is_named(capsys, recwarn, extra, names):
    line = _refused(capsys, recwarn, ["plan", "l-bracket", *BELT, *extra], *names)
    assert "belt direction" not in line and "must be a positive number" not in line


@pytest.mark.parametrize("angle", ["1e308", "-1e17", "1000001"])
def test_huge_belt_angle_is_refused(capsys, recwarn, angle):
    argv = ["plan", "l-bracket", *BELT[2:], f"--conveyor={angle}"]
    _refused(capsys, recwarn, argv, "--conveyor", "angle")


def test_planner_names_the_timing_without_warnings():
    part = Part.builtin("l-bracket")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(PlanError, match=r"^speed 1e\+308 and scan_rate 1000 set eps"):
            plan_conveyor(part, 20.0, 0.3, speed=1e308, scan_rate=1000.0)
        with pytest.raises(PlanError, match="belt direction must be a finite angle within"):
            plan_conveyor(part, 1e308, 0.3, speed=200.0, scan_rate=1000.0)
        with pytest.raises(PlanError, match="eps=1e\\+308 mm is not below the part radius"):
            plan_conveyor(part, 20.0, 0.3, eps=1e308)


def test_wide_zone_is_cut_to_the_part():
    # Offsets that miss the part are not candidates, so a zone far wider than the part
    # gives the candidates of the part's own width (its lattice walked only there).
    part = Part.builtin("rectangle")
    near = layout_candidates(part, 30.0, 0.3, zones=[(-100.0, 100.0)], resolution=1.0)
    far = layout_candidates(part, 30.0, 0.3, zones=[(-1e11, 1e11)], resolution=1.0)
    assert [o.tolist() for o in far.offsets] == [o.tolist() for o in near.offsets]


@pytest.mark.parametrize(
    "where, key, value, match",
    [
        (None, "eps", 1e308, "eps=1e\\+308 mm is not below the part radius"),
        (None, "eps", 1e-320, "below what readings resolve"),
        (None, "sigma", 1e-300, "below what poses resolve"),
        (
            "conveyor",
            "speed",
            1e308,
            r"speed 1e\+308 and scan_rate 1000 set a scan step of 1e\+305",
        ),
        ("conveyor", "direction_deg", 1e308, "belt direction must be a finite angle within"),
    ],
)
def test_stored_plan_out_of_range_is_refused_without_warnings(where, key, value, match):
    # A hand-edited plan file: eps 1e308 or 1e-320 leaked numpy's divide warnings, a
    # speed of 1e308 and a sigma of 1e-300 were accepted.
    import json

    from planner.conveyor.io import conveyor_plan_from_json, conveyor_plan_to_json

    plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    data = json.loads(conveyor_plan_to_json(plan))
    (data if where is None else data[where])[key] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(PlanError, match=match):
            conveyor_plan_from_json(data)


def test_grid_pitch_wider_than_the_part_is_refused(capsys, recwarn):
    # One beam at a time crosses the part; the grid's 1e300 span was walked step by step.
    argv = ["plan", "l-bracket", *BELT, "--array", "2", "--pitch", "1e300"]
    _refused(capsys, recwarn, argv, "--pitch 1e+300", "wider than the part", "single beams")


@pytest.mark.parametrize("cost", ["1e308", "1e-308"])
def test_beam_cost_out_of_range_is_refused(capsys, recwarn, cost):
    argv = ["plan", "l-bracket", *BELT, "--beam-cost", cost]
    _refused(capsys, recwarn, argv, "beam_cost must lie between")


def test_zone_off_the_part_says_so(capsys, recwarn):
    # It blamed the vertices ("every candidate offset passes too near a vertex").
    argv = ["plan", "l-bracket", *BELT, "--zone=100:200"]
    _refused(capsys, recwarn, argv, "none reaches the part", "-13.6808 to 28.1908")
