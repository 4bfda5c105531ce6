"""ProbePlacement: choose break-beam probes one at a time until Gamma reaches a target."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from envs.base import ProbeEnvBase
from envs.episode import (
    FEATURE_BOUND,
    FEATURES,
    LOG_GAMMA_CAP,
    draw_episode,
    log_gamma,
)
from envs.rendering import render_frame
from planner.displacement import gamma

__all__ = ["ProbePlacementEnv"]


class ProbePlacementEnv(ProbeEnvBase):
    """Place probes on a part until the worst-case pose error Gamma meets a target.

    ## Description
    Each episode draws a part (built-ins, seeded random polygons, or the user's parts)
    and its valid candidate probes (planner.probes), padded to ``max_candidates``. The
    agent adds one candidate per step. Gamma(S) of the chosen probes is the worst-case
    pose error they allow; the episode succeeds when it reaches
    ``(1 + tolerance) * Gamma_all``, the all-candidate optimum relaxed by the tolerance.
    The planner's cover for the same target is the reference count.

    ## Action Space
    ``Discrete(max_candidates)``: the index of a candidate. Padded, invalid or already
    chosen indices are masked: ``info["action_mask"]`` (int8) and ``action_masks()``.

    ## Observation Space
    A non-nested ``Dict`` (SB3's ``MultiInputPolicy`` accepts it):

    - ``"candidates"``: ``Box(max_candidates * 9,)`` float32, row-major (reshape to
      ``(max_candidates, 9)``; flat, as SB3's policies expect), per candidate: weighted
      gradient g (3), contact point and outward normal in the centroid frame scaled by
      the part radius (2 + 2), selected flag, valid flag (0 for padding).
    - ``"global"``: ``Box(3)`` float32: ``log(Gamma / Gamma_all)`` now (clipped to
      [0, 10]; 10 while Gamma is infinite), ``log(target / Gamma_all)``, probes used
      over the budget.

    ## Rewards
    Each valid step: the drop in clipped ``log Gamma`` minus ``probe_cost``. An invalid
    or repeated action changes nothing and earns ``invalid_penalty`` (default -1).

    ## Starting State
    No probe chosen; ``log Gamma`` at its cap.

    ## Episode End
    Terminated when Gamma <= target. Truncated when ``budget`` probes are chosen, or
    after ``2 * budget`` steps (invalid actions included).

    ## Arguments
    ``parts`` (sequence of built-in names, file paths, Part objects, or "random"),
    ``max_candidates=64``, ``sigma=0.3``, ``eps=0.025``, ``tolerance=0.1``,
    ``probe_cost=0.05``, ``budget=12``, ``invalid_penalty=-1.0``, ``render_mode``
    (None or "rgb_array"). ``reset(options={"part": ...})`` fixes the next part.
    """

    def __init__(
        self,
        parts: Sequence | None = None,
        max_candidates: int = 64,
        sigma: float = 0.3,
        eps: float = 0.025,
        tolerance: float = 0.1,
        probe_cost: float = 0.05,
        budget: int = 12,
        invalid_penalty: float = -1.0,
        render_mode: str | None = None,
    ):
        super().__init__(
            parts, max_candidates, sigma, eps, probe_cost, budget, invalid_penalty, render_mode
        )
        self.tolerance = float(tolerance)
        self.action_space = spaces.Discrete(self.max_candidates)
        self.observation_space = spaces.Dict(
            {
                "candidates": spaces.Box(
                    -FEATURE_BOUND, FEATURE_BOUND, (self.max_candidates * FEATURES,), np.float32
                ),
                "global": spaces.Box(
                    np.array([0.0, 0.0, 0.0], np.float32),
                    np.array([LOG_GAMMA_CAP, LOG_GAMMA_CAP, 1.0], np.float32),
                    dtype=np.float32,
                ),
            }
        )
        self.selected: list[int] = []
        self._steps = 0
        self._log_gamma = LOG_GAMMA_CAP
        self._gamma = float("inf")

    # -- helpers -----------------------------------------------------------------------
    def action_masks(self) -> np.ndarray:
        """Valid, not yet chosen candidates (bool), as sb3-contrib's MaskablePPO asks."""
        mask = np.zeros(self.max_candidates, bool)
        if self.episode is not None:
            mask[: self.episode.n] = True
            mask[self.selected] = False
        return mask

    def _obs(self) -> dict:
        ep = self.episode
        cand = ep.features.copy()
        cand[self.selected, 7] = 1.0
        glob = np.array(
            [
                self._log_gamma,
                min(np.log(ep.target / ep.problem.gamma_all), LOG_GAMMA_CAP),
                len(self.selected) / self.budget,
            ],
            np.float32,
        )
        return {"candidates": cand.ravel(), "global": glob}

    def _info(self) -> dict:
        ep = self.episode
        return {
            "action_mask": self.action_masks().astype(np.int8),
            "gamma": self._gamma,
            "target": ep.target,
            "gamma_all": ep.problem.gamma_all,
            "probes_used": len(self.selected),
            "part": ep.part.name,
            "candidates": ep.n,
        }

    # -- gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        parts = [options["part"]] if options and "part" in options else self.parts
        self.episode = draw_episode(
            self.np_random, parts, self.max_candidates, self.sigma, self.eps, self.tolerance
        )
        self.selected = []
        self._steps = 0
        self._gamma = float("inf")
        self._log_gamma = LOG_GAMMA_CAP
        return self._obs(), self._info()

    def step(self, action):
        if self.episode is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        self._steps += 1
        ep = self.episode
        if not (0 <= a < ep.n) or a in self.selected:
            reward = self.invalid_penalty
            terminated = False
        else:
            self.selected.append(a)
            self._gamma = gamma(ep.gradients[self.selected], self.eps)
            new_log = log_gamma(self._gamma, ep.problem.gamma_all)
            reward = (self._log_gamma - new_log) - self.probe_cost
            self._log_gamma = new_log
            terminated = self._gamma <= ep.target * (1 + 1e-9)
        truncated = not terminated and (
            len(self.selected) >= self.budget or self._steps >= 2 * self.budget
        )
        return self._obs(), float(reward), bool(terminated), bool(truncated), self._info()

    def render(self):
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        ep = self.episode
        idx = ep.index
        chosen = idx[self.selected] if self.selected else np.zeros(0, int)
        title = (
            f"{ep.part.name}: {len(self.selected)} probes, "
            f"Gamma {self._gamma:.3g} (target {ep.target:.3g})"
        )
        return render_frame(ep.part, ep.cands, idx, chosen, title)

    def close(self):
        self.episode = None
