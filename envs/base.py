"""The constructor, episode bookkeeping and step protocol the environments share.

The planar and the spatial environments differ only in their :class:`EpisodeKind`
(the class attribute ``kind``): how parts are named, their candidates and features,
and the pose's dimension.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from envs.checks import check_action, check_int, check_real, check_render_mode
from envs.episode import PLANAR, Episode, EpisodeKind, _cached_candidates, draw_episode
from envs.errors import EnvArgumentError, ResetNeeded
from planner.errors import PartError, PlanError
from planner.planar.part import Part
from planner.plans.checks import check_uncertainty

__all__ = ["ProbeEnvBase"]


#: The most candidates an episode's observation may hold (a float32 row of features each).
MAX_CANDIDATES = 100_000


class ProbeEnvBase(gym.Env):
    """Arguments, checks, episode state and rendering metadata of the probe environments.

    All episode state is created here, before the first ``reset()``, so every attribute
    exists on a fresh env (as gymnasium's CartPole does); ``reset()`` only refills it.

    Parameters
    ----------
    parts : sequence or None
        Part specs drawn from: built-in names, file paths, ``Part`` objects, or
        ``"random"`` (planar); mesh built-ins, mesh files or ``Mesh`` objects
        (spatial); None for ``kind.default_parts``. Named parts are resolved here, so a
        bad name fails at construction.
    max_candidates, budget : int
        At least ``kind.pose_dim`` (3 planar, 6 spatial: the pose's degrees of freedom).
    sigma, eps : float
        Positive and finite.
    probe_cost : float
        Finite and >= 0.
    invalid_penalty : float
        Finite and <= 0.
    render_mode : str or None
        None or ``"rgb_array"``.

    Raises
    ------
    EnvArgumentError
        An argument out of range (one-line message naming it).
    PartError
        A part spec that names no part.

    Examples
    --------
    The concrete environments share this constructor and its checks:

    >>> from envs.placement import ProbePlacementEnv
    >>> env = ProbePlacementEnv(parts=["triangle"])
    >>> isinstance(env, ProbeEnvBase), env.kind.name, env.episode, env.chosen
    (True, 'planar', None, [])
    >>> _, info = env.reset(seed=0)
    >>> env.episode.part.name, env.chosen, env.stop_action
    ('triangle', [], None)
    >>> env.close()
    >>> ProbePlacementEnv(parts="triangle")
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: parts must be a sequence of part specs, got 'triangle'
    >>> ProbePlacementEnv(parts=["triangle"], budget=2)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: budget must be an integer >= 3, got 2
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    #: The action that ends the episode, or None if the env has none.
    stop_action: int | None = None
    #: Planar polygons or spatial meshes (:data:`envs.spatial_episode.SPATIAL`).
    kind: EpisodeKind = PLANAR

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
        check_render_mode(render_mode, self.metadata["render_modes"])
        dof = self.kind.pose_dim
        # Observations hold every candidate's features: 10**9 of them asked numpy for
        # terabytes (found by review: a raw MemoryError).
        self.max_candidates = check_int("max_candidates", max_candidates, dof, MAX_CANDIDATES)
        self.budget = check_int("budget", budget, dof)
        self.sigma = check_real("sigma", sigma, 0.0)
        self.eps = check_real("eps", eps, 0.0)
        self.probe_cost = check_real("probe_cost", probe_cost, 0.0, inclusive=True)
        self.invalid_penalty = check_real("invalid_penalty", invalid_penalty, high=0.0)
        if isinstance(parts, (str, Part)):
            raise EnvArgumentError(f"parts must be a sequence of part specs, got {parts!r}")
        self.parts = list(parts) if parts is not None else list(self.kind.default_parts)
        if not self.parts:
            raise EnvArgumentError("parts must name at least one part")
        # Resolved once: a bad name fails now, and files are not re-read every reset.
        self._pool = [self.kind.resolve_spec(p) for p in self.parts]
        # Candidates per part object of the pool (they depend on the part and sigma only).
        self._candidate_cache: dict = {}
        self._check_uncertainty()
        self.render_mode = render_mode
        self.episode: Episode | None = None
        self._chosen: list[int] = []
        self._steps = 0
        self._running = False

    #: Whether construction plans the pool's candidates to check sigma (the planner's
    #: own limits, such as the largest turn); a conveyor env lays out beams instead.
    check_candidates: bool = True

    def _check_uncertainty(self) -> None:
        """Refuse sigma and eps as ``probe plan`` would, in its one line (a ValueError).

        The planner's range checks (:func:`planner.plans.checks.check_uncertainty`)
        for every part of the pool (a random polygon by one of its family), then, when
        no part of the pool admits candidates at this sigma, the planner's reason (a
        turn too large for pose refinement): found by review, ``eps=1e10`` reset with
        a Gamma of 2e10, and ``sigma=1e300`` was refused as an eps "below 1e+291".
        """
        parts = [self.kind.draw_part(p, np.random.default_rng(0)) for p in self._pool]
        for part in parts:
            try:
                check_uncertainty(self.sigma, self.eps, part.radius, part.units)
            except PlanError as exc:
                raise EnvArgumentError(str(exc)) from None
        if not self.check_candidates:
            return
        reasons = []
        for spec, part in zip(self._pool, parts, strict=True):
            cache = self._candidate_cache if part is spec else None
            try:
                _cached_candidates(self.kind, part, self.sigma, cache)
                return
            except (PartError, PlanError) as exc:
                reasons.append(exc)
        raise EnvArgumentError(str(reasons[0]))

    @property
    def chosen(self) -> list[int]:
        """Candidates chosen so far this episode, in order (action indices; a copy).

        This is the public way for a policy to read the env's choices.
        """
        return list(self._chosen)

    def _draw(self, options: dict | None, tolerance: float) -> Episode:
        """Draw the next episode (``options["part"]`` fixes its part) and clear the state."""
        fixed = options is not None and "part" in options
        pool = [self.kind.resolve_spec(options["part"])] if fixed else self._pool
        self.episode = draw_episode(
            self.np_random,
            pool,
            self.max_candidates,
            self.sigma,
            self.eps,
            tolerance,
            kind=self.kind,
            cache=None if fixed else self._candidate_cache,
        )
        self._chosen = []
        self._steps = 0
        self._running = True
        return self.episode

    def _begin_step(self, action: object) -> int:
        """Check that an episode runs and the action is in the action space; count the step."""
        if not self._running:
            state = "the episode has ended" if self.episode is not None else "no episode runs"
            raise ResetNeeded(f"{state}: call reset() before step()")
        a = check_action(action, int(self.action_space.n))
        self._steps += 1
        return a

    def _end_if(self, terminated: bool, truncated: bool) -> None:
        if terminated or truncated:
            self._running = False

    def close(self) -> None:
        """End the episode; ``step()`` then raises until the next ``reset()``."""
        self.episode = None
        self._running = False


def _resolve_spec(spec) -> Part | str:
    if isinstance(spec, Part) or spec == "random":
        return spec
    return Part.resolve(str(spec))
