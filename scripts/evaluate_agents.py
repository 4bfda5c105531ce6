"""Evaluate the baseline policies on every environment over seeded episodes.

Prints, per env and policy: mean return, mean probes used, success, and Gamma reached
over the target (placement) or the median pose error (active probing). The planner's
cover is ``--method`` (auto) on the planar envs and ``--spatial-method`` (greedy) on the
spatial ones: bg and auto take ~20 s on the tetrahedron, whose cover is all 12
candidates. Writes JSON.

Usage: python scripts/evaluate_agents.py [--episodes 50] [--seed 0] [--method auto]
       [--spatial-method greedy] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_json  # noqa: E402

import envs  # noqa: E402,F401  (registers the environments)
from envs.baselines import MaskedRandomPolicy, PlannerGreedyPolicy, evaluate  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--method", default="auto", help="the planar envs' cover method")
    ap.add_argument("--spatial-method", default="greedy", help="the spatial envs' cover method")
    ap.add_argument("--out", default="bench-results/evaluate_agents.json")
    args = ap.parse_args(argv)
    table, raw = [], {}
    for env_id in envs.ENV_IDS:
        env = gym.make(env_id)
        method = args.spatial_method if env_id in envs.SPATIAL_ENV_IDS else args.method
        for policy in (PlannerGreedyPolicy(method), MaskedRandomPolicy(args.seed)):
            rows = evaluate(env, policy, args.episodes, args.seed)
            raw[f"{env_id}|{policy.name}"] = rows
            entry = {
                "env": env_id.split("/")[1],
                "policy": policy.name,
                "return": float(np.mean([r["return"] for r in rows])),
                "probes": float(np.mean([r["probes"] for r in rows])),
                "success": float(np.mean([r["success"] for r in rows])),
            }
            if "gamma" in rows[0]:
                ratios = [r["gamma"] / r["target"] for r in rows]
                entry["gamma/target"] = float(np.median(ratios))
            else:
                entry["error"] = float(np.median([r["error"] for r in rows]))
            table.append(entry)
        env.close()
    print_table(table, ["env", "policy", "return", "probes", "success", "gamma/target", "error"])
    write_json(
        args.out,
        {
            "episodes": args.episodes,
            "seed": args.seed,
            "methods": {"planar": args.method, "spatial": args.spatial_method},
            "table": table,
            "rows": raw,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
