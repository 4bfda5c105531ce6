"""SpatialActiveProbing: read noisy line probes on a mesh at a hidden 6-DOF pose, then stop."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from envs.active import ActiveProbingEnv
from envs.episode import DEFAULT_ENV_SIGMA, Episode
from envs.errors import EnvArgumentError
from envs.rendering import render_spatial_frame
from envs.spatial_episode import SPATIAL, certified_gamma_of, sample_spatial_ball
from planner.brep.part import BrepPart
from planner.brep.reading_model import BrepReadingModel
from planner.defaults import DEFAULT_EPS
from planner.spatial.reading_model import MeshReadingModel
from sim.defaults import beam_travel
from sim.physics.mesh_scene import MeshScene
from sim.physics.spatial_beams import SpatialBeams

__all__ = ["SpatialActiveProbingEnv", "BEAM_SOURCES"]

#: Where the readings come from: a pybullet ray test, or exact ray casting in numpy.
BEAM_SOURCES = ("pybullet", "exact")


class SpatialActiveProbingEnv(ActiveProbingEnv):
    """Localize a mesh part in 6-DOF by choosing which probe to read next, then stopping.

    ## Description
    ActiveProbing in space. Each episode draws a mesh and its valid candidate probes
    (as SpatialProbePlacement does) and a hidden true displacement
    ``(x, y, z, rx, ry, rz)`` uniform in the 6-D weighted sigma-ball
    ``||(x, y, z, R r)||_2 <= sigma``. Each action reads one candidate's beam there, plus
    noise uniform within eps: by default (``beams="pybullet"``, as the planar env does)
    a ray test in a headless pybullet scene holding the mesh as a static concave body
    (``sim.physics.mesh_scene``, ``sim.physics.spatial_beams``); with ``beams="exact"``
    the exact first hit of the ray with the displaced mesh
    (``planner.spatial.reading_model``: the ray moved into the part's frame,
    Moller-Trumbore on every triangle it can reach; no physics client). The two agree to
    ~1e-14 of the part's size. The stop action ends the episode; the pose is estimated
    from the readings on the exact model
    (``planner.estimation.estimate.estimate_batch``: least squares, then a pose of the
    sigma-ball explaining every reading within eps, with the consistency flag).

    ## Action Space
    ``Discrete(max_candidates + 1)``: read candidate ``a``, or stop (``stop_action``,
    the last). Padded and already read candidates are masked (``info["action_mask"]``
    int8, ``action_masks()``); stop is always allowed.

    ## Observation Space
    A non-nested ``Dict``; every value is clipped into its Box:

    - ``"candidates"``: ``Box(-10, 10, (max_candidates * 15,))`` float32, row-major:
      the 14 SpatialProbePlacement features (the selected flag marks read probes) and
      the reading's offset from its nominal value over sigma (0 where unread).
    - ``"global"``: ``Box(8)`` float32: ``log(Gamma / Gamma_all)`` of the probes read
      (in [0, 10]), probes used over the budget (in [0, 1]), and the current estimate
      ``(x, y, z, R rx, R ry, R rz)`` over sigma (in [-10, 10]; zero until six probes
      are read).

    ## Rewards
    ``-probe_cost`` per reading; at the end ``-error / Gamma_all``, with the weighted
    pose error of the final estimate (of the nominal pose if fewer than 6 readings).
    A padded or repeated candidate earns ``invalid_penalty`` and changes nothing.

    ## Starting State
    No reading taken; the true pose hidden (``info["true_pose"]`` reveals it).

    ## Episode End
    Terminated by the stop action; truncated when ``budget`` readings are taken or
    after ``2 * budget`` steps. The final reward is paid either way, and the final
    ``info`` holds ``error``, ``consistent``, ``gamma`` (first-order Gamma of the probes
    read) and ``gamma_certified`` (their finite-sigma certificate: every consistent
    estimate is within it of the true pose; ``inf`` where it does not close).
    ``step()`` after the end raises ``ResetNeeded``.

    ## Arguments
    ``parts`` (as SpatialProbePlacement), ``max_candidates=64`` (>= 6), ``sigma=0.3``,
    ``eps=0.025``, ``probe_cost=0.05``, ``budget=16`` (>= 6), ``invalid_penalty=-1.0``,
    ``render_mode`` (None or "rgb_array": the mesh at its true pose, in 3-D),
    ``beams`` ("pybullet" or "exact"). Arguments out of range raise
    ``EnvArgumentError``.

    ## Version History
    - v0: initial release (the ActiveProbing-v0 code with 6-D poses and mesh readings;
      pybullet beams by default, exact ray casting with ``beams="exact"``).

    Examples
    --------
    >>> env = SpatialActiveProbingEnv(parts=["tetrahedron"])
    >>> obs, info = env.reset(seed=0)
    >>> obs["global"].shape, info["true_pose"].shape
    ((8,), (6,))
    >>> for a in range(12):
    ...     obs, reward, terminated, truncated, info = env.step(a)
    >>> obs, reward, terminated, truncated, info = env.step(env.stop_action)
    >>> terminated, info["consistent"], bool(info["error"] <= info["gamma_certified"])
    (True, True, True)
    """

    kind = SPATIAL
    _gamma_at_estimate = False

    def __init__(
        self,
        parts: Sequence | None = None,
        max_candidates: int = 64,
        sigma: float = DEFAULT_ENV_SIGMA,
        eps: float = DEFAULT_EPS,
        probe_cost: float = 0.05,
        budget: int = 16,
        invalid_penalty: float = -1.0,
        render_mode: str | None = None,
        beams: str = "pybullet",
    ):
        if beams not in BEAM_SOURCES:
            raise EnvArgumentError(f"beams must be one of {', '.join(BEAM_SOURCES)}, got {beams!r}")
        super().__init__(
            parts, max_candidates, sigma, eps, probe_cost, budget, invalid_penalty, render_mode
        )
        self.beams = beams
        self._clean = np.zeros(0)

    def _reading_model(self, ep: Episode) -> MeshReadingModel:
        c, idx = ep.cands, ep.index
        # A STEP solid reads its planes and cylinders exactly (planner.brep).
        model = BrepReadingModel if isinstance(ep.part, BrepPart) else MeshReadingModel
        return model(ep.part, c.starts[idx], c.directions[idx], sigma=self.sigma)

    def _hide_pose(self, ep: Episode) -> np.ndarray:
        pose = sample_spatial_ball(self.np_random, 1, self.sigma, ep.part.radius)[0]
        # Every candidate's reading at the hidden pose, at once (one batch of rays).
        if self.beams == "exact":
            self._clean = self._model.readings(pose)
        else:
            c, idx = ep.cands, ep.index
            nominal = np.linalg.norm(c.contacts[idx] - c.starts[idx], axis=1)
            travel = [beam_travel(r, ep.part.radius) for r in nominal]
            rays = SpatialBeams(c.starts[idx], c.directions[idx], travel)
            self._clean = rays.read_many(self._mesh_scene(ep.part), pose[None])[0]
        return pose

    def _mesh_scene(self, mesh) -> MeshScene:
        # One pybullet client per env, rebuilt only when the episode's mesh changes.
        if self._scene is None or self._scene_part is not mesh:
            if self._scene is not None:
                self._scene.close()
            self._scene = MeshScene(mesh)
            self._scene_part = mesh
        return self._scene

    def _clean_reading(self, a: int) -> float:
        return float(self._clean[a])

    def _final_reward(self, info: dict) -> float:
        reward = super()._final_reward(info)
        ok = len(self._chosen) >= self.kind.pose_dim
        info["gamma_certified"] = (
            certified_gamma_of(self.episode, self._chosen, self.eps, self.sigma)
            if ok
            else float("inf")
        )
        return reward

    def render(self) -> np.ndarray | None:
        """The mesh at its true pose with the beams read, in 3-D (rgb_array), or None."""
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        ep = self.episode
        chosen = ep.index[self._chosen] if self._chosen else np.zeros(0, int)
        title = f"{ep.part.name}: {len(self._chosen)} readings"
        moved = ep.part.transformed(self._pose_true)
        return render_spatial_frame(
            ep.part, ep.cands, ep.index, chosen, title, readings=self.readings, vertices=moved
        )
