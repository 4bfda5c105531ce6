"""Conveyor break-beam layouts on the built-ins: plan, compare, validate (issue 11).

At a belt of 200 mm/s and a 1 kHz scan (eps = speed / (2 scan_rate) + speed jitter
= 0.104 mm with 20 us of jitter), for each built-in it plans the layout, compares it
with uniform light grids, the three-sensor skew layout and random beams, measures
entry-and-exit readings against entry-only on the same beams, and validates the plan
in pybullet with quantised readings. It prints markdown tables, writes JSON, and exits
1 if any claim fails: the plan needs fewer beams than the uniform grids, and the
validation has 0 violations.

Usage: python scripts/conveyor_demo.py [--trials 2000] [--parts a,b] [--out DIR]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_json  # noqa: E402

from planner.conveyor.compare import compare_conveyor, offsets_gamma  # noqa: E402
from planner.conveyor.plan import plan_conveyor  # noqa: E402
from planner.planar.part import Part  # noqa: E402
from sim.physics.conveyor import validate_conveyor  # noqa: E402

BUILTINS = ["triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12"]


def _g(x: float) -> str:
    return "inf" if not math.isfinite(x) else f"{x:.3f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default=",".join(BUILTINS))
    ap.add_argument("--direction", type=float, default=20.0, help="belt direction, degrees")
    ap.add_argument("--sigma", type=float, default=0.3)
    ap.add_argument("--speed", type=float, default=200.0)
    ap.add_argument("--scan-rate", type=float, default=1000.0)
    ap.add_argument("--jitter", type=float, default=2e-5)
    ap.add_argument("--trials", type=int, default=2000)
    ap.add_argument("--draws", type=int, default=51, help="random layouts per part")
    ap.add_argument("--out", default="bench-results/conveyor")
    args = ap.parse_args(argv)
    try:
        parts = [(n, Part.resolve(n)) for n in args.parts.split(",") if n.strip()]
    except ValueError as exc:
        print(f"conveyor_demo: {exc}", file=sys.stderr)
        return 2
    timing = dict(speed=args.speed, scan_rate=args.scan_rate, jitter=args.jitter)
    layouts, readings, validation, record, ok = [], [], [], {}, True
    for name, part in parts:
        try:
            plan = plan_conveyor(part, args.direction, args.sigma, **timing)
        except ValueError as exc:
            print(f"conveyor_demo: {name}: {exc}", file=sys.stderr)
            return 2
        rows = {r["method"]: r for r in compare_conveyor(plan, draws=args.draws)}
        fewer = plan.count < rows["uniform"]["beams"] or not rows["uniform"]["reaches"]
        ok &= fewer and plan.count < rows["uniform-same-pitch"]["beams"]
        layouts.append(
            f"| {name} | {plan.count} ({_g(plan.gamma)}) | {rows['uniform']['beams']} "
            f"({_g(rows['uniform']['gamma'])}) | {rows['uniform-same-pitch']['beams']} "
            f"({_g(rows['uniform-same-pitch']['gamma'])}) | {_g(rows['skew']['gamma'])} | "
            f"{_g(rows['random']['gamma'])}, {rows['random']['beams_to_target']:g} |"
        )
        offs = [b["offset"] for b in plan.beams]
        entry_same = offsets_gamma(plan, offs, readings="entry")
        try:
            entry = plan_conveyor(
                part, args.direction, args.sigma, readings="entry",
                target_gamma=plan.target_gamma, **timing,
            )  # fmt: skip
            entry_beams = str(entry.count)
        except ValueError as exc:
            entry_beams = "unreachable" if "unreachable" in str(exc) else "unobservable"
        try:
            best = plan_conveyor(part, args.direction, args.sigma, readings="entry", **timing)
            entry_best = f"{_g(best.gamma_all)} ({best.count} beams for 1.1x)"
        except ValueError:
            entry_best = "unobservable"
        readings.append(
            f"| {name} | {_g(plan.target_gamma)} | {plan.count} | {_g(plan.gamma)} | "
            f"{_g(plan.gamma_all)} | {_g(entry_same)} | {entry_beams} | {entry_best} |"
        )
        v = validate_conveyor(plan, trials=args.trials, seed=0)
        ok &= v.violations == 0
        validation.append(
            f"| {name} | {v.trials} | {v.violations} | {_g(v.bound)} | {v.max_ratio:.3f} | "
            f"{v.max_reading_error:.4f} / {v.eps_used:.4f} |"
        )
        record[name] = {"plan": plan.to_dict(), "compare": rows, "validation": v.to_dict()}
    print(
        f"Belt {args.speed:g} mm/s, {args.scan_rate:g} Hz scans, jitter {args.jitter:g} s, "
        f"direction {args.direction:g} deg, sigma {args.sigma:g} mm; target 1.1 Gamma_all.\n"
    )
    print("Beams needed (Gamma), by layout:\n")
    print(
        "| part | planner | uniform grid, fewest | uniform grid, plan's pitch | "
        "skew (3 beams) | random (plan's count), beams to target |"
    )
    print("|---|---|---|---|---|---|")
    print("\n".join(layouts))
    print("\nEntry-and-exit readings against entry-only:\n")
    print(
        "| part | target Gamma | beams (entry+exit) | Gamma (entry+exit) | best Gamma "
        "(entry+exit) | Gamma, same beams, entry only | beams to target, entry only | "
        "best Gamma, entry only |"
    )
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(readings))
    print("\nValidation in pybullet (quantised, jittered scans):\n")
    print("| part | trials | violations | certified bound | max error / bound | "
          "max reading error / eps used |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    print("\n".join(validation))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "conveyor.json", record)
    print(f"\nwrote {out / 'conveyor.json'}; claims {'hold' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
