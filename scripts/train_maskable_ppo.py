"""Train MaskablePPO (sb3-contrib) on ProbePlacement on the CPU and compare with the baselines.

Needs the rl extra: pip install -e '.[rl]' (PyTorch, stable-baselines3, sb3-contrib).
Trains for --timesteps on a fixed set of parts, then evaluates the trained agent, the
planner-greedy and the masked random baselines on the same seeded episodes.

Usage: python scripts/train_maskable_ppo.py [--timesteps 50000] [--episodes 50] [--out DIR]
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
from envs.baselines import MaskedRandomPolicy, PlannerGreedyPolicy, evaluate  # noqa: E402

PARTS = ["l-bracket", "star", "t-slot", "gear:12", "triangle"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=int, default=50_000)
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/maskable_ppo")
    args = ap.parse_args(argv)
    try:
        from sb3_contrib import MaskablePPO
        from sb3_contrib.common.wrappers import ActionMasker
    except ImportError:
        print(
            "train_maskable_ppo: error: needs the rl extra: pip install -e '.[rl]'", file=sys.stderr
        )
        return 2

    def make():
        env = gym.make(envs.ENV_IDS[0], parts=PARTS)
        # Gymnasium 1.x wrappers forward no attributes: give MaskablePPO the mask directly.
        return ActionMasker(env, lambda e: e.unwrapped.action_masks())

    env = make()
    model = MaskablePPO(
        "MultiInputPolicy",
        env,
        seed=args.seed,
        verbose=0,
        n_steps=1024,
        batch_size=256,
        learning_rate=3e-4,
        gamma=0.99,
        device="cpu",
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    train_s = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model")

    class Agent:
        name = "maskable-ppo"

        def reset(self, env):
            pass

        def __call__(self, env, obs, info):
            action, _ = model.predict(
                obs, action_masks=env.unwrapped.action_masks(), deterministic=True
            )
            return int(action)

    eval_env = gym.make(envs.ENV_IDS[0], parts=PARTS)
    table = []
    for policy in (Agent(), PlannerGreedyPolicy(), MaskedRandomPolicy(args.seed)):
        rows = evaluate(eval_env, policy, args.episodes, seed=10_000 + args.seed)
        table.append(
            {
                "policy": policy.name,
                "return": float(np.mean([r["return"] for r in rows])),
                "probes": float(np.mean([r["probes"] for r in rows])),
                "success": float(np.mean([r["success"] for r in rows])),
                "gamma/target": float(np.median([r["gamma"] / r["target"] for r in rows])),
            }
        )
    print(f"trained {args.timesteps} steps in {train_s:.0f} s on the CPU")
    print_table(table, ["policy", "return", "probes", "success", "gamma/target"])
    write_json(
        out / "results.json", {"timesteps": args.timesteps, "train_s": train_s, "table": table}
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
