"""Step throughput of each environment (steps/s, resets included), with masked random actions.

Planar and spatial envs alike run on the l-bracket (a polygon, or the 3-D built-in of
that name) and on their default mix of parts; ``--mesh FILE`` adds a row per spatial env
on a mesh file (candidates are found once, at the first reset, and timed apart). Each
env is reset once before timing, so the per-part candidate cache is warm, as in any
training run; the first reset's time is reported beside the rate.

Usage: python scripts/bench_envs.py [--steps 3000] [--spatial-steps 600] [--mesh FILE]
       [--mesh-units mm] [--out PATH]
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
from planner.spatial.mesh import Mesh  # noqa: E402


def _rate(env, steps: int) -> tuple[float, int, float]:
    """(steps/s, episodes, first reset in s) of masked random actions."""
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    obs, info = env.reset(seed=0)
    first = time.perf_counter() - t0
    episodes = 1
    t0 = time.perf_counter()
    for _ in range(steps):
        mask = info["action_mask"]
        obs, r, term, trunc, info = env.step(int(rng.choice(np.flatnonzero(mask))))
        if term or trunc:
            obs, info = env.reset()
            episodes += 1
    return steps / (time.perf_counter() - t0), episodes, first


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="steps per planar env")
    ap.add_argument("--spatial-steps", type=int, default=600, help="steps per spatial env")
    ap.add_argument("--mesh", help="a mesh file to time the spatial envs on as well")
    ap.add_argument("--mesh-units", default=None, help="the mesh file's units (e.g. m)")
    ap.add_argument("--out", default="bench-results/bench_envs.json")
    args = ap.parse_args(argv)
    cases = [(env_id, ["l-bracket"], "l-bracket") for env_id in envs.ENV_IDS]
    cases += [(env_id, None, "default mix") for env_id in envs.ENV_IDS]
    if args.mesh:
        mesh = Mesh.from_file(args.mesh, units=args.mesh_units, slivers="keep")
        if mesh.units != "mm":
            mesh = mesh.converted("mm")
        label = f"{mesh.name} ({mesh.n_faces} faces)"
        cases += [(env_id, [mesh], label) for env_id in envs.SPATIAL_ENV_IDS]
    rows = []
    for env_id, parts, label in cases:
        spatial = env_id in envs.SPATIAL_ENV_IDS
        env = gym.make(env_id, parts=parts)
        rate, episodes, first = _rate(env, args.spatial_steps if spatial else args.steps)
        rows.append(
            {
                "env": env_id.split("/")[1],
                "parts": label,
                "steps_per_s": rate,
                "episodes": episodes,
                "first_reset_s": first,
            }
        )
        env.close()
    print_table(rows, ["env", "parts", "steps_per_s", "episodes", "first_reset_s"])
    write_json(args.out, {"steps": args.steps, "spatial_steps": args.spatial_steps, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
