"""6-DOF plans of pybullet_data's mechanical parts, validated in pybullet (issue 14).

For each part: ``probe validate PART.stl`` exactly as a user runs it (sigma 0.5 mm, eps
0.025 mm, 2000 trials by default, uniform poses in the 6-D sigma-ball, uniform noise),
then every trial's error is derived again from ``trials.csv`` alone: the pose metric
``||(dx, dy, dz, R drx, R dry, R drz)||`` of the true and estimated columns, with R the
radius of the mesh in ``plan.json``; a violation is a re-derived error above the plan's
``gamma_certified``. The table and ``runs/validate_spatial/results.json`` report both
counts, which must agree.

    python scripts/validate_spatial.py                    # three parts, 2000 trials each
    python scripts/validate_spatial.py --trials 200 --parts diff_carrier
    python scripts/validate_spatial.py --plans plans/    # plans/diff_carrier.json, ...
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner.core.displacement import norm_values  # noqa: E402
from planner.spatial.strategy import SpatialStrategy  # noqa: E402
from probe_cli import main as probe  # noqa: E402
from sim.campaigns.records import read_block  # noqa: E402
from sim.campaigns.trial import POSE_COLUMNS  # noqa: E402

#: name -> (path under pybullet_data, extra `probe validate` options)
PARTS = {
    "diff_carrier": ("differential/diff_carrier.stl", ["--slivers", "keep"]),
    "diff_arm": ("differential/diff_arm.stl", ["--slivers", "keep"]),
    "fr12_h101": ("quadruped/microtaur/fr12_h101.stl", ["--units", "m"]),
    "plate": ("quadruped/microtaur/plate.stl", ["--units", "m"]),
    "channel": ("quadruped/microtaur/channel.stl", ["--units", "m"]),
}
DEFAULT_PARTS = ("diff_carrier", "fr12_h101", "plate")


def rederive(out: Path, trials: int) -> dict:
    """Errors and verdicts from ``trials.csv`` and ``plan.json`` alone."""
    s = SpatialStrategy.load(out / "plan.json")
    b = read_block(out / "trials.csv", limit=trials)
    names = POSE_COLUMNS[3]
    true = np.stack([b[f"{k}_true"] for k in names], axis=1)
    est = np.stack([b[f"{k}_est"] for k in names], axis=1)
    R = s.part.radius
    err = norm_values((est - true) * [1, 1, 1, R, R, R], s.norm)
    bound = s.gamma_certified
    return {
        "rows": int(len(b)),
        "violations_rederived": int((~(err <= bound)).sum()),
        "max_error_rederived": float(err.max()),
        "max_error_over_certified": float(err.max() / bound),
        "max_error_over_gamma": float(err.max() / s.gamma),
        "largest_gap_to_csv_error": float(np.abs(err - b["error"]).max()),
        # As the summary counts them: rows that read too few probes are unbounded only.
        "inconsistent": int((~b["consistent"] & (s.count - b["missing"] >= 6)).sum()),
    }


def run_part(name: str, args) -> dict:
    import pybullet_data

    rel, extra = PARTS[name]
    path = Path(pybullet_data.getDataPath()) / rel
    out = Path(args.out) / name
    stored = Path(args.plans) / f"{name}.json" if args.plans else None
    if stored is not None and stored.exists():
        # A stored plan of this part (probe plan ... --json): checked against the mesh.
        argv = ["validate", str(path), "--plan", str(stored)]
    else:
        argv = ["validate", str(path), *extra, "--sigma", "0.5mm", "--eps", "0.025mm"]
    argv += ["--trials", str(args.trials), "--workers", str(args.workers), "--out", str(out)]
    argv += ["--noise", args.noise, "--seed", str(args.seed), "--json", str(out / "cli.json")]
    t0 = time.perf_counter()
    code = probe(argv)
    summary = json.loads((out / "summary.json").read_text())
    row = {
        "part": name,
        "exit_code": code,
        "probes": summary["probes"],
        "gamma": summary["gamma"],
        "gamma_certified": summary["gamma_certified"],
        "units": SpatialStrategy.load(out / "plan.json").part.units,
        "trials": summary["trials"],
        "violations": summary["violations"],
        "max_certified_ratio": summary["max_certified_ratio"],
        "max_model_gap": summary["max_model_gap"],
        "mesh_note": summary["mesh_note"],
        "seconds": time.perf_counter() - t0,
    }
    row.update(rederive(out, args.trials))
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--parts", default=",".join(DEFAULT_PARTS), help=f"of {', '.join(PARTS)}")
    p.add_argument("--trials", type=int, default=2000)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--noise", default="uniform", choices=["uniform", "gaussian"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(ROOT / "runs" / "validate_spatial"))
    p.add_argument(
        "--plans", help="a directory of stored plans NAME.json to validate instead of planning"
    )
    args = p.parse_args(argv)
    names = [n.strip() for n in args.parts.split(",") if n.strip()]
    unknown = [n for n in names if n not in PARTS]
    if unknown:
        p.error(f"unknown part {unknown[0]!r}: one of {', '.join(PARTS)}")
    rows = [run_part(n, args) for n in names]
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(
        "| part | probes | Gamma | certified | trials | violations (summary / re-derived) "
        "| max error / certified | max error / Gamma |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        u = r["units"]
        if r["gamma_certified"] is None:  # no certificate: held to Gamma (exit code 3)
            r["gamma_certified"] = float("inf")
        print(
            f"| {r['part']} | {r['probes']} | {r['gamma']:.4g} {u} | "
            f"{r['gamma_certified']:.4g} {u} | {r['rows']} | {r['violations']} / "
            f"{r['violations_rederived']} | {r['max_error_over_certified']:.3f} | "
            f"{r['max_error_over_gamma']:.3f} |"
        )
    bad = any(r["violations"] or r["violations_rederived"] for r in rows)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
