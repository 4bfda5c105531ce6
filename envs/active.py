"""ActiveProbing: read noisy break-beams one at a time at a hidden pose, then stop."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from envs.base import ProbeEnvBase
from envs.episode import DEFAULT_ENV_SIGMA, FEATURE_BOUND, LOG_GAMMA_CAP, Episode, log_gamma
from envs.rendering import render_frame
from planner.core.displacement import gamma
from planner.defaults import DEFAULT_EPS, DEFAULT_TOLERANCE
from planner.estimation.estimate import Estimate, ReadingModel, estimate_batch
from planner.planar.arc_model import PlanModel
from planner.raycast import sample_ball
from sim.defaults import beam_travel
from sim.physics.beams import Beams, NoiseModel
from sim.physics.scene import Scene

__all__ = ["ActiveProbingEnv"]

#: Length of the ``"global"`` observation.
GLOBAL_FEATURES = 5


class ActiveProbingEnv(ProbeEnvBase):
    """Localize a part by choosing which break-beam to read next, then stopping.

    ## Description
    Each episode draws a part and its valid candidate probes (as ProbePlacement does)
    and a hidden true pose uniform in the sigma-ball. The part sits at that pose in a
    headless pybullet scene; each action reads one candidate's beam there (ray test,
    uniform noise within eps, the simulation's beams). A stop action ends the episode
    and the pose is estimated from the readings with the simulation's estimator.

    ## Action Space
    ``Discrete(max_candidates + 1)``: read candidate ``a``, or stop (``stop_action``,
    the last). Padded and already read candidates are masked (``info["action_mask"]``
    int8, ``action_masks()``); stop is always allowed. Anything that is not an integer
    of the action space (a float, a string, a bool) raises ``EnvArgumentError``.

    ## Observation Space
    A non-nested ``Dict``; every value is clipped into its Box (for every accepted
    constructor argument), since a few-probe estimate can lie far outside the sigma-ball:

    - ``"candidates"``: ``Box(-10, 10, (max_candidates * 10,))`` float32, row-major: the
      9 ProbePlacement features (the selected flag marks read probes) and the reading's
      offset from its nominal value in units of sigma (0 where unread or missed).
    - ``"global"``: ``Box(5)`` float32: ``log(Gamma / Gamma_all)`` of the probes read
      (in [0, 10]), probes used over the budget (in [0, 1]), and the current estimate
      (x, y, R theta) over sigma (in [-10, 10]; zero until three probes are read).

    ## Rewards
    ``-probe_cost`` per reading; at the end ``-error / Gamma_all``, with the weighted
    pose error of the final estimate (of the nominal pose if fewer than 3 readings).
    A padded or repeated candidate earns ``invalid_penalty`` and changes nothing.
    The estimate is the exact reading model's: the arc model for probes on arcs
    (``planner.planar.arc_model.PlanModel``), the line model otherwise.

    ## Starting State
    No reading taken; the true pose hidden (``info["true_pose"]`` reveals it).

    ## Episode End
    Terminated by the stop action. Truncated when ``budget`` readings are taken or
    after ``2 * budget`` steps; the final reward is paid either way, and the final
    ``info`` holds ``error``, ``consistent`` and ``gamma`` (Gamma of the probes read, at
    the estimate). ``step()`` after the end, before ``reset()`` or after ``close()``
    raises ``ResetNeeded`` (a ``RuntimeError``).

    ## Arguments
    ``parts`` (as ProbePlacement), ``max_candidates=64``, ``sigma=0.3``, ``eps=0.025``,
    ``probe_cost=0.05`` (>= 0), ``budget=12``, ``invalid_penalty=-1.0`` (<= 0),
    ``render_mode`` (None or "rgb_array"). Arguments out of range raise
    ``EnvArgumentError`` (a ``ValueError``). The episode's target, read by the planner
    baseline, is ``(1 + DEFAULT_TOLERANCE) * Gamma_all``.

    ## Version History
    - v0: initial release. Observations are clipped into their Box, stepping after the
      end raises, and arguments and actions are checked. Probes on arcs are estimated
      on the exact arc model (they were read as lines through the arc's chord).

    Examples
    --------
    >>> env = ActiveProbingEnv(parts=["l-bracket"])
    >>> obs, info = env.reset(seed=0)
    >>> env.observation_space.contains(obs), info["probes_used"]
    (True, 0)
    >>> for a in range(3):
    ...     obs, reward, terminated, truncated, info = env.step(a)
    >>> env.chosen, env.observation_space.contains(obs)
    ([0, 1, 2], True)
    >>> obs, reward, terminated, truncated, info = env.step(env.stop_action)
    >>> terminated, info["consistent"], bool(info["error"] <= 1.1 * info["gamma"])
    (True, True, True)
    >>> env.step(3)
    Traceback (most recent call last):
    ...
    envs.errors.ResetNeeded: the episode has ended: call reset() before step()
    >>> env.close()
    """

    def __init__(
        self,
        parts: Sequence | None = None,
        max_candidates: int = 64,
        sigma: float = DEFAULT_ENV_SIGMA,
        eps: float = DEFAULT_EPS,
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
        b = FEATURE_BOUND
        d = self.kind.pose_dim
        self.observation_space = spaces.Dict(
            {
                "candidates": spaces.Box(
                    -b, b, (self.max_candidates * (self.kind.n_features + 1),), np.float32
                ),
                "global": spaces.Box(
                    np.array([0.0, 0.0] + [-b] * d, np.float32),
                    np.array([LOG_GAMMA_CAP, 1.0] + [b] * d, np.float32),
                    dtype=np.float32,
                ),
            }
        )
        self.readings: list[float] = []
        self._pose_true = np.zeros(d)
        self._pose_est = np.zeros(d)
        self._model = None  # the exact reading model of the episode's candidates
        self._gamma_cache: tuple[int, float] = (-1, float("inf"))
        self._scene: Scene | None = None
        self._scene_part: tuple | None = None

    @property
    def read(self) -> list[int]:
        """Candidates read so far, in order (an alias of :attr:`chosen`)."""
        return self.chosen

    # -- helpers -----------------------------------------------------------------------
    def action_masks(self) -> np.ndarray:
        """Unread valid candidates, and stop (bool)."""
        mask = np.zeros(self.max_candidates + 1, bool)
        mask[-1] = True
        if self.episode is not None:
            mask[: self.episode.n] = True
            mask[self._chosen] = False
        return mask

    def _scene_for(self, part) -> Scene:
        # Episodes redraw Part objects; the same outline keeps its scene.
        key = (part.name, part.vertices.tobytes())
        if self._scene is None or self._scene_part != key:
            if self._scene is not None:
                self._scene.close()
            self._scene = Scene(part)
            self._scene_part = key
        return self._scene

    # -- what the spatial env replaces ------------------------------------------------
    #: Whether ``info["gamma"]`` is Gamma at the estimate (else at the nominal pose).
    _gamma_at_estimate = True

    @staticmethod
    def _reading_model(ep: Episode):
        """The exact reading model of the episode's kept candidates, in action order.

        Probes on arcs need the arc model (the first hit on the circle): a line model
        would read them on the arc's chord.
        """
        c, idx = ep.cands, ep.index
        args = (ep.part, c.starts[idx], c.directions[idx], c.edges[idx])
        if ep.part.has_arcs:
            feats = c.features[idx]
            if any(ep.part.boundary[int(k)].kind == "arc" for k in feats):
                return PlanModel(*args, feats)
        return ReadingModel(*args)

    def _hide_pose(self, ep: Episode) -> np.ndarray:
        """Draw the hidden pose and put the part there (the pybullet scene)."""
        pose = sample_ball(self.np_random, 1, self.sigma, ep.part.radius)[0]
        self._scene_for(ep.part).set_pose(pose)
        return pose

    def _clean_reading(self, a: int) -> float:
        """Candidate ``a``'s beam at the hidden pose, before noise (a pybullet ray test)."""
        ep = self.episode
        j = ep.index[a]
        c = ep.cands
        beam = Beams(
            c.starts[j][None],
            c.directions[j][None],
            beam_travel(c.nominal_readings[j], ep.part.radius),
        )
        return float(beam.read(self._scene)[0])

    # -- helpers, shared -----------------------------------------------------------------
    def _estimate(self) -> tuple[np.ndarray, Estimate | None]:
        d = self.kind.pose_dim
        if len(self._chosen) < d:
            return np.zeros(d), None
        model = self._model.subset(np.array(self._chosen))
        batch = estimate_batch(
            model,
            np.array(self.readings)[None],
            self.eps,
            "2",
            sigma=self.sigma,
            gamma=self._gamma_at_estimate,
        )
        est = batch.rows()[0]
        if not self._gamma_at_estimate:
            est.gamma = self._gamma_read()
        return est.pose, est

    def _gamma_read(self) -> float:
        """Gamma of the probes read, at the nominal gradients (kept until the next read)."""
        if self._gamma_cache[0] != len(self._chosen):
            read = self._chosen
            g = gamma(self.episode.gradients[read], self.eps) if read else float("inf")
            self._gamma_cache = (len(read), g)
        return self._gamma_cache[1]

    def _pose_error(self, pose: np.ndarray) -> float:
        """Weighted 2-norm error of ``pose`` against the hidden one (rotations times R)."""
        w = (np.asarray(pose) - self._pose_true) * self.kind.weights(self.episode.part.radius)
        return float(np.sqrt(np.sum(w * w)))

    def _read_beam(self, a: int) -> float:
        clean = np.array([self._clean_reading(a)])
        return float(NoiseModel(self.eps).apply(clean, self.np_random)[0])

    def _obs(self) -> dict:
        ep = self.episode
        nf = self.kind.n_features
        cand = np.zeros((self.max_candidates, nf + 1), np.float32)
        cand[:, :nf] = ep.features
        read = self._chosen
        cand[read, self.kind.selected_column] = 1.0
        if read:
            nominal = _nominal_readings(ep.cands)[ep.index[read]]
            offset = (np.array(self.readings) - nominal) / self.sigma
            # A missed beam (NaN) reads as unread; noise larger than sigma is clipped.
            cand[read, nf] = np.clip(np.nan_to_num(offset), -FEATURE_BOUND, FEATURE_BOUND)
        g = self._gamma_read()
        w = self._pose_est * self.kind.weights(ep.part.radius) / self.sigma
        glob = np.array(
            [
                log_gamma(g, ep.problem.gamma_all),
                len(read) / self.budget,
                *np.clip(w, -FEATURE_BOUND, FEATURE_BOUND),
            ],
            np.float32,
        )
        return {"candidates": cand.ravel(), "global": glob}

    def _info(self) -> dict:
        return {
            "action_mask": self.action_masks().astype(np.int8),
            "true_pose": self._pose_true.copy(),
            "estimated_pose": self._pose_est.copy(),
            "probes_used": len(self._chosen),
            "part": self.episode.part.name,
        }

    def _final_reward(self, info: dict) -> float:
        ep = self.episode
        pose, est = self._estimate()
        self._pose_est = pose
        err = self._pose_error(pose)
        info.update(
            estimated_pose=pose.copy(),
            error=err,
            consistent=None if est is None else est.consistent,
            gamma=float("inf") if est is None else est.gamma,
        )
        return -err / ep.problem.gamma_all

    # -- gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Draw a part, its candidates and a hidden pose; see the class docstring."""
        super().reset(seed=seed)
        ep = self._draw(options, DEFAULT_TOLERANCE)
        self._model = self._reading_model(ep)
        self._pose_true = self._hide_pose(ep)
        self.readings = []
        self._gamma_cache = (-1, float("inf"))
        self._pose_est = np.zeros(self.kind.pose_dim)
        return self._obs(), self._info()

    def step(self, action: object) -> tuple[dict, float, bool, bool, dict]:
        """Read candidate ``action``, or stop; see the class docstring."""
        a = self._begin_step(action)
        ep = self.episode
        terminated = a == self.stop_action
        reward = 0.0
        if not terminated:
            if a >= ep.n or a in self._chosen:
                reward = self.invalid_penalty
            else:
                self.readings.append(self._read_beam(a))
                self._chosen.append(a)
                reward = -self.probe_cost
                if len(self._chosen) >= self.kind.pose_dim:
                    self._pose_est = self._estimate()[0]
        truncated = not terminated and (
            len(self._chosen) >= self.budget or self._steps >= 2 * self.budget
        )
        info = self._info()
        if terminated or truncated:
            reward += self._final_reward(info)
        self._end_if(terminated, truncated)
        return self._obs(), float(reward), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        """The part at its true pose with the beams read (rgb_array), or None."""
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        ep = self.episode
        chosen = ep.index[self._chosen] if self._chosen else np.zeros(0, int)
        title = f"{ep.part.name}: {len(self._chosen)} readings"
        moved = ep.part.__class__(ep.part.transformed(self._pose_true), name=ep.part.name)
        return render_frame(moved, ep.cands, ep.index, chosen, title, readings=self.readings)

    def close(self) -> None:
        """Free the pybullet scene and end the episode (``reset()`` starts a new one)."""
        super().close()
        self._model = None
        if self._scene is not None:
            self._scene.close()
            self._scene = None
            self._scene_part = None


def _nominal_readings(cands) -> np.ndarray:
    """Distance from each candidate's start to its contact (planar or spatial)."""
    return np.linalg.norm(cands.contacts - cands.starts, axis=1)
