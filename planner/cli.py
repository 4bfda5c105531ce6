"""The ``probe`` command line.

Subcommands: ``plan`` (compute a strategy), ``parts`` (list built-ins), and, when the
simulation package is installed, ``validate`` and ``demo`` (pybullet Monte Carlo).
Bad input of any kind ends with one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from planner.cover import METHODS
from planner.errors import PartError, PlanError
from planner.part import Part, builtin_names
from planner.strategy import DEFAULT_EPS, DEFAULT_SIGMA, Strategy, plan

__all__ = ["main", "build_parser", "add_plan_options", "plan_from_args", "CliError"]


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, as argparse does, minus the usage dump
        raise CliError(message)


def add_plan_options(p: argparse.ArgumentParser) -> None:
    """The planning options shared by ``plan``, ``validate`` and ``compare``."""
    p.add_argument("part", help="a part file (.json .geojson .wkt .dxf) or a built-in name")
    p.add_argument(
        "--sigma", type=float, default=DEFAULT_SIGMA, help="pose uncertainty (part units)"
    )
    p.add_argument(
        "--eps", type=float, default=DEFAULT_EPS, help="reading error bound (part units)"
    )
    p.add_argument("--norm", default="2", choices=["1", "2", "inf"], help="weighted pose metric")
    target = p.add_mutually_exclusive_group()
    target.add_argument("--tolerance", type=float, help="Gamma <= (1+T) Gamma_all (default 0.1)")
    target.add_argument("--target-gamma", type=float, help="absolute target on Gamma")
    target.add_argument("--max-probes", type=int, help="best Gamma with at most K probes")
    p.add_argument("--method", default="auto", choices=list(METHODS))
    p.add_argument(
        "--directions", default="normal", help="travel directions: normal, axis, or DEG,DEG,..."
    )
    p.add_argument("--interior", type=int, default=0, help="extra interior candidates per edge")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit", type=float, default=30.0, help="seconds for the exact MILP")


def plan_from_args(args: argparse.Namespace) -> Strategy:
    """Resolve the part and plan with the shared options."""
    part = Part.resolve(args.part)
    return plan(
        part,
        sigma=args.sigma,
        eps=args.eps,
        norm=args.norm,
        tolerance=args.tolerance,
        target_gamma=args.target_gamma,
        max_probes=args.max_probes,
        method=args.method,
        directions=args.directions,
        interior=args.interior,
        seed=args.seed,
        time_limit=args.time_limit,
    )


def _write_json(text: str, dest: str | None) -> None:
    if dest is None:
        return
    if dest == "-":
        sys.stdout.write(text + "\n")
        return
    path = Path(dest)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n", encoding="utf-8")
    except OSError as exc:
        raise CliError(f"cannot write {dest}: {exc.strerror}") from None


def _plan_table(s: Strategy) -> str:
    lb = "-" if s.lower_bound is None else str(s.lower_bound)
    rows = [
        ("part", f"{s.part.name} ({s.part.n_edges} edges, R = {s.part.radius:.4g} {s.part.units})"),
        ("probes", f"{s.count} of {s.n_candidates} candidates"),
        ("Gamma", f"{s.gamma:.6g} {s.part.units}"),
        ("Gamma_all", f"{s.gamma_all:.6g} {s.part.units}"),
        ("count", str(s.count)),
        ("lower bound", lb),
        ("method", s.method),
        ("time", f"{s.elapsed_s:.3f} s"),
    ]
    lines = [f"{k:>12}  {v}" for k, v in rows]
    lines.append("")
    lines.append(f"{'#':>3} {'edge':>5} {'start':>22} {'direction':>18} {'contact':>22}")
    for i, p in enumerate(s.probes):
        lines.append(
            f"{i:>3} {p.edge:>5} {_pt(p.start):>22} {_pt(p.direction):>18} {_pt(p.contact):>22}"
        )
    return "\n".join(lines)


def _pt(v) -> str:
    return f"({v[0]:.4f}, {v[1]:.4f})"


def cmd_plan(args: argparse.Namespace) -> int:
    s = plan_from_args(args)
    out = sys.stderr if args.json == "-" else sys.stdout
    print(_plan_table(s), file=out)
    _write_json(s.to_json(), args.json)
    if args.plot:
        s.plot(args.plot)
        print(f"plot written to {args.plot}", file=out)
    return 0


def cmd_parts(args: argparse.Namespace) -> int:
    for name in builtin_names():
        if ":" in name:
            print(name)
            continue
        p = Part.builtin(name)
        convex = "convex" if p.is_convex else "non-convex"
        print(f"{name:<28} {p.n_edges:>4} edges  R = {p.radius:6.2f} mm  {convex}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``probe`` argument parser with every available subcommand."""
    parser = _Parser(prog="probe", description="Near-optimal break-beam probing strategies.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("plan", help="compute a probing strategy")
    add_plan_options(p)
    p.add_argument("--json", metavar="PATH|-", help="write the probe-plan/1 JSON")
    p.add_argument("--plot", metavar="PNG", help="draw the strategy")
    p.set_defaults(func=cmd_plan)
    p = sub.add_parser("parts", help="list the built-in parts")
    p.set_defaults(func=cmd_parts)
    for register in _extensions():
        register(sub)
    return parser


def _extensions():
    """Subcommands of the packages that build on the planner (sim, compare)."""
    from planner import compare_cli

    out = [compare_cli.register]
    try:
        from sim import cli as sim_cli
    except ImportError:  # the planner works without the simulation installed
        return out
    if hasattr(sim_cli, "register"):
        out.append(sim_cli.register)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``probe`` console script; returns the exit code."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except (CliError, PartError, PlanError, ValueError, OSError) as exc:
        print(f"probe: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("probe: interrupted", file=sys.stderr)
        return 130
    except json.JSONDecodeError as exc:  # pragma: no cover - loaders convert these
        print(f"probe: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
