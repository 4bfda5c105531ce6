"""ConveyorPlacement: choose conveyor break-beam offsets one at a time (issue 11).

The candidates are :func:`planner.conveyor.layout.layout_candidates` elements: one
vertical beam across the belt at a lateral offset, bringing every valid entry and exit
reading it takes as the part rides past (a group, chosen all or none).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

# _resolve and _resolve_spec are the base env's own part resolution: one rule for every env.
from envs.base import ProbeEnvBase, _resolve_spec
from envs.checks import check_real
from envs.conveyor_episode import (
    BEAM_FEATURES,
    TARGET_RTOL,
    ConveyorEpisode,
    draw_conveyor_episode,
)
from envs.episode import DEFAULT_ENV_SIGMA, FEATURE_BOUND, LOG_GAMMA_CAP, log_gamma
from envs.errors import EnvArgumentError
from envs.rendering import FRAME_SIZE
from planner.conveyor.beams import belt_axes, scan_step, timing_eps
from planner.core.displacement import gamma
from planner.defaults import DEFAULT_EPS, DEFAULT_TOLERANCE
from planner.planar.part import Part

__all__ = ["ConveyorPlacementEnv"]


class ConveyorPlacementEnv(ProbeEnvBase):
    """Place conveyor break-beams across a belt until Gamma meets a target.

    ## Description
    Each episode draws a part (as ProbePlacement does) and a belt direction (fixed by
    ``direction_deg``, or uniform in [0, 360) degrees), and the candidate beams: vertical
    beams across the belt on a lattice of lateral offsets (``planner.conveyor.layout``;
    the lattice step is the part's lateral extent over ``max_candidates``), each valid
    over the sigma-ball and bringing all its entry and exit readings as one group. The
    agent adds one beam per step. The episode succeeds when Gamma of the chosen beams'
    readings reaches ``(1 + tolerance) * Gamma_all`` of the candidates; the planner's
    conveyor cover for that target is the reference count.

    ## Action Space
    ``Discrete(max_candidates)``: the index of a candidate beam (sorted by offset).
    Padded, already chosen and (with ``min_spacing``) beams closer than ``min_spacing``
    to a chosen one are masked: ``info["action_mask"]`` (int8) and ``action_masks()``.
    Anything that is not an integer of the action space raises ``EnvArgumentError``.

    ## Observation Space
    A non-nested ``Dict``:

    - ``"candidates"``: ``Box(-10, 10, (max_candidates * 10,))`` float32, row-major, per
      beam: offset across the part's lateral extent (in [-1, 1]), readings / 8, the RMS
      of its readings' weighted gradients (3), its first reading's gradient (3), chosen
      flag, valid flag (0 for padding); clipped to the Box.
    - ``"global"``: ``Box(5)`` float32: ``log(Gamma / Gamma_all)`` now (in [0, 10]; 10
      while Gamma is infinite), ``log(target / Gamma_all)`` (in [0, 10]), beams used over
      the budget (in [0, 1]), and the belt direction's cosine and sine.

    ## Rewards
    Each valid step: the drop in clipped ``log Gamma`` minus ``beam_cost``. A masked
    beam (padded, repeated or too close) changes nothing and earns ``invalid_penalty``.

    ## Starting State
    No beam chosen; ``log Gamma`` at its cap.

    ## Episode End
    Terminated when Gamma <= target. Truncated when ``budget`` beams are chosen, when
    no unmasked beam is left, or after ``2 * budget`` steps. ``step()`` after the end,
    before ``reset()`` or after ``close()`` raises ``ResetNeeded``.

    ## Arguments
    ``parts``, ``direction_deg=None`` (a finite angle, or None to draw one per episode),
    ``max_candidates=64``, ``sigma=0.3``, ``eps=None`` (0.025, or from the timing),
    ``speed=None`` and ``scan_rate=None`` (both or neither: eps is then
    ``planner.conveyor.beams.timing_eps`` and crossings closer than a scan step make a
    beam invalid), ``tolerance=0.1``, ``beam_cost=0.05``, ``min_spacing=0.0``,
    ``budget=12``, ``invalid_penalty=-1.0``, ``render_mode``. Out-of-range arguments
    raise ``EnvArgumentError`` (a ``ValueError``). ``reset(options={"part": ...})``
    fixes the next part.

    ## Version History
    - v0: initial release.

    Examples
    --------
    >>> env = ConveyorPlacementEnv(parts=["rectangle"], direction_deg=30.0)
    >>> obs, info = env.reset(seed=0)
    >>> obs["candidates"].shape, env.observation_space.contains(obs)
    ((640,), True)
    >>> obs, reward, terminated, truncated, info = env.step(int(info["action_mask"].argmax()))
    >>> env.chosen, info["beams_used"], info["readings"]
    ([0], 1, 2)
    >>> ConveyorPlacementEnv(speed=200.0)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: give both speed and scan_rate, or neither
    """

    #: The belt's beams are laid out per direction drawn, not planned as candidates.
    check_candidates = False

    def __init__(
        self,
        parts: Sequence | None = None,
        direction_deg: float | None = None,
        max_candidates: int = 64,
        sigma: float = DEFAULT_ENV_SIGMA,
        eps: float | None = None,
        speed: float | None = None,
        scan_rate: float | None = None,
        tolerance: float = DEFAULT_TOLERANCE,
        beam_cost: float = 0.05,
        min_spacing: float = 0.0,
        budget: int = 12,
        invalid_penalty: float = -1.0,
        render_mode: str | None = None,
    ):
        self.step_length = 0.0
        if (speed is None) != (scan_rate is None):
            raise EnvArgumentError("give both speed and scan_rate, or neither")
        if speed is not None:
            if eps is not None:
                raise EnvArgumentError("give eps or the timing (speed, scan_rate), not both")
            speed = check_real("speed", speed, 0.0)
            scan_rate = check_real("scan_rate", scan_rate, 0.0)
            eps = timing_eps(speed, scan_rate)
            self.step_length = scan_step(speed, scan_rate)
        self.speed, self.scan_rate = speed, scan_rate
        super().__init__(
            parts,
            max_candidates,
            sigma,
            DEFAULT_EPS if eps is None else eps,
            beam_cost,
            budget,
            invalid_penalty,
            render_mode,
        )
        self.beam_cost = self.probe_cost
        self.tolerance = check_real("tolerance", tolerance, 0.0, inclusive=True)
        self.min_spacing = check_real("min_spacing", min_spacing, 0.0, inclusive=True)
        self.direction_deg = (
            None if direction_deg is None else check_real("direction_deg", direction_deg)
        )
        self.action_space = spaces.Discrete(self.max_candidates)
        self.observation_space = spaces.Dict(
            {
                "candidates": spaces.Box(
                    -FEATURE_BOUND,
                    FEATURE_BOUND,
                    (self.max_candidates * BEAM_FEATURES,),
                    np.float32,
                ),
                "global": spaces.Box(
                    np.array([0.0, 0.0, 0.0, -1.0, -1.0], np.float32),
                    np.array([LOG_GAMMA_CAP, LOG_GAMMA_CAP, 1.0, 1.0, 1.0], np.float32),
                    dtype=np.float32,
                ),
            }
        )
        self.episode: ConveyorEpisode | None = None
        self._blocked = np.zeros(self.max_candidates, bool)
        self._layouts: dict = {}
        self._log_gamma = LOG_GAMMA_CAP
        self._gamma = math.inf

    # -- helpers -----------------------------------------------------------------------
    def action_masks(self) -> np.ndarray:
        """Real, unchosen beams not too close to a chosen one (bool), for MaskablePPO."""
        mask = np.zeros(self.max_candidates, bool)
        if self.episode is not None:
            mask[: self.episode.n] = True
            mask &= ~self._blocked
        return mask

    def _block(self, a: int) -> None:
        """Mask beam ``a`` and, with ``min_spacing``, every beam closer than that to it."""
        ep = self.episode
        self._blocked[a] = True
        if self.min_spacing > 0:
            # The planner's rule (conflict_cliques): exactly min_spacing apart is allowed.
            gap = np.abs(ep.offsets - ep.offsets[a])
            slack = 1e-9 * max(1.0, float(np.abs(ep.offsets).max()))
            self._blocked[: ep.n] |= gap < self.min_spacing - 2 * slack

    def _obs(self) -> dict:
        ep = self.episode
        cand = ep.features.copy()
        cand[self._chosen, 8] = 1.0
        log_target = min(max(math.log(ep.target / ep.problem.gamma_all), 0.0), LOG_GAMMA_CAP)
        rad = math.radians(ep.direction_deg)
        glob = np.array(
            [
                self._log_gamma,
                log_target,
                len(self._chosen) / self.budget,
                math.cos(rad),
                math.sin(rad),
            ],
            np.float32,
        )
        # cos and sin are within [-1, 1] up to rounding; clip so the Box always holds them.
        np.clip(
            glob,
            self.observation_space["global"].low,
            self.observation_space["global"].high,
            out=glob,
        )
        return {"candidates": cand.ravel(), "global": glob}

    def _info(self) -> dict:
        ep = self.episode
        return {
            "action_mask": self.action_masks().astype(np.int8),
            "gamma": self._gamma,
            "target": ep.target,
            "gamma_all": ep.problem.gamma_all,
            "probes_used": len(self._chosen),
            "beams_used": len(self._chosen),
            "readings": int(len(ep.readings_of(self._chosen))),
            "offsets": [float(ep.offsets[c]) for c in self._chosen],
            "direction_deg": ep.direction_deg,
            "part": ep.part.name,
            "candidates": ep.n,
        }

    # -- gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Draw a part, a belt direction and the candidate beams; see the class docstring."""
        super().reset(seed=seed)
        fixed = options is not None and "part" in options
        pool = [_resolve_spec(options["part"])] if fixed else self._pool
        self.episode = draw_conveyor_episode(
            self.np_random,
            pool,
            self.max_candidates,
            self.sigma,
            self.eps,
            self.tolerance,
            self.direction_deg,
            self.step_length,
            self.min_spacing,
            # Only the env's own pool is drawn from again and again.
            cache=None if fixed else self._layouts,
        )
        self._chosen = []
        self._steps = 0
        self._running = True
        self._blocked[:] = False
        self._gamma = math.inf
        self._log_gamma = LOG_GAMMA_CAP
        return self._obs(), self._info()

    def step(self, action: object) -> tuple[dict, float, bool, bool, dict]:
        """Add beam ``action``; see the class docstring."""
        a = self._begin_step(action)
        ep = self.episode
        terminated = False
        if not self.action_masks()[a]:
            reward = self.invalid_penalty
        else:
            self._chosen.append(a)
            self._block(a)
            self._gamma = gamma(ep.problem.G[ep.readings_of(self._chosen)], self.eps)
            new_log = log_gamma(self._gamma, ep.problem.gamma_all)
            reward = (self._log_gamma - new_log) - self.beam_cost
            self._log_gamma = new_log
            terminated = self._gamma <= ep.target * (1 + TARGET_RTOL)
        truncated = not terminated and (
            len(self._chosen) >= self.budget
            or self._steps >= 2 * self.budget
            or not self.action_masks().any()
        )
        self._end_if(terminated, truncated)
        return self._obs(), float(reward), bool(terminated), bool(truncated), self._info()

    def render(self) -> np.ndarray | None:
        """The part, the belt, the candidate beams and the chosen ones (rgb_array), or None."""
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        ep = self.episode
        title = (
            f"{ep.part.name}, belt {ep.direction_deg:.0f} deg: {len(self._chosen)} beams, "
            f"Gamma {self._gamma:.3g} (target {ep.target:.3g})"
        )
        return _render(ep.part, ep.direction_deg, ep.offsets, ep.offsets[self._chosen], title)


def _render(part: Part, direction_deg: float, offsets, chosen, title: str) -> np.ndarray:
    """A uint8 frame: the part, each candidate beam's trace (grey) and the chosen (red)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from planner.planar.plot import draw_part

    w, h = FRAME_SIZE
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes([0.02, 0.02, 0.96, 0.9])
    draw_part(ax, part.vertices)
    b, a = belt_axes(direction_deg)
    along = part.vertices @ b
    lo, hi = along.min() - 0.15 * part.radius, along.max() + 0.15 * part.radius
    for offs, style in (
        (offsets, dict(color="#c8ccd3", lw=0.5)),
        (chosen, dict(color="#d1495b", lw=1.6)),
    ):
        for o in np.asarray(offs, float):
            ends = np.array([o * a + hi * b, o * a + lo * b])
            ax.plot(ends[:, 0], ends[:, 1], **style)
    c = part.centroid
    ax.annotate("", c + 0.6 * part.radius * b, c, arrowprops=dict(arrowstyle="->", color="#2e86ab"))
    ax.set_aspect("equal")
    ax.axis("off")
    fig.suptitle(title, fontsize=7)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:, :, :3]
    return np.ascontiguousarray(img, dtype=np.uint8)
