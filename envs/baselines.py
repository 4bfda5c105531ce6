"""Baseline policies for both environments, and a seeded evaluation loop.

A policy is called as ``policy(env, obs, info) -> action`` after ``policy.reset(env)``
at the start of each episode; it may read the env's public attributes (the planner
baseline reads the episode's candidates, as a planner in a workcell would).

Examples
--------
>>> import gymnasium as gym, envs
>>> env = gym.make("ProbeTestbed/ProbePlacement-v0", parts=["l-bracket"])
>>> rows = evaluate(env, PlannerGreedyPolicy(), episodes=2, seed=0)
>>> all(r["success"] for r in rows)
True
"""

from __future__ import annotations

import numpy as np

from planner.cover import solve
from planner.displacement import gamma

__all__ = ["MaskedRandomPolicy", "PlannerGreedyPolicy", "evaluate"]


class MaskedRandomPolicy:
    """A uniformly random valid action (never an invalid or repeated one).

    In ActiveProbing it reads random probes and, once three are read, stops with
    probability 0.15 per step (so episodes vary in length, as a naive user's would).

    Parameters
    ----------
    seed : int
        Seed of the policy's own generator.
    """

    name = "random"

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def reset(self, env) -> None:
        pass

    def __call__(self, env, obs, info) -> int:
        mask = info["action_mask"].astype(bool)
        unwrapped = env.unwrapped
        if hasattr(unwrapped, "stop_action") and mask[:-1].any():
            mask = mask.copy()
            mask[-1] = False  # read something before stopping, as a naive user would
            if len(unwrapped.read) >= 3 and self.rng.random() < 0.15:
                return unwrapped.stop_action
        return int(self.rng.choice(np.flatnonzero(mask)))


class PlannerGreedyPolicy:
    """The planner's cover for the episode's target, taken in greedy order.

    At reset it plans a certified cover of the episode's candidates (method ``auto``)
    at the env's target; each step takes the unchosen cover member that lowers Gamma
    most. In ActiveProbing it reads the cover, then stops.
    """

    name = "planner-greedy"

    def reset(self, env) -> None:
        u = env.unwrapped
        ep = u.episode
        self.cover = [int(e) for e in solve(ep.problem, ep.target, "auto").elements]
        self.todo = list(self.cover)

    def __call__(self, env, obs, info) -> int:
        u = env.unwrapped
        ep = u.episode
        if not self.todo:
            return getattr(u, "stop_action", 0)
        # ProbePlacement keeps its choices in `selected`, ActiveProbing its in `read`.
        taken = list(u.selected if hasattr(u, "selected") else u.read)

        def after(j):
            g = gamma(ep.gradients[[*taken, j]], ep.problem.eps)
            return (g, j)

        pick = min(self.todo, key=after)
        self.todo.remove(pick)
        return pick


def evaluate(env, policy, episodes: int = 20, seed: int = 0) -> list[dict]:
    """Run seeded episodes; one row per episode.

    Rows hold ``return``, ``probes`` (used), ``success`` (placement: target reached),
    and ``gamma`` (placement) or ``error`` (active probing).
    """
    rows = []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        policy.reset(env)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(env, obs, info))
            total += reward
            done = terminated or truncated
        row = {"return": total, "probes": info["probes_used"], "part": info["part"]}
        if "target" in info:
            row.update(gamma=info["gamma"], success=bool(terminated), target=info["target"])
        else:
            row.update(error=info.get("error"), success=bool(info.get("consistent")))
        rows.append(row)
    return rows
