"""``probe plan PART --rotation any|DEG --window LEN``: a global plan (planner.identify).

Options are on every kind's plan parser so that a mesh or a conveyor layout is refused
in one line ('not supported yet') rather than as an unknown option.
"""

from __future__ import annotations

import argparse
import math
import sys

import probe_cli.options as options
from planner.identify.plan import plan_global
from planner.identify.prior import PosePrior, parse_rotation
from planner.kinds import PLANAR
from planner.planar.part import Part
from probe_cli.errors import EXIT_UNCERTIFIED, CliError
from probe_cli.output import report_stream, write_text

__all__ = ["add_prior_options", "wants_prior", "run_global"]


def _rotation(text: str) -> str:
    try:
        parse_rotation(text)
    except Exception as exc:  # PlanError: one line for argparse
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def add_prior_options(p: argparse.ArgumentParser) -> None:
    """``--rotation any|DEG``, ``--window LEN`` and ``--sigma-local LEN``.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_prior_options(p)
    >>> ns = p.parse_args(["--rotation", "any", "--window", "10mm"])
    >>> ns.rotation, ns.window, ns.sigma_local
    ('any', Length(10.0, 'mm'), None)
    """
    p.add_argument(
        "--rotation",
        type=_rotation,
        metavar="any|DEG",
        help="global plan: the rotation is anything (any) or within +-DEG of nominal",
    )
    p.add_argument(
        "--window",
        type=options.positive_length,
        metavar="LEN",
        help="global plan: the centroid lies anywhere within LEN of nominal",
    )
    p.add_argument(
        "--sigma-local",
        type=options.positive_length,
        metavar="LEN",
        help="global plan: poses this close count as one (default R / 4)",
    )
    p.add_argument(
        "--tiles",
        type=options.positive_length,
        metavar="LEN",
        help="global plan: certify pose balls holding every pair within LEN; the proof "
        "then separates only pairs farther apart (beams are added until the balls certify)",
    )


def wants_prior(args: argparse.Namespace) -> bool:
    """Whether the command line asks for a global plan.

    Examples
    --------
    >>> wants_prior(argparse.Namespace(rotation=None, window=None))
    False
    """
    return getattr(args, "rotation", None) is not None or getattr(args, "window", None) is not None


def run_global(args: argparse.Namespace) -> int:
    """Plan globally, print the summary, write JSON and plot; exit 3 when the layout does
    not identify the pose.

    Examples
    --------
    >>> from probe_cli.main import parse_args
    >>> run_global(parse_args(["plan", "mesh:tetrahedron", "--rotation", "any",
    ...                        "--window", "1mm"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --rotation and --window with a mesh are not supported yet
    """
    if args.kind is not PLANAR:
        what = "a mesh" if args.kind.name == "spatial" else "--conveyor"
        raise CliError(f"--rotation and --window with {what} are not supported yet")
    if args.rotation is None or args.window is None:
        raise CliError("a global plan needs both --rotation any|DEG and --window LEN")
    if getattr(args, "plan", None):
        raise CliError("--rotation and --window cannot be combined with --plan")
    part = Part.resolve(args.part, getattr(args, "units", None))
    window = args.window.in_units(part.units)
    eps = args.eps.in_units(part.units)
    sigma_local = None if args.sigma_local is None else args.sigma_local.in_units(part.units)
    tiles = getattr(args, "tiles", None)
    d0 = None if tiles is None else tiles.in_units(part.units)
    if window > 10.0 * part.radius:
        raise CliError(
            f"--window {window:g} {part.units} is out of range (at most 10 R = "
            f"{10 * part.radius:g} {part.units})"
        )
    prior = PosePrior(parse_rotation(args.rotation), window, part.units)
    out = report_stream(args.json)
    g = plan_global(
        part, prior, eps=eps, sigma_local=sigma_local, max_beams=args.max_probes,
        seed=args.seed if args.seed is not None else 0,
        time_limit=max(float(args.time_limit), 30.0), d0=d0,
    )  # fmt: skip
    gc = g.gamma_certified
    lines = [
        f"part             {part.name} ({part.n_edges} edges, R = {part.radius:.2f} {part.units})",
        f"prior            {prior.describe()}",
        f"symmetry         {g.symmetry}" + (f" (poses modulo {360 / g.symmetry:g} deg)"
                                            if g.symmetry > 1 else ""),
        f"beams            {g.count} of {g.n_candidates} candidates",
        f"identifies       {str(g.identifies).lower()}",
        f"separation       {g.separation:.3g} x 2 eps (sampled); proven >= "
        f"{g.proof.get('separation_lower') or float('nan'):.3g}",
        f"sigma_local      {g.sigma_local:.4g} {part.units}",
        f"gamma_certified  {gc:.4g} {part.units}" if math.isfinite(gc) else "gamma_certified  inf",
        f"elapsed          {g.elapsed_s:.1f} s",
    ]  # fmt: skip
    print("\n".join(lines), file=out)
    write_text(g.to_json(), args.json)
    if args.plot:
        g.plot(args.plot)
        print(f"plot written to {args.plot}", file=out)
    if not g.identifies:
        w = g.witness
        pair = (
            "" if w is None else
            f": closest pair {'that cannot be told apart' if g.witness_exact else 'unresolved'}"
            f" (x, y, theta deg) {_pose(w[0])} and {_pose(w[1])}"
        )  # fmt: skip
        how = "" if g.witness_exact else " (not proven within the time and resolution limits)"
        print(f"probe: no layout found identifies the pose{how}{pair}", file=sys.stderr)
        return EXIT_UNCERTIFIED
    return 0


def _pose(p) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {math.degrees(p[2]):.2f})"
