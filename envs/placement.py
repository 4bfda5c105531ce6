"""ProbePlacement: choose break-beam probes one at a time until Gamma reaches a target."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from envs.base import ProbeEnvBase
from envs.checks import check_real
from envs.episode import (
    DEFAULT_ENV_SIGMA,
    FEATURE_BOUND,
    LOG_GAMMA_CAP,
    log_gamma,
)
from envs.rendering import render_frame
from planner.core.displacement import gamma
from planner.defaults import DEFAULT_EPS, DEFAULT_TOLERANCE

__all__ = ["ProbePlacementEnv"]

# Gamma is compared with the target up to this relative rounding slack.
TARGET_RTOL = 1e-9


class ProbePlacementEnv(ProbeEnvBase):
    """Place probes on a part until the worst-case pose error Gamma meets a target.

    ## Description
    Each episode draws a part (built-ins, seeded random polygons, or the user's parts)
    and its valid candidate probes (planner.planar.probes), padded to ``max_candidates``. The
    agent adds one candidate per step. Gamma(S) of the chosen probes is the worst-case
    pose error they allow; the episode succeeds when it reaches
    ``(1 + tolerance) * Gamma_all``, the all-candidate optimum relaxed by the tolerance.
    The planner's cover for the same target is the reference count.

    ## Action Space
    ``Discrete(max_candidates)``: the index of a candidate. Padded, invalid or already
    chosen indices are masked: ``info["action_mask"]`` (int8) and ``action_masks()``.
    Anything that is not an integer of the action space (a float, a string, a bool)
    raises ``EnvArgumentError``.

    ## Observation Space
    A non-nested ``Dict`` (SB3's ``MultiInputPolicy`` accepts it):

    - ``"candidates"``: ``Box(-10, 10, (max_candidates * 9,))`` float32, row-major
      (reshape to ``(max_candidates, 9)``; flat, as SB3's policies expect), per
      candidate: weighted gradient g (3), contact point and outward normal in the
      centroid frame scaled by the part radius (2 + 2), selected flag, valid flag (0 for
      padding); clipped to the Box (oblique probes can have large gradients).
    - ``"global"``: ``Box(3)`` float32: ``log(Gamma / Gamma_all)`` now (in [0, 10]; 10
      while Gamma is infinite), ``log(target / Gamma_all)`` (in [0, 10]), probes used
      over the budget (in [0, 1]).

    ## Rewards
    Each valid step: the drop in clipped ``log Gamma`` minus ``probe_cost``. A padded
    or repeated candidate changes nothing and earns ``invalid_penalty`` (default -1).

    ## Starting State
    No probe chosen; ``log Gamma`` at its cap.

    ## Episode End
    Terminated when Gamma <= target. Truncated when ``budget`` probes are chosen, or
    after ``2 * budget`` steps (invalid actions included). ``step()`` after the end,
    before ``reset()`` or after ``close()`` raises ``ResetNeeded`` (a ``RuntimeError``).

    ## Arguments
    ``parts`` (sequence of built-in names, file paths, Part objects, or "random"),
    ``max_candidates=64``, ``sigma=0.3``, ``eps=0.025``, ``tolerance=0.1`` (>= 0),
    ``probe_cost=0.05`` (>= 0), ``budget=12``, ``invalid_penalty=-1.0`` (<= 0),
    ``render_mode`` (None or "rgb_array"). Arguments out of range raise
    ``EnvArgumentError`` (a ``ValueError``). ``reset(options={"part": ...})`` fixes the
    next part.

    ## Version History
    - v0: initial release. Stepping after the end raises, and arguments and actions
      are checked.

    Examples
    --------
    >>> env = ProbePlacementEnv(parts=["triangle"])
    >>> obs, info = env.reset(seed=0)
    >>> obs["candidates"].shape, env.observation_space.contains(obs)
    ((576,), True)
    >>> obs, reward, terminated, truncated, info = env.step(0)
    >>> env.chosen, info["probes_used"]
    ([0], 1)
    >>> env.step(2.0)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: action must be an integer in [0, 64), got 2.0
    >>> ProbePlacementEnv(tolerance=-0.5)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: tolerance must be a finite number >= 0, got -0.5
    """

    def __init__(
        self,
        parts: Sequence | None = None,
        max_candidates: int = 64,
        sigma: float = DEFAULT_ENV_SIGMA,
        eps: float = DEFAULT_EPS,
        tolerance: float = DEFAULT_TOLERANCE,
        probe_cost: float = 0.05,
        budget: int = 12,
        invalid_penalty: float = -1.0,
        render_mode: str | None = None,
    ):
        super().__init__(
            parts, max_candidates, sigma, eps, probe_cost, budget, invalid_penalty, render_mode
        )
        self.tolerance = check_real("tolerance", tolerance, 0.0, inclusive=True)
        self.action_space = spaces.Discrete(self.max_candidates)
        self.observation_space = spaces.Dict(
            {
                "candidates": spaces.Box(
                    -FEATURE_BOUND,
                    FEATURE_BOUND,
                    (self.max_candidates * self.kind.n_features,),
                    np.float32,
                ),
                "global": spaces.Box(
                    np.array([0.0, 0.0, 0.0], np.float32),
                    np.array([LOG_GAMMA_CAP, LOG_GAMMA_CAP, 1.0], np.float32),
                    dtype=np.float32,
                ),
            }
        )
        self._log_gamma = LOG_GAMMA_CAP
        self._gamma = math.inf

    @property
    def selected(self) -> list[int]:
        """Candidates chosen so far, in order (an alias of :attr:`chosen`)."""
        return self.chosen

    # -- helpers -----------------------------------------------------------------------
    def action_masks(self) -> np.ndarray:
        """Valid, not yet chosen candidates (bool), as sb3-contrib's MaskablePPO asks."""
        mask = np.zeros(self.max_candidates, bool)
        if self.episode is not None:
            mask[: self.episode.n] = True
            mask[self._chosen] = False
        return mask

    def _obs(self) -> dict:
        ep = self.episode
        cand = ep.features.copy()
        cand[self._chosen, self.kind.selected_column] = 1.0
        # log(1 + tolerance) >= 0 for the accepted tolerances; capped as log Gamma is.
        log_target = min(max(math.log(ep.target / ep.problem.gamma_all), 0.0), LOG_GAMMA_CAP)
        glob = np.array([self._log_gamma, log_target, len(self._chosen) / self.budget], np.float32)
        return {"candidates": cand.ravel(), "global": glob}

    def _info(self) -> dict:
        ep = self.episode
        return {
            "action_mask": self.action_masks().astype(np.int8),
            "gamma": self._gamma,
            "target": ep.target,
            "gamma_all": ep.problem.gamma_all,
            "probes_used": len(self._chosen),
            "part": ep.part.name,
            "candidates": ep.n,
        }

    # -- gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Draw a part and its candidates; see the class docstring."""
        super().reset(seed=seed)
        self._draw(options, self.tolerance)
        self._gamma = math.inf
        self._log_gamma = LOG_GAMMA_CAP
        return self._obs(), self._info()

    def step(self, action: object) -> tuple[dict, float, bool, bool, dict]:
        """Add candidate ``action``; see the class docstring."""
        a = self._begin_step(action)
        ep = self.episode
        if a >= ep.n or a in self._chosen:
            reward = self.invalid_penalty
            terminated = False
        else:
            self._chosen.append(a)
            self._gamma = gamma(ep.gradients[self._chosen], self.eps)
            new_log = log_gamma(self._gamma, ep.problem.gamma_all)
            reward = (self._log_gamma - new_log) - self.probe_cost
            self._log_gamma = new_log
            terminated = self._gamma <= ep.target * (1 + TARGET_RTOL)
        truncated = not terminated and (
            len(self._chosen) >= self.budget or self._steps >= 2 * self.budget
        )
        self._end_if(terminated, truncated)
        return self._obs(), float(reward), bool(terminated), bool(truncated), self._info()

    def render(self) -> np.ndarray | None:
        """The part, its candidates and the chosen probes (rgb_array), or None."""
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        ep = self.episode
        idx = ep.index
        chosen = idx[self._chosen] if self._chosen else np.zeros(0, int)
        title = (
            f"{ep.part.name}: {len(self._chosen)} probes, "
            f"Gamma {self._gamma:.3g} (target {ep.target:.3g})"
        )
        return render_frame(ep.part, ep.cands, idx, chosen, title)
