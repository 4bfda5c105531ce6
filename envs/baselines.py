"""Baseline policies for the environments (planar and spatial), and a seeded evaluation loop.

A policy is called as ``policy(env, obs, info) -> action`` after ``policy.reset(env)``
at the start of each episode; it may read the env's public attributes: ``episode``
(the part and its candidates, as a planner in a workcell would see them), ``chosen``
(the candidates taken so far) and ``stop_action`` (None where the env has no stop).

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

from envs.conveyor_episode import ConveyorEpisode
from planner.conveyor.cover import solve_with_conflicts
from planner.core.displacement import gamma
from planner.cover import solve

__all__ = [
    "MaskedRandomPolicy",
    "PlannerGreedyPolicy",
    "ConveyorGreedyPolicy",
    "evaluate",
    "STOP_PROBABILITY",
]

#: The random policy's chance per step of stopping once it has a pose's readings (3, or 6).
STOP_PROBABILITY = 0.15


class MaskedRandomPolicy:
    """A uniformly random valid action (never an invalid or repeated one).

    In ActiveProbing it reads random probes and, once three are read (six in
    SpatialActiveProbing), stops with probability ``STOP_PROBABILITY`` per step (so
    episodes vary in length, as a naive user's would).

    Parameters
    ----------
    seed : int
        Seed of the policy's own generator.

    Examples
    --------
    In ProbePlacement the random policy takes valid candidates until Gamma reaches
    the target; in ActiveProbing it reads at least three beams before it may stop:

    >>> from envs.active import ActiveProbingEnv
    >>> from envs.placement import ProbePlacementEnv
    >>> rows = evaluate(ProbePlacementEnv(parts=["triangle"]), MaskedRandomPolicy(0), 2, seed=0)
    >>> [(r["success"], r["gamma"] <= r["target"]) for r in rows]
    [(True, True), (True, True)]
    >>> rows = evaluate(ActiveProbingEnv(parts=["triangle"]), MaskedRandomPolicy(0), 2, seed=0)
    >>> all(r["probes"] >= 3 and r["error"] >= 0.0 for r in rows)
    True
    """

    name = "random"

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def reset(self, env) -> None:
        """Nothing to plan: the policy keeps only its generator."""

    def __call__(self, env, obs, info) -> int:
        """A random unmasked action (stop only once a pose is determined, at random)."""
        mask = info["action_mask"].astype(bool)
        u = env.unwrapped
        if u.stop_action is not None and mask[:-1].any():
            mask = mask.copy()
            mask[u.stop_action] = False  # read something before stopping, as a naive user would
            # Once the readings can fix a pose: 3 in the plane, 6 in space.
            if len(u.chosen) >= u.kind.pose_dim and self.rng.random() < STOP_PROBABILITY:
                return u.stop_action
        return int(self.rng.choice(np.flatnonzero(mask)))


class PlannerGreedyPolicy:
    """The planner's cover for the episode's target, taken in greedy order.

    At reset it plans a certified cover of the episode's candidates (``method``, auto
    by default)
    at the env's target; each step takes the unchosen cover member that lowers Gamma
    most. In ActiveProbing it reads the cover, then stops. In ConveyorPlacement the
    members are beams, and it plays :class:`ConveyorGreedyPolicy`'s cover.

    Parameters
    ----------
    method : str
        The cover method (:func:`planner.cover.solve`); ``"bg"`` is seeded, so its
        count does not depend on the machine's load.

    Examples
    --------
    The policy takes exactly the cover it planned at reset, and reaches the target:

    >>> from envs.placement import ProbePlacementEnv
    >>> env = ProbePlacementEnv(parts=["triangle"])
    >>> policy = PlannerGreedyPolicy(method="bg")
    >>> row = evaluate(env, policy, episodes=1, seed=0)[0]
    >>> taken = sorted(env.unwrapped.chosen)
    >>> row["success"], row["probes"] == len(policy.cover), taken == sorted(policy.cover)
    (True, True, True)
    """

    name = "planner-greedy"

    def __init__(self, method: str = "auto") -> None:
        # "auto" gives its exact MILP a time budget, so its count can depend on the
        # machine's load; "bg" (seeded) is the same on every machine.
        self.method = method

    def reset(self, env) -> None:
        """Plan the cover of the episode ``env`` has just drawn."""
        ep = env.unwrapped.episode
        if isinstance(ep, ConveyorEpisode):
            # As plan_conveyor does: without spacing cliques this is solve(..., method).
            result = solve_with_conflicts(ep.problem, ep.target, ep.cliques, self.method)
        else:
            result = solve(ep.problem, ep.target, self.method)
        self.cover = [int(e) for e in result.elements]
        self.todo = list(self.cover)

    def __call__(self, env, obs, info) -> int:
        """The remaining cover member that lowers Gamma most, or stop when none remain."""
        u = env.unwrapped
        ep = u.episode
        if not self.todo:
            # Only ActiveProbing outlives the cover (the placements end at the target).
            return u.stop_action if u.stop_action is not None else 0
        taken = u.chosen
        if isinstance(ep, ConveyorEpisode):

            def rows(members):  # a beam brings all its readings
                return ep.problem.G[ep.readings_of(members)]
        else:

            def rows(members):
                return ep.gradients[members]

        pick = min(self.todo, key=lambda j: (gamma(rows([*taken, j]), ep.problem.eps), j))
        self.todo.remove(pick)
        return pick


class ConveyorGreedyPolicy(PlannerGreedyPolicy):
    """The planner's conveyor cover for the episode's target, taken in greedy order.

    At reset it plans the cover of the episode's candidate beams as
    :func:`planner.conveyor.plan.plan_conveyor` does
    (:func:`planner.conveyor.cover.solve_with_conflicts`, method ``auto``, with the
    episode's spacing cliques) and keeps it in ``cover``; each step takes the unchosen
    cover beam that lowers Gamma of the chosen readings most. It is
    :class:`PlannerGreedyPolicy` under the conveyor's name.

    Raises
    ------
    PlanError
        At reset, when the target is unreachable under the episode's spacing.

    Examples
    --------
    >>> from envs.conveyor import ConveyorPlacementEnv
    >>> env = ConveyorPlacementEnv(parts=["star"], direction_deg=20.0)
    >>> policy = ConveyorGreedyPolicy()
    >>> row = evaluate(env, policy, episodes=1, seed=0)[0]
    >>> row["success"], row["probes"] == len(policy.cover)
    (True, True)
    """

    name = "conveyor-greedy"


def evaluate(env, policy, episodes: int = 20, seed: int = 0) -> list[dict]:
    """Run seeded episodes; one row per episode.

    Rows hold ``return``, ``probes`` (used), ``success`` (placement: target reached),
    and ``gamma`` (placement) or ``error`` (active probing).

    Parameters
    ----------
    env : gymnasium.Env
        One of the probe environments (or a ``gym.make`` wrapper of one).
    policy : callable
        ``policy(env, obs, info) -> action``, with ``policy.reset(env)``.
    episodes : int
    seed : int
        Episode ``i`` is ``env.reset(seed=seed + i)``: the same rows on every run.

    Returns
    -------
    list of dict
        Also ``part``, and ``target`` in the placement environments.

    Examples
    --------
    >>> from envs.active import ActiveProbingEnv
    >>> env = ActiveProbingEnv(parts=["triangle"])
    >>> a = evaluate(env, PlannerGreedyPolicy(method="bg"), episodes=2, seed=3)
    >>> b = evaluate(env, PlannerGreedyPolicy(method="bg"), episodes=2, seed=3)
    >>> a == b, sorted(a[0])
    (True, ['error', 'part', 'probes', 'return', 'success'])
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
