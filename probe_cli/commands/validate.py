"""``probe validate``: plan (or load a plan), then prove it in pybullet Monte Carlo trials.

Spatial plans (a mesh file or ``mesh:NAME``, or ``--plan`` of a ``"dim": 3`` file) run
the same campaign in 6-DOF (:mod:`sim.mesh_scene`); the part may be left out with
``--plan``, since the plan holds it. Conveyor layouts (``--conveyor DEG``) run it too,
on their scans (:func:`probe_cli.conveyor.run_validate`).

Exit codes: 0 every trial within the certified bound (trials that read too few probes
to bound the pose are counted apart, as ``unbounded``); 1 a trial broke it; 2 bad input;
3 the plan has no finite certificate (the run still happens and reports errors
against Gamma); 4 no trial was checked: every one was unbounded.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from planner.planar.part import Part
from planner.planar.strategy import Strategy, load_plan
from probe_cli import conveyor, options, spatial
from probe_cli.commands.plan import add_plan_options, add_stored_plan, plan_from_args
from probe_cli.errors import CliError
from probe_cli.output import note_lines, plan_notes, report_stream, write_text
from sim.beams import MODES, NOISE_KINDS, NoiseModel
from sim.defaults import EXECUTORS, POSE_MODES

__all__ = ["register", "run", "validate", "summary_table", "exit_code"]


def register(sub) -> None:
    """Add ``validate`` to the subcommands.

    Examples
    --------
    >>> parser = argparse.ArgumentParser(prog="probe")
    >>> register(parser.add_subparsers())
    >>> args = parser.parse_args(["validate", "triangle", "--trials", "50", "--workers", "2"])
    >>> args.part, args.trials, args.workers, args.executor, args.out, args.func is run
    ('triangle', 50, 2, 'local', 'runs/validate', True)
    >>> args.sigma is None  # planned at the plan command's defaults unless given
    True
    """
    p = sub.add_parser("validate", help="plan, then run Monte Carlo trials in pybullet")
    # Without --plan these plan the part; with it they must not be given (the plan has them).
    add_plan_options(p, defaults=False)
    p.add_argument(
        "--slivers",
        default="reject",
        choices=["reject", "keep"],
        help="meshes: keep zero-area faces that close the surface (never probed)",
    )
    add_stored_plan(p, "validate this plan file instead of planning")
    add_trial_options(p)
    p.add_argument("--workers", type=options.positive_int, default=1)
    p.add_argument("--executor", default="local", choices=list(EXECUTORS))
    p.add_argument(
        "--dask-address",
        help="Dask scheduler address (default: a LocalCluster, run with "
        "sim.executors.DASK_CONFIG, the settings to give your own workers too)",
    )
    p.add_argument("--out", default="runs/validate", help="output directory")
    p.add_argument("--json", metavar="PATH|-", help="also write summary.json here (- for stdout)")
    conveyor.add_conveyor_options(p)
    p.set_defaults(func=run)


def add_trial_options(p: argparse.ArgumentParser) -> None:
    """Trials, noise, pose and beam mode: how the simulation reads the plan."""
    p.add_argument(
        "--trials", type=options.trial_count, default=2000, help=f"at most {options.MAX_TRIALS:,}"
    )
    p.add_argument("--noise", default="uniform", choices=list(NOISE_KINDS))
    p.add_argument("--bias", type=options.finite_float, default=0.0, help="constant reading offset")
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


def _load_plan(path: str):
    """A planar or a spatial plan, by the file's ``"dim"``."""
    return load_plan(Path(path))


def _strategy(args: argparse.Namespace):
    given = [d for d in options.PLAN_DESTS if getattr(args, d) is not None]
    if args.plan:
        if given:
            flag = "--" + given[0].replace("_", "-")
            raise CliError(f"{flag} cannot be combined with --plan: the plan file sets it")
        s = _load_plan(args.plan)
        if args.part is not None:
            if getattr(s, "dim", 2) == 3:
                _check_mesh_matches(s, args)
            else:
                s.check_matches(Part.resolve(args.part))
        return s
    if args.part is None:
        raise CliError("give a PART to plan, or --plan FILE")
    _fill_plan_defaults(args)
    if spatial.is_mesh(args.part):
        return spatial.plan_from_args(args)
    return plan_from_args(args)


