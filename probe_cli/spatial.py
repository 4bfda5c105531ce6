"""``probe plan part.stl``: 6-DOF strategies for meshes (STL, OBJ, PLY, OFF, GLB).

The same options as planar plans; lengths with units are converted into the mesh's
units. ``--dofs x,y,z,rx,ry`` plans a subset of the six coordinates (for a part whose
surface leaves a motion unobservable; the error names it and suggests the flag).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import probe_cli.options as options
from planner.brep.part import BrepPart
from planner.brep.strategy import plan_brep
from planner.io.step import STEP_SUFFIXES
from planner.kinds import SPATIAL, kind_of
from planner.planar.part import Part
from planner.plans.schema import STORED_NOTE
from planner.spatial.dofs import dof_spec
from planner.spatial.mesh import Mesh
from planner.spatial.strategy import SpatialStrategy, plan_mesh
from probe_cli.errors import CliError
from probe_cli.output import (
    held_row,
    length_decimals,
    method_label,
    note_lines,
    plan_notes,
    report_stream,
    write_text,
)
from probe_cli.parsing import MESH_PREFIX, part_kind

__all__ = [
    "load_mesh",
    "is_step",
    "check_plan_matches",
    "plan_from_args",
    "table",
    "run_plan",
]


def load_mesh(args: argparse.Namespace) -> Mesh:
    """The mesh ``args.part`` names (``mesh:NAME`` for a built-in), with ``--units`` and
    ``--slivers`` where the command has them.

    Parameters
    ----------
    args : argparse.Namespace
        ``part``, and optionally ``units`` and ``slivers``.

    Returns
    -------
    planner.spatial.mesh.Mesh
        Converted into ``--units`` when given (a built-in is in mm).

    Raises
    ------
    PartError
        An unknown built-in, or a file that cannot be read as a mesh.

    Examples
    --------
    >>> mesh = load_mesh(argparse.Namespace(part="mesh:tetrahedron", units=None))
    >>> mesh.units, round(mesh.radius, 4)
    ('mm', 16.5831)
    >>> inches = load_mesh(argparse.Namespace(part="mesh:tetrahedron", units="in"))
    >>> inches.units, round(inches.radius * 25.4, 4)
    ('in', 16.5831)
    """
    if args.part.startswith(MESH_PREFIX):
        mesh = Mesh.builtin(args.part[len(MESH_PREFIX) :])
        units = getattr(args, "units", None)
        # As for planar parts, --units converts a built-in (found by review: ignored).
        return mesh if units is None or units == mesh.units else mesh.converted(units)
    if is_step(args.part):
        return BrepPart.from_file(
            args.part, units=getattr(args, "units", None), solid=getattr(args, "solid", None)
        )
    return Mesh.from_file(
        args.part,
        units=getattr(args, "units", None),
        slivers=getattr(args, "slivers", "reject"),
    )


def is_step(spec: str) -> bool:
    """Whether PART names a STEP file (``.step``, ``.stp``).

    Examples
    --------
    >>> is_step("bracket.STEP"), is_step("bracket.stl")
    (True, False)
    """
    return Path(spec).suffix.lower() in STEP_SUFFIXES


def check_plan_matches(s, spec: str, units: str | None = None, **drawing) -> None:
    """Refuse a plan (planar or spatial) made for another part than ``spec``.

    Parameters
    ----------
    s : Strategy or SpatialStrategy
    spec : str
        The PART given beside ``--plan``.
    units : str, optional
        ``--units``: the unit a mesh file is read in (default the plan's).
    **drawing
        ``layout`` and ``loop`` of a planar drawing (``--layout``, ``--loop``: which
        outline of the file PART is).

    Raises
    ------
    CliError
        A spatial plan with a planar part, or the reverse.
    PlanError
        A plan made for another part of the same kind, or one whose boundary features
        (lines, arcs) differ from the part's (:func:`planner.planar.matching.check_same_part`).

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.builtin("triangle"), method="greedy")
    >>> check_plan_matches(s, "triangle")  # the same part: nothing to say
    >>> check_plan_matches(s, "star")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: the plan was made for part 'triangle' (3 edges), not for 'star' ...
    >>> check_plan_matches(s, "mesh:tetrahedron")
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: the plan is planar, but mesh:tetrahedron is a mesh
    """
    if kind_of(s) is SPATIAL:
        if part_kind(spec) is not SPATIAL:
            raise CliError(f"the plan is spatial (a mesh), but {spec} is a planar part")
        if spec.startswith(MESH_PREFIX):
            part = Mesh.builtin(spec[len(MESH_PREFIX) :])
        elif is_step(spec):
            part = BrepPart.from_file(spec, units=units or s.part.units)
        else:
            part = Mesh.from_file(spec, units=units or s.part.units, slivers="keep")
    elif part_kind(spec) is SPATIAL:
        raise CliError(f"the plan is planar, but {spec} is a mesh")
    else:
        part = Part.resolve(spec, units, **drawing)
    s.check_matches(part)
    # The part was read again: its notes are the tool's own, and replace the file's.
    s.notes = [*part.notes, *(n for n in s.notes if not n.startswith(STORED_NOTE))]


def plan_from_args(args: argparse.Namespace) -> SpatialStrategy:
    """Load the mesh and plan with the parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``plan`` (or ``validate``) options naming a mesh.

    Returns
    -------
    SpatialStrategy

    Examples
    --------
    >>> from probe_cli.main import parse_args
    >>> s = plan_from_args(parse_args(["plan", "mesh:tetrahedron", "--method", "greedy"]))
    >>> s.count, s.part.name, len(s.dofs)
    (12, 'tetrahedron', 6)

    A mesh's candidates sit at facet corners: its parser has no ``--interior``.

    >>> plan_from_args(parse_args(["plan", "mesh:tetrahedron", "--interior", "2"]))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: unrecognized arguments: --interior 2 (--interior is for planar parts)
    """
    mesh = load_mesh(args)
    options.resolve_lengths(args, mesh.units)
    planner = plan_brep if isinstance(mesh, BrepPart) else plan_mesh
    return planner(
        mesh,
        sigma=args.sigma,
        eps=args.eps,
        norm=args.norm,
        tolerance=args.tolerance,
        target_gamma=args.target_gamma,
        max_probes=args.max_probes,
        method=args.method,
        directions=args.directions,
        seed=args.seed,
        time_limit=args.time_limit,
        dofs=getattr(args, "dofs", None),
    )


def _pt(v, decimals: int = 3) -> str:
    return "(" + ", ".join(f"{float(c):.{decimals}f}" for c in v) + ")"


def table(s: SpatialStrategy) -> str:
    """The summary table of a spatial plan.

    Parameters
    ----------
    s : SpatialStrategy

    Returns
    -------
    str
        One row per result, one row per probe (facet, start, direction), then the
        plan's notes (:func:`probe_cli.output.plan_notes`): what reading the mesh
        assumed (no units in the file: millimetres) or changed, which facets hold no
        candidate.

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> s = plan_mesh(Mesh.builtin("tetrahedron"), method="greedy")
    >>> lines = table(s).splitlines()
    >>> for line in lines[:4]:
    ...     print(line)
            part  tetrahedron (R = 16.58 mm)
          probes  12 of 12 candidates
           Gamma  0.0949404 mm (6-DOF)
       Gamma_all  0.0949404 mm
    >>> len(lines) == 10 + s.count + 1 + len(plan_notes(s))
    True
    >>> lines[-1]
    'note  every usable facet holds a candidate'
    """
    u = s.part.units
    cert = f"{s.gamma_certified:.6g} {u}" if s.certified else "none"
    over = f"{s.POSE.dim}-DOF" if len(s.dofs) == s.POSE.dim else "over " + dof_spec(s.dofs)
    rows = [
        ("part", f"{s.part.name} (R = {s.part.radius:.4g} {u})"),
        ("probes", f"{s.count} of {s.n_candidates} candidates"),
        ("Gamma", f"{s.gamma:.6g} {u} ({over})"),
        ("Gamma_all", f"{s.gamma_all:.6g} {u}"),
        ("certified", cert),
        *held_row(s),
        ("lower bound", "-" if s.lower_bound is None else str(s.lower_bound)),
        ("method", method_label(s)),
        ("time", f"{s.elapsed_s:.3f} s"),
    ]
    lines = [f"{k:>12}  {v}" for k, v in rows]
    # A STEP solid's probes name its B-rep face (and its kind); a mesh's, its facet.
    brep = isinstance(s.part, BrepPart)
    lines += ["", f"{'#':>3} {'face' if brep else 'facet':>6} {'start':>28} {'direction':>24}"
              + ("  surface" if brep else "")]  # fmt: skip
    places = length_decimals(s.part.radius)  # a metre mesh's starts to ~1e-5 R, not to 1 mm
    for i, p in enumerate(s.probes):
        where = p.surface if brep else p.facet
        row = f"{i:>3} {where:>6} {_pt(p.start, places):>28} {_pt(p.direction, 4):>24}"
        lines.append(row + (f"  {s.part.surfaces.kind[p.surface]}" if brep else ""))
    return "\n".join(lines + note_lines(plan_notes(s)))


def run_plan(args: argparse.Namespace, s: SpatialStrategy | None = None) -> int:
    """Plan a mesh (or report the given plan), print the table, write JSON
    (probe-plan/2, dim 3) and a 3-D plot.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``plan`` options.
    s : SpatialStrategy, optional
        A stored plan to report instead of planning.

    Returns
    -------
    int
        0.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from probe_cli.main import parse_args
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = pathlib.Path(tmp, "tet.json")
    ...     args = parse_args(
    ...         ["plan", "mesh:tetrahedron", "--method", "greedy", "--json", str(out)])
    ...     rc = run_plan(args)
    ...     data = json.loads(out.read_text())
            part  tetrahedron (R = 16.58 mm)
    ...
    >>> rc, data["schema"], data["dim"], len(data["probes"])
    (0, 'probe-plan/2', 3, 12)
    """
    if s is None:
        s = plan_from_args(args)
    out = report_stream(args.json)
    print(table(s), file=out)
    write_text(s.to_json(), args.json)
    if args.plot:
        s.plot(args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0
