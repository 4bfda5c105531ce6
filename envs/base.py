"""The constructor state both environments share."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym

from envs.episode import DEFAULT_PARTS, Episode, check_arguments

__all__ = ["ProbeEnvBase"]


class ProbeEnvBase(gym.Env):
    """Arguments, checks and rendering metadata common to the probe environments."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        parts: Sequence | None,
        max_candidates: int,
        sigma: float,
        eps: float,
        probe_cost: float,
        budget: int,
        invalid_penalty: float,
        render_mode: str | None,
    ):
        check_arguments(render_mode, self.metadata, max_candidates, budget, sigma, eps)
        self.parts = list(parts) if parts else list(DEFAULT_PARTS)
        self.max_candidates = int(max_candidates)
        self.sigma, self.eps = float(sigma), float(eps)
        self.probe_cost = float(probe_cost)
        self.budget = int(budget)
        self.invalid_penalty = float(invalid_penalty)
        self.render_mode = render_mode
        self.episode: Episode | None = None