def _check_mesh_matches(s, args: argparse.Namespace) -> None:
    """Refuse a spatial plan made for another mesh than PART."""
    from planner.spatial.mesh import Mesh

    if args.part.startswith("mesh:"):
        mesh = Mesh.builtin(args.part[len("mesh:") :])
    else:
        mesh = Mesh.from_file(args.part, units=s.part.units, slivers="keep")
    s.check_matches(mesh)


def _fill_plan_defaults(args: argparse.Namespace) -> None:
    probe = argparse.ArgumentParser()
    add_plan_options(probe)
    for dest in options.PLAN_DESTS:
        if getattr(args, dest) is None:
            setattr(args, dest, probe.get_default(dest))


def validate(
    s,
    out: Path,
    trials: int,
    seed: int = 0,
    noise: str = "uniform",
    bias: float = 0.0,
    dropout: float = 0.0,
    pose: str = "uniform",
    mode: str = "swept",
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
) -> dict:
    """Run the campaign for ``s`` (planar or spatial, or a conveyor's
    :class:`sim.conveyor.ConveyorWorld`, with ``mode="scan"``) into ``out``, draw its
    plots; returns the summary.

    Examples
    --------
    Four trials of the triangle's plan (most of the time goes to the figures):

    >>> import tempfile
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> out = Path(tempfile.mkdtemp())
    >>> summary = validate(s, out, 4, seed=2)
    >>> summary["trials"], summary["violations"], summary["certified"], exit_code(summary)
    (4, 0, True, 0)
    >>> sorted(p.name for p in out.glob("*.json")), (out / "plan.png").exists()
    (['campaign.json', 'plan.json', 'summary.json'], True)
    """
    from probe_cli.main import raise_if_interrupted
    from sim.campaign import plot_campaign, read_trials, run_campaign

    raise_if_interrupted()  # one that the imports above swallowed: see there
    summary = run_campaign(
        s,
        trials,
        out,
        seed,
        NoiseModel(s.eps, noise, bias, dropout),
        mode,
        workers=workers,
        progress=sys.stderr.isatty(),
        executor=executor,
        address=address,
        pose=pose,
    )
    s.plot(out / "plan.png")
    plot_campaign(read_trials(out / "trials.csv", limit=trials), summary, out, strategy=s)
    return summary


_TABLE_KEYS = (
    "part",
    "probes",
    "gamma",
    "gamma_certified",
    "trials",
    "violations",
    "outside_noise_model",
    "inconsistent",
    "unbounded",
    "max_ratio",
    "max_certified_ratio",
    "max_bound_ratio",
    "median_ratio",
    "p99_ratio",
    "trials_per_s",
    "ratio_note",
)


def summary_table(summary: dict) -> str:
    """The validation summary as aligned ``key  value`` lines (keys it has).

    Floats are shown to 4 significant digits and None as ``none``; ``max_bound_ratio``
    is left out of a certified plan's table (it is then ``max_certified_ratio``), and
    ``ratio_note`` where the ratios have values.

    Examples
    --------
    >>> summary = {"part": "triangle", "probes": 5, "gamma": 0.0671531, "trials": 100,
    ...            "violations": 0, "max_ratio": 0.29961, "max_certified_ratio": 0.2958,
    ...            "max_bound_ratio": 0.2958, "certified": True, "trials_per_s": None}
    >>> print(summary_table(summary))
                    part  triangle
                  probes  5
                   gamma  0.06715
                  trials  100
              violations  0
               max_ratio  0.2996
     max_certified_ratio  0.2958
            trials_per_s  none
    """
    lines = []
    for k in _TABLE_KEYS:
        if k not in summary or (k == "max_bound_ratio" and summary.get("certified")):
            continue
        if k == "ratio_note" and summary[k] is None:
            continue
        v = summary[k]
        text = "none" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
        lines.append(f"{k:>20}  {text}")
    return "\n".join(lines)


