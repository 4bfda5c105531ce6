"""Evaluate the baseline policies on both environments over seeded episodes.

Prints, per env and policy: mean return, mean probes used, and Gamma reached over the
target (placement) or the pose error (active probing); with --planner-count, also the
planner's own count for comparison. Writes JSON.

Usage: python scripts/evaluate_agents.py [--episodes 50] [--seed 0] [--out PATH]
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
    ap.add_argument("--out", default="bench-results/evaluate_agents.json")
    args = ap.parse_args(argv)
    table, raw = [], {}
    for env_id in envs.ENV_IDS:
        env = gym.make(env_id)
        for policy in (PlannerGreedyPolicy(), MaskedRandomPolicy(args.seed)):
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
        args.out, {"episodes": args.episodes, "seed": args.seed, "table": table, "rows": raw}
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
