"""Run a YAML-configured multi-part Monte Carlo campaign (see sim/campaigns/grid.py for the keys).

Usage: python scripts/monte_carlo.py CONFIG.yaml [--quiet]
Prints one summary row per campaign; exit code 1 if any trial broke the bound, 2 on a
bad configuration.
"""

from __future__ import annotations

import argparse
import sys

from planner.errors import PartError, PlanError
from sim.campaigns.grid import run_grid


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    args = ap.parse_args(argv)
    try:
        rows = run_grid(args.config, progress=not args.quiet)
    except (ValueError, PartError, PlanError) as exc:
        print(f"monte_carlo: error: {exc}", file=sys.stderr)
        return 2
    for r in rows:
        print(
            f"{r['cell']:<48} probes {r['probes']:>3}  Gamma {r['gamma']:.4g}  "
            f"trials {r['trials']}  violations {r['violations']}  max ratio {r['max_ratio']:.3f}"
        )
    return 1 if any(r["violations"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
