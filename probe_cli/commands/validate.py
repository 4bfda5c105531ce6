"""``probe validate``: plan (or load a plan), then prove it in pybullet Monte Carlo trials.

Spatial plans (a mesh file or ``mesh:NAME``, or ``--plan`` of a ``"dim": 3`` file) run
the same campaign in 6-DOF (:mod:`sim.physics.mesh_scene`); the part may be left out with
``--plan``, since the plan holds it. Conveyor layouts (``--conveyor DEG``) run it too,
on their scans (:func:`probe_cli.conveyor.run_validate`). Each kind of part has its
parser (:func:`build`): a conveyor's takes its belt and timing, and of the trial
options only those its scans apply (no ``--dropout``, ``--pose`` or ``--mode``; noise
``uniform`` or ``adversarial``).

Exit codes: 0 every trial within the certified bound (trials that read too few probes
to bound the pose are counted apart, as ``unbounded``); 1 a trial broke it; 2 bad input;
3 the plan has no finite certificate (the run still happens and reports errors
against Gamma); 4 no trial was checked: every one was unbounded.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import probe_cli.conveyor as conveyor
import probe_cli.options as options
import probe_cli.spatial as spatial
from planner.kinds import CONVEYOR, KINDS, SPATIAL, Kind
from probe_cli.campaign import exit_code, summary_table, validate
from probe_cli.commands.plan import add_plan_options, plan_from_args, stored_plan
from probe_cli.errors import CliError
from probe_cli.output import note_lines, plan_notes, report_stream, write_text
from probe_cli.parsing import new_parser
from sim.defaults import EXECUTORS, POSE_MODES
from sim.physics.beams import MODES, NOISE_KINDS
from sim.physics.conveyor import NOISE_KINDS as SCAN_NOISE_KINDS

__all__ = [
    "NAME",
    "HELP",
    "DESCRIPTION",
    "KINDS",
    "build",
    "add_trial_options",
    "run",
    "validate",
    "summary_table",
    "exit_code",
]

NAME = "validate"
HELP = "plan, then run Monte Carlo trials in pybullet"
DESCRIPTION = "Plan (or take --plan), then run Monte Carlo trials in pybullet."


def build(kind: Kind) -> argparse.ArgumentParser:
    """The ``validate`` parser of one kind of part.

    Examples
    --------
    >>> from planner.kinds import PLANAR
    >>> args = build(PLANAR).parse_args(["triangle", "--trials", "50", "--workers", "2"])
    >>> args.part, args.trials, args.workers, args.executor, args.out, args.sigma
    ('triangle', 50, 2, 'local', 'runs/validate', Length(0.5, 'mm'))
    >>> build(CONVEYOR).parse_args(["star", "--conveyor", "20", "--noise", "none"])
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: argument --noise: invalid choice: 'none' (choose from \
'uniform', 'adversarial')
    """
    p = new_parser(NAME, kind, DESCRIPTION)
    # Without --plan these plan the part; with it they must not be given (the plan has them).
    if kind is CONVEYOR:
        conveyor.add_layout_options(p, stored=True)
    else:
        add_plan_options(p, kind, stored=True)
    options.add_plan_file(p, "validate this plan file instead of planning")
    add_trial_options(p, kind)
    p.add_argument("--workers", type=options.positive_int, default=1)
    p.add_argument("--executor", default="local", choices=list(EXECUTORS))
    p.add_argument(
        "--dask-address",
        help="Dask scheduler address (default: a LocalCluster, run with "
        "sim.campaigns.executors.DASK_CONFIG, the settings to give your own workers too)",
    )
    p.add_argument("--out", default="runs/validate", help="output directory")
    p.add_argument("--json", metavar="PATH|-", help="also write summary.json here (- for stdout)")
    return p


def add_trial_options(p: argparse.ArgumentParser, kind: Kind) -> None:
    """Trials, noise, pose and beam mode: how the simulation reads the plan.

    A conveyor's scans are all read, its poses uniform and its beams sampled by scans:
    its parser has no ``--dropout``, ``--pose`` or ``--mode``, and its noise is the scan
    timing (:data:`sim.physics.conveyor.NOISE_KINDS`). Its ``--seed`` is the trials' own (the
    layout planner takes none).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_trial_options(p, SPATIAL)
    >>> ns = p.parse_args(["--trials", "9"])
    >>> ns.trials, ns.noise, ns.pose, ns.mode
    (9, 'uniform', 'uniform', 'swept')
    """
    p.add_argument(
        "--trials", type=options.trial_count, default=2000, help=f"at most {options.MAX_TRIALS:,}"
    )
    scans = kind is CONVEYOR
    p.add_argument(
        "--noise",
        default="uniform",
        choices=list(SCAN_NOISE_KINDS if scans else NOISE_KINDS),
        help="reading errors"
        + (": the scan timing (adversarial: the worst timing the bound allows)" if scans else ""),
    )
    p.add_argument("--bias", type=options.finite_float, default=0.0, help="constant reading offset")
    if scans:
        p.add_argument("--seed", type=options.nonnegative_int, default=0, help="trials' seed")
        return
    p.add_argument(
        "--dropout", type=options.probability, default=0.0, help="probability of a lost reading"
    )
    p.add_argument(
        "--pose",
        default=POSE_MODES[0],
        choices=list(POSE_MODES),
        help="true poses uniform in the sigma-ball, or dropped by a feeder and settled",
    )
    p.add_argument("--mode", default=MODES[0], choices=list(MODES))


def _strategy(args: argparse.Namespace):
    s = stored_plan(args)
    if s is not None:
        return s
    return (spatial.plan_from_args if args.kind is SPATIAL else plan_from_args)(args)


#: Most worker processes one machine is asked for, per core.
WORKERS_PER_CORE = 4


def _check_run_options(args: argparse.Namespace) -> None:
    cores = os.cpu_count() or 1
    if args.workers > WORKERS_PER_CORE * cores:
        raise CliError(
            f"--workers {args.workers} is more than {WORKERS_PER_CORE} per core "
            f"on this machine ({cores} cores)"
        )
    if args.dask_address and args.executor != "dask":
        raise CliError("--dask-address needs --executor dask")


def _check_bias(args: argparse.Namespace, s) -> None:
    # A bias beyond the part's radius moves readings off the part altogether.
    if abs(args.bias) > s.part.radius:
        raise CliError(
            f"--bias {args.bias:g} is larger than the part's radius "
            f"({s.part.radius:.4g} {s.part.units})"
        )


def run(args: argparse.Namespace) -> int:
    """``probe validate``: plan or load, run, print the summary, write JSON.

    Returns
    -------
    int
        The exit code (:func:`exit_code`).

    Raises
    ------
    CliError
        Bad options (the command line prints them in one line and exits 2).

    Examples
    --------
    Options are checked before anything is planned or run (a whole run is the example
    of :func:`probe_cli.campaign.validate`):

    >>> import pathlib, tempfile
    >>> from planner import Part, plan
    >>> from probe_cli.main import parse_args
    >>> run(parse_args(["validate", "triangle", "--dask-address", "tcp://h:8786"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --dask-address needs --executor dask
    >>> path = pathlib.Path(tempfile.mkdtemp(), "tri.json")
    >>> plan(Part.builtin("triangle"), method="greedy").save(path)
    >>> run(parse_args(["validate", "--plan", str(path), "--sigma", "0.3"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --sigma cannot be combined with --plan: the plan file sets it
    """
    _check_run_options(args)
    if args.kind is CONVEYOR:
        return conveyor.run_validate(args)
    s = _strategy(args)
    _check_bias(args, s)
    out = Path(args.out)
    summary = validate(
        s,
        out,
        args.trials,
        args.seed,
        args.noise,
        args.bias,
        args.dropout,
        args.pose,
        args.mode,
        args.workers,
        args.executor,
        args.dask_address,
    )
    dest = report_stream(args.json)
    print(summary_table(summary, s.part.units), file=dest)
    print(f"wrote {out}/plan.json, trials.csv, summary.json and plots", file=dest)
    # What reading the part ignored or assumed (as plan's report says it).
    for line in note_lines(plan_notes(s)):
        print(line, file=dest)
    write_text(json.dumps(summary, indent=1, allow_nan=False), args.json)
    return exit_code(summary)
