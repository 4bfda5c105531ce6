"""ActiveProbing: read noisy break-beams one at a time at a hidden pose, then stop."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from envs.base import ProbeEnvBase
from envs.episode import (
    FEATURE_BOUND,
    FEATURES,
    draw_episode,
    log_gamma,
)
from envs.rendering import render_frame
from planner.displacement import gamma
from planner.estimate import ReadingModel, estimate, pose_error
from planner.raycast import sample_ball

__all__ = ["ActiveProbingEnv"]


class ActiveProbingEnv(ProbeEnvBase):
    """Localize a part by choosing which break-beam to read next, then stopping.

    ## Description
    Each episode draws a part and its valid candidate probes (as ProbePlacement does)
    and a hidden true pose uniform in the sigma-ball. The part sits at that pose in a
    headless pybullet scene; each action reads one candidate's beam there (ray test,
    uniform noise within eps, the simulation's beams). A stop action ends the episode
    and the pose is estimated from the readings with the simulation's estimator.

    ## Action Space
    ``Discrete(max_candidates + 1)``: read candidate ``a``, or stop (the last action).
    Padded and already read candidates are masked (``info["action_mask"]`` int8,
    ``action_masks()``); stop is always allowed.

    ## Observation Space
    A non-nested ``Dict``:

    - ``"candidates"``: ``Box(max_candidates * 10,)`` float32, row-major: the 9 ProbePlacement
      features (the selected flag marks read probes) and the reading's offset from
      its nominal value in units of sigma (0 where unread).
    - ``"global"``: ``Box(5)`` float32: ``log(Gamma / Gamma_all)`` of the probes read
      (clipped to [0, 10]), probes used over the budget, and the current estimate
      (x, y, R theta) over sigma (zero until three probes are read).

    ## Rewards
    ``-probe_cost`` per reading; at the end ``-error / Gamma_all``, with the weighted
    pose error of the final estimate (of the nominal pose if fewer than 3 readings).
    An invalid or repeated action earns ``invalid_penalty`` and changes nothing.

    ## Starting State
    No reading taken; the true pose hidden (``info["true_pose"]`` reveals it).

    ## Episode End
    Terminated by the stop action. Truncated when ``budget`` readings are taken or
    after ``2 * budget`` steps; the final reward is paid either way.

    ## Arguments
    ``parts``, ``max_candidates=64``, ``sigma=0.3``, ``eps=0.025``, ``probe_cost=0.05``,
    ``budget=12``, ``invalid_penalty=-1.0``, ``render_mode`` (None or "rgb_array").
    """

    def __init__(
        self,
        parts: Sequence | None = None,
        max_candidates: int = 64,
        sigma: float = 0.3,
        eps: float = 0.025,
        probe_cost: float = 0.05,
        budget: int = 12,
        invalid_penalty: float = -1.0,
        render_mode: str | None = None,
    ):
        super().__init__(
            parts, max_candidates, sigma, eps, probe_cost, budget, invalid_penalty, render_mode
        )
        self.stop_action = self.max_candidates
        self.action_space = spaces.Discrete(self.max_candidates + 1)
        self.observation_space = spaces.Dict(
            {
                "candidates": spaces.Box(
                    -FEATURE_BOUND,
                    FEATURE_BOUND,
                    (self.max_candidates * (FEATURES + 1),),
                    np.float32,
                ),
                "global": spaces.Box(-FEATURE_BOUND, FEATURE_BOUND, (5,), np.float32),
            }
        )
        self._scene = None
        self._scene_part = None

    # -- helpers -----------------------------------------------------------------------
    def action_masks(self) -> np.ndarray:
        """Unread valid candidates, and stop (bool)."""
        mask = np.zeros(self.max_candidates + 1, bool)
        mask[-1] = True
        if self.episode is not None:
            mask[: self.episode.n] = True
            mask[self.read] = False
        return mask

    def _scene_for(self, part):
        from sim.scene import Scene

        # Episodes redraw Part objects; the same outline keeps its scene.
        key = (part.name, part.vertices.tobytes())
        if self._scene is None or self._scene_part != key:
            if self._scene is not None:
                self._scene.close()
            self._scene = Scene(part)
            self._scene_part = key
        return self._scene

    def _estimate(self):
        ep = self.episode
        if len(self.read) < 3:
            return np.zeros(3), None
        idx = ep.index[self.read]
        c = ep.cands
        model = ReadingModel(ep.part, c.starts[idx], c.directions[idx], c.edges[idx])
        est = estimate(model, np.array(self.readings), self.eps)
        return est.pose, est

    def _obs(self) -> dict:
        ep = self.episode
        cand = np.zeros((self.max_candidates, FEATURES + 1), np.float32)
        cand[:, :FEATURES] = ep.features
        cand[self.read, 7] = 1.0
        nominal = ep.cands.nominal_readings[ep.index[self.read]] if self.read else []
        cand[self.read, FEATURES] = (np.array(self.readings) - nominal) / self.sigma
        g = gamma(ep.gradients[self.read], self.eps) if self.read else float("inf")
        w = self._pose_est * np.array([1.0, 1.0, ep.part.radius]) / self.sigma
        glob = np.array(
            [log_gamma(g, ep.problem.gamma_all), len(self.read) / self.budget, *w], np.float32
        )
        return {"candidates": cand.ravel(), "global": glob}

    def _info(self) -> dict:
        return {
            "action_mask": self.action_masks().astype(np.int8),
            "true_pose": self._pose_true.copy(),
            "estimated_pose": self._pose_est.copy(),
            "probes_used": len(self.read),
            "part": self.episode.part.name,
        }

    # -- gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        parts = [options["part"]] if options and "part" in options else self.parts
        self.episode = draw_episode(
            self.np_random, parts, self.max_candidates, self.sigma, self.eps, 0.1
        )
        part = self.episode.part
        self._pose_true = sample_ball(self.np_random, 1, self.sigma, part.radius)[0]
        self._scene_for(part).set_pose(self._pose_true)
        self.read: list[int] = []
        self.readings: list[float] = []
        self._pose_est = np.zeros(3)
        self._steps = 0
        return self._obs(), self._info()

    def _final_reward(self, info: dict) -> float:
        ep = self.episode
        pose, est = self._estimate()
        self._pose_est = pose
        err = pose_error(pose, self._pose_true, ep.part.radius)
        info.update(
            estimated_pose=pose.copy(),
            error=err,
            consistent=None if est is None else est.consistent,
            gamma=float("inf") if est is None else est.gamma,
        )
        return -err / ep.problem.gamma_all

    def step(self, action):
        if self.episode is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        self._steps += 1
        ep = self.episode
        terminated = a == self.stop_action
        reward = 0.0
        if not terminated:
            if not (0 <= a < ep.n) or a in self.read:
                reward = self.invalid_penalty
            else:
                j = ep.index[a]
                c = ep.cands
                from sim.beams import Beams, NoiseModel

                beam = Beams(
                    c.starts[j][None],
                    c.directions[j][None],
                    c.nominal_readings[j] + 2 * ep.part.radius,
                )
                clean = beam.read(self._scene)
                r = NoiseModel(self.eps).apply(clean, self.np_random)[0]
                self.read.append(a)
                self.readings.append(float(r))
                reward = -self.probe_cost
                if len(self.read) >= 3:
                    self._pose_est = self._estimate()[0]
        truncated = not terminated and (
            len(self.read) >= self.budget or self._steps >= 2 * self.budget
        )
        info = self._info()
        if terminated or truncated:
            reward += self._final_reward(info)
        return self._obs(), float(reward), bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        ep = self.episode
        chosen = ep.index[self.read] if self.read else np.zeros(0, int)
        title = f"{ep.part.name}: {len(self.read)} readings"
        moved = ep.part.__class__(ep.part.transformed(self._pose_true), name=ep.part.name)
        return render_frame(moved, ep.cands, ep.index, chosen, title, readings=self.readings)

    def close(self):
        if self._scene is not None:
            self._scene.close()
            self._scene = None
            self._scene_part = None
