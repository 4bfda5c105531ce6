"""``probe demo``: plan a built-in part and validate it (what ``make demo`` runs)."""

from __future__ import annotations

import argparse
from pathlib import Path

import probe_cli.options as options
from planner.planar.part import Part
from planner.planar.strategy import plan
from probe_cli.campaign import exit_code, summary_table, validate
from probe_cli.parsing import new_parser

__all__ = ["NAME", "HELP", "DESCRIPTION", "KINDS", "build", "run"]

NAME = "demo"
HELP = "plan and validate a built-in part (what make demo runs)"
DESCRIPTION = "Plan a built-in part at the defaults and validate it (what make demo runs)."
#: One parser: the demo takes no part of another kind.
KINDS = (None,)


def build(kind: None = None) -> argparse.ArgumentParser:
    """The ``demo`` parser.

    Examples
    --------
    >>> args = build().parse_args([])
    >>> args.part, args.trials, args.out
    ('l-bracket', 1000, 'runs/demo')
    """
    p = new_parser(NAME, kind, DESCRIPTION)
    p.add_argument("--part", default="l-bracket")
    p.add_argument("--trials", type=options.positive_int, default=1000)
    p.add_argument("--out", default="runs/demo")
    return p


def run(args: argparse.Namespace) -> int:
    """Plan at the defaults, run the trials, print the plan and the summary.

    Writes what ``probe validate`` writes into ``args.out`` (``plan.json``,
    ``trials.csv``, ``summary.json``, ``campaign.json`` and the three plots).

    Parameters
    ----------
    args : argparse.Namespace
        ``part``, ``trials`` and ``out``.

    Returns
    -------
    int
        The exit code of ``probe validate``: 0 every trial within the certified bound,
        1 a violation, 3 no finite certificate.

    Raises
    ------
    PartError
        A part that names no part, before any trial runs.

    Examples
    --------
    A real run is a campaign of ``--trials`` pybullet trials and three plots (seconds:
    ``make demo``), too slow for an example; a bad part is refused before it starts:

    >>> run(argparse.Namespace(part="no-such-part", trials=10, out="unused"))
    Traceback (most recent call last):
    ...
    planner.errors.PartError: unknown part 'no-such-part': not a file, and not a built-in ...
    """
    part = Part.resolve(args.part)
    s = plan(part)
    out = Path(args.out)
    summary = validate(s, out, args.trials)
    units = part.units
    print(
        f"{part.name}: {s.count} of {s.n_candidates} probes, Gamma = {s.gamma:.4g} {units} "
        f"(all candidates {s.gamma_all:.4g} {units}), method {s.method}"
    )
    print(summary_table(summary, units))
    print(f"plots: {out}/plan.png, {out}/ratio_hist.png, {out}/error_in_s.png")
    return exit_code(summary)