def exit_code(summary: dict) -> int:
    """0 all within the certified bound, 1 a violation, 3 no finite certificate, 4 no
    trial checked.

    A trial that read fewer probes than the pose has coordinates is held to no bound
    (``unbounded``): the others' verdict stands (0 or 1), but a campaign of such trials
    alone checked nothing and is no pass (:data:`probe_cli.main.EXIT_UNCHECKED`). A plan without a
    certificate says so first (3), whatever its trials read.

    Examples
    --------
    >>> exit_code({"violations": 0, "certified": True})
    0
    >>> exit_code({"violations": 2, "certified": True}), exit_code({"violations": 2})
    (1, 1)
    >>> exit_code({"violations": 0, "certified": False})  # held to Gamma, and no violation
    3
    >>> ok = {"violations": 0, "certified": True, "trials": 200}
    >>> exit_code({**ok, "unbounded": 199}), exit_code({**ok, "unbounded": 200})
    (0, 4)
    """
    from probe_cli.main import EXIT_OK, EXIT_UNCERTIFIED, EXIT_UNCHECKED, EXIT_VIOLATION

    if summary["violations"]:
        return EXIT_VIOLATION
    if summary.get("certified") is False:
        return EXIT_UNCERTIFIED
    if summary.get("trials") and summary.get("unbounded") == summary["trials"]:
        return EXIT_UNCHECKED
    return EXIT_OK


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


def _check_bias(args: argparse.Namespace, s: Strategy) -> None:
    # A bias beyond the part's radius moves readings off the part altogether.
    if abs(args.bias) > s.part.radius:
        raise CliError(
            f"--bias {args.bias:g} is larger than the part's radius "
            f"({s.part.radius:.4g} {s.part.units})"
        )


def _check_dofs(s) -> None:
    # The estimator fits every pose coordinate and the trials move every one, while a
    # --dofs plan bounds only the coordinates it kept: refuse rather than give a verdict
    # that mixes the two (found by review: exit 2 after writing trials, or false
    # violations made of the unobserved spin).
    full = tuple(range(len(s.gradients[0]))) if len(s.probes) else ()
    dofs = tuple(getattr(s, "dofs", full))
    if len(dofs) < (6 if getattr(s, "dim", 2) == 3 else 3):
        raise CliError(
            "validate: a --dofs plan cannot be validated yet (the simulation moves and "
            "estimates every pose coordinate); validate a plan of all of them"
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
    of :func:`validate`):

    >>> parser = argparse.ArgumentParser(prog="probe")
    >>> register(parser.add_subparsers())
    >>> run(parser.parse_args(["validate", "triangle", "--dask-address", "tcp://h:8786"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --dask-address needs --executor dask
    >>> run(parser.parse_args(["validate", "--plan", "p.json", "--sigma", "0.3"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --sigma cannot be combined with --plan: the plan file sets it
    """
    _check_run_options(args)
    if args.conveyor is not None:
        if not args.plan:
            eps_given = args.eps is not None
            _fill_plan_defaults(args)
            # Without --eps, the timing sets eps (see probe_cli.conveyor.plan_from_args).
            args._eps_default = None if eps_given else args.eps
        return conveyor.run_validate(args)
    s = _strategy(args)
    _check_dofs(s)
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
    print(summary_table(summary), file=dest)
    print(f"wrote {out}/plan.json, trials.csv, summary.json and plots", file=dest)
    # What reading the part ignored or assumed (as plan's report says it).
    for line in note_lines(plan_notes(s)):
        print(line, file=dest)
    write_text(json.dumps(summary, indent=1, allow_nan=False), args.json)
    return exit_code(summary)
