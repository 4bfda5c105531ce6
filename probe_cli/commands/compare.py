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

import probe_cli.conveyor as conveyor
import probe_cli.options as options
import probe_cli.spatial as spatial
from planner.defaults import DEFAULT_TOLERANCE
from planner.kinds import CONVEYOR, KINDS, PLANAR, SPATIAL, Kind, kind_of
from planner.peers.compare import Comparison, compare, markdown, plot_comparison
from planner.planar.part import Part
from planner.planar.probes import candidates
from planner.planar.strategy import parse_dofs
from planner.spatial.dofs import parse_spatial_dofs
from probe_cli.commands.plan import stored_plan
from probe_cli.output import note_lines, report_stream, strict_json, write_text
from probe_cli.parsing import new_parser
from probe_cli.progress import add_quiet, bar

__all__ = ["NAME", "HELP", "DESCRIPTION", "KINDS", "build", "run", "DEFAULT_KS"]

NAME = "compare"
HELP = "compare the planner with the usual alternatives"
DESCRIPTION = "Compare the planner with the usual alternatives, at fixed probe counts."

#: Probe counts compared by default, planar and spatial (at least the 3 or 6 DOF).
DEFAULT_KS = {PLANAR.name: [3, 4, 6, 8], SPATIAL.name: [6, 8, 10, 12]}


def build(kind: Kind) -> argparse.ArgumentParser:
    """The ``compare`` parser of one kind of part (only the options it uses).

    Examples
    --------
    >>> args = build(PLANAR).parse_args(["triangle", "--k", "3,4"])
    >>> args.part, args.k, args.interior
    ('triangle', [3, 4], 0)
    >>> build(CONVEYOR).parse_args(["triangle", "--conveyor", "20", "--k", "3,4"])
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: unrecognized arguments: --k 3,4
    """
    p = new_parser(NAME, kind, DESCRIPTION)
    options.add_part(p, stored=kind is not CONVEYOR)
    options.add_units(p)  # as plan: metre meshes, undeclared drawings, converted built-ins
    if kind is not SPATIAL:
        options.add_drawing(p)
    options.add_uncertainty(p)
    p.add_argument(
        "--tolerance",
        type=options.nonnegative_float,
        default=DEFAULT_TOLERANCE,
        help=f"count the probes each method needs to reach (1+T) Gamma_all "
        f"(default {DEFAULT_TOLERANCE})",
    )
    if kind is not CONVEYOR:
        options.add_candidates(p, interior=kind is PLANAR)
    options.add_solver(p, method=False)
    if kind is CONVEYOR:
        # The layouts are compared at the plan's beam count, in a table (--json: its rows).
        options.add_conveyor_options(p)
        p.add_argument("--json", metavar="PATH|-", help="write the rows JSON (- for stdout)")
        add_quiet(p)
        return p
    p.add_argument(
        "--k",
        type=options.int_list,
        help="probe counts, e.g. 3,4,6,8 (default 3,4,6,8; 6,8,10,12 for meshes)",
    )
    options.add_dofs(p, "compare over these pose coordinates only (x,y or x,y,z,rx,ry, ...)")
    if kind is SPATIAL:
        options.add_slivers(p)
    p.add_argument("--json", metavar="PATH|-", help="write the comparison JSON (- for stdout)")
    p.add_argument("--plot", metavar="PNG", help="plot Gamma against k per method")
    add_quiet(p)
    options.add_plan_file(
        p, "compare this plan file (planar or spatial) with the peers on its part"
    )
    return p


def _add_plan_row(c: Comparison, s) -> None:
    """The stored plan as a row of its own, at its probe count."""
    c.gamma["plan file"] = {s.count: float(s.gamma)}
    c.seconds["plan file"] = {s.count: 0.0}
    c.selections["plan file"] = {}
    if s.count not in c.ks:
        c.ks = sorted([*c.ks, s.count])


def _from_plan(args: argparse.Namespace, s) -> tuple[Comparison, list[str]]:
    kind = kind_of(s)
    ks = args.k or sorted({*DEFAULT_KS[kind.name], s.count})
    if kind is SPATIAL:
        cands = SPATIAL.candidates(s.part, s.sigma, s.norm)  # a STEP solid's: exact faces
    else:
        cands = candidates(s.part, s.sigma, s.norm, dofs=s.dofs)
    c = compare(cands, s.eps, ks, s.norm, args.tolerance, args.seed, args.time_limit, dofs=s.dofs)
    _add_plan_row(c, s)
    # The file's notes (how its part was read, how it was planned) but its certificate's:
    # the comparison is on Gamma alone.
    return c, [str(n) for n in s.notes if n != s.certificate.note]


def _from_part(args: argparse.Namespace) -> tuple[Comparison, list[str]]:
    if args.kind is SPATIAL:
        mesh = spatial.load_mesh(args)
        options.resolve_lengths(args, mesh.units)
        dofs = parse_spatial_dofs(args.dofs)
        cands = SPATIAL.candidates(mesh, args.sigma, args.norm, directions=args.directions)
        ks = args.k or DEFAULT_KS[SPATIAL.name]
        notes = list(mesh.notes)
    else:
        part = Part.resolve(
            args.part, getattr(args, "units", None), **options.drawing_options(args)
        )
        options.resolve_lengths(args, part.units)
        dofs = parse_dofs(args.dofs)
        cands = candidates(
            part, args.sigma, args.norm, directions=args.directions, interior=args.interior
        )
        ks = args.k or DEFAULT_KS[PLANAR.name]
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
        From :func:`probe_cli.main.parse_args`.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    CliError
        Options beside ``--plan`` that the plan file sets (``--dofs``, ``--sigma``, ...).

    Examples
    --------
    The full run takes about a second even on a triangle (the planner's fixed-k
    search), so here only the arguments it refuses:

    >>> import pathlib, tempfile
    >>> from planner import Part, plan
    >>> from probe_cli.main import parse_args
    >>> path = pathlib.Path(tempfile.mkdtemp(), "tri.json")
    >>> plan(Part.builtin("triangle"), method="greedy").save(path)
    >>> run(parse_args(["compare", "--plan", str(path), "--dofs", "x,y"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --dofs cannot be combined with --plan: the plan file sets it
    """
    if args.kind is CONVEYOR:
        return conveyor.run_compare(args)
    # The count target and the exact solver's time are the comparison's own.
    s = stored_plan(args, allowed=("tolerance", "time_limit"))
    # A bar of the methods run, on stderr (a terminal, past 2 s, not --quiet).
    with bar(args, "compare", None):
        c, notes = _from_part(args) if s is None else _from_plan(args, s)
    out = report_stream(args.json)
    print("\n".join([markdown(c), *note_lines(notes)]), file=out)
    # The part's notes ride along: a comparison JSON said nothing of what was ignored.
    data = strict_json({**c.to_dict(), "notes": notes})  # an unbounded Gamma: null
    write_text(json.dumps(data, indent=1, allow_nan=False), args.json)
    if args.plot:
        plot_comparison(c, args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0
