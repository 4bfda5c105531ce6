"""``probe compare``: the planner against the usual alternatives, at fixed probe counts.

Planar parts and meshes alike (a mesh's peers choose among its 6-DOF candidates; the
default counts start at 6). ``--units`` gives or converts the part's unit as ``probe
plan`` does (pybullet's microtaur meshes are in metres: ``--units m``; lengths with a
unit are converted, bare ones are in the part's unit). ``--plan FILE`` compares a stored
plan (planar or spatial) with the peers on its own part, sigma, eps and dofs, at its
probe count among the others; ``--dofs`` compares over some of the coordinates.
"""

from __future__ import annotations

import argparse
import json

from planner.defaults import DEFAULT_TOLERANCE
from planner.peers.compare import Comparison, compare, markdown, plot_comparison
from planner.planar.part import Part
from planner.planar.probes import candidates
from planner.planar.strategy import parse_dofs
from planner.spatial.dofs import parse_spatial_dofs
from planner.spatial.probes import spatial_candidates
from probe_cli import conveyor, options, spatial
from probe_cli.commands.plan import add_stored_plan, stored_plan
from probe_cli.errors import CliError
from probe_cli.output import note_lines, report_stream, write_text

__all__ = ["register", "run", "DEFAULT_KS"]

#: Probe counts compared by default, planar and spatial (at least the 3 or 6 DOF).
DEFAULT_KS = {2: [3, 4, 6, 8], 3: [6, 8, 10, 12]}


def register(sub) -> None:
    """Add ``compare`` to the subcommands (only the options it uses).

    Parameters
    ----------
    sub : argparse subparsers action
        What :meth:`argparse.ArgumentParser.add_subparsers` returned.

    Examples
    --------
    >>> import argparse
    >>> parser = argparse.ArgumentParser(prog="probe")
    >>> register(parser.add_subparsers())
    >>> args = parser.parse_args(["compare", "triangle", "--k", "3,4"])
    >>> args.part, args.k, args.func is run
    ('triangle', [3, 4], True)
    """
    p = sub.add_parser("compare", help="compare the planner with the usual alternatives")
    options.add_part(p)
    options.add_units(p)  # as plan: metre meshes, undeclared drawings, converted built-ins
    options.add_uncertainty(p)
    p.add_argument(
        "--tolerance",
        type=options.nonnegative_float,
        default=DEFAULT_TOLERANCE,
        help=f"count the probes each method needs to reach (1+T) Gamma_all "
        f"(default {DEFAULT_TOLERANCE})",
    )
    options.add_candidates(p)
    options.add_solver(p, method=False)
    p.add_argument(
        "--k",
        type=options.int_list,
        help="probe counts, e.g. 3,4,6,8 (default 3,4,6,8; 6,8,10,12 for meshes)",
    )
    p.add_argument(
        "--dofs", help="compare over these pose coordinates only (x,y or x,y,z,rx,ry, ...)"
    )
    p.add_argument(
        "--slivers",
        default="reject",
        choices=["reject", "keep"],
        help="meshes: keep zero-area faces that close the surface (never probed)",
    )
    p.add_argument("--json", metavar="PATH|-", help="write the comparison JSON (- for stdout)")
    p.add_argument("--plot", metavar="PNG", help="plot Gamma against k per method")
    conveyor.add_conveyor_options(p)
    add_stored_plan(p, "compare this plan file (planar or spatial) with the peers on its part")
    p.set_defaults(func=run, _eps_default=p.get_default("eps"))


def _add_plan_row(c: Comparison, s) -> None:
    """The stored plan as a row of its own, at its probe count."""
    c.gamma["plan file"] = {s.count: float(s.gamma)}
    c.seconds["plan file"] = {s.count: 0.0}
    c.selections["plan file"] = {}
    if s.count not in c.ks:
        c.ks = sorted([*c.ks, s.count])


def _from_plan(args: argparse.Namespace, s) -> tuple[Comparison, list[str]]:
    ks = args.k or sorted({*DEFAULT_KS[getattr(s, "dim", 2)], s.count})
    if getattr(s, "dim", 2) == 3:
        cands = spatial_candidates(s.part, s.sigma, s.norm)
    else:
        cands = candidates(s.part, s.sigma, s.norm, dofs=s.dofs)
    c = compare(cands, s.eps, ks, s.norm, args.tolerance, args.seed, args.time_limit, dofs=s.dofs)
    _add_plan_row(c, s)
    # The file's notes (how its part was read, how it was planned) but its certificate's:
    # the comparison is on Gamma alone.
    return c, [str(n) for n in s.notes if n != s.certificate.note]


def _from_part(args: argparse.Namespace) -> tuple[Comparison, list[str]]:
    if spatial.is_mesh(args.part):
        mesh = spatial.load_mesh(args)
        options.resolve_lengths(args, mesh.units)
        dofs = parse_spatial_dofs(args.dofs)
        cands = spatial_candidates(mesh, args.sigma, args.norm, directions=args.directions)
        ks = args.k or DEFAULT_KS[3]
        notes = list(mesh.notes)
    else:
        part = Part.resolve(args.part, getattr(args, "units", None))
        options.resolve_lengths(args, part.units)
        dofs = parse_dofs(args.dofs)
        cands = candidates(
            part, args.sigma, args.norm, directions=args.directions, interior=args.interior
        )
        ks = args.k or DEFAULT_KS[2]
        notes = list(part.notes)
    ks = [k for k in ks if k >= len(dofs)] if args.k is None else ks
    c = compare(
        cands, args.eps, ks, args.norm, args.tolerance, args.seed, args.time_limit, dofs=dofs
    )
    return c, notes


def run(args: argparse.Namespace) -> int:
    """Compare on the part's candidates, print the markdown tables, write JSON and plot.

    After the tables, one ``note  TEXT`` line per note of the part (or of the plan
    file): what reading it ignored or assumed, which a comparison cannot show. The
    JSON holds them as ``notes``.

    Parameters
    ----------
    args : argparse.Namespace
        As :func:`register`'s parser made them.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    CliError
        For options that contradict each other (``--plan`` with ``--dofs`` or a
        conveyor).

    Examples
    --------
    The full run takes about a second even on a triangle (the planner's fixed-k
    search), so here only the arguments it refuses:

    >>> import argparse
    >>> parser = argparse.ArgumentParser(prog="probe")
    >>> register(parser.add_subparsers())
    >>> run(parser.parse_args(["compare", "--plan", "p.json", "--dofs", "x,y"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --dofs cannot be combined with --plan: the plan file sets it
    """
    if args.conveyor is not None:
        if args.plan:
            raise CliError("--plan reads probe plans; a conveyor layout is compared afresh")
        args.k = args.k or DEFAULT_KS[2]
        return conveyor.run_compare(args)
    if args.plan and args.dofs:
        raise CliError("--dofs cannot be combined with --plan: the plan file sets it")
    # The count target and the exact solver's time are the comparison's own.
    s = stored_plan(args, allowed=("tolerance", "time_limit"))
    c, notes = _from_part(args) if s is None else _from_plan(args, s)
    out = report_stream(args.json)
    print("\n".join([markdown(c), *note_lines(notes)]), file=out)
    # The part's notes ride along: a comparison JSON said nothing of what was ignored.
    write_text(json.dumps({**c.to_dict(), "notes": notes}, indent=1), args.json)
    if args.plot:
        plot_comparison(c, args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0
