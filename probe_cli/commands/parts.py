"""``probe parts``: list the built-in parts."""

from __future__ import annotations

import argparse

from planner.part import Part, builtin_names

__all__ = ["register", "run"]


def register(sub) -> None:
    """Add ``parts`` to the subcommands."""
    p = sub.add_parser("parts", help="list the built-in parts")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print one line per built-in: edges, radius and convexity."""
    for name in builtin_names():
        if ":" in name:  # a family such as gear:N, spelled with its parameters
            print(name)
            continue
        p = Part.builtin(name)
        convex = "convex" if p.is_convex else "non-convex"
        print(f"{name:<28} {p.n_edges:>4} edges  R = {p.radius:6.2f} {p.units}  {convex}")
    return 0
