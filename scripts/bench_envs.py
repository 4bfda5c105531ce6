"""Step throughput of each environment (steps/s, resets included), with masked random actions.

Usage: python scripts/bench_envs.py [--steps 3000] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_json  # noqa: E402

import envs  # noqa: E402,F401


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--out", default="bench-results/bench_envs.json")
    args = ap.parse_args(argv)
    rows = []
    for env_id in envs.ENV_IDS:
        for parts in (["l-bracket"], None):
            env = gym.make(env_id, parts=parts)
            rng = np.random.default_rng(0)
            obs, info = env.reset(seed=0)
            episodes = 1
            t0 = time.perf_counter()
            for _ in range(args.steps):
                mask = info["action_mask"]
                obs, r, term, trunc, info = env.step(int(rng.choice(np.flatnonzero(mask))))
                if term or trunc:
                    obs, info = env.reset()
                    episodes += 1
            rate = args.steps / (time.perf_counter() - t0)
            rows.append(
                {
                    "env": env_id.split("/")[1],
                    "parts": "l-bracket" if parts else "default mix",
                    "steps_per_s": rate,
                    "episodes": episodes,
                }
            )
            env.close()
    print_table(rows, ["env", "parts", "steps_per_s", "episodes"])
    write_json(args.out, {"steps": args.steps, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
