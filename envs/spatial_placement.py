"""SpatialProbePlacement: choose 6-DOF line probes on a mesh until Gamma reaches a target."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from envs.episode import DEFAULT_ENV_SIGMA
from envs.placement import ProbePlacementEnv
from envs.rendering import render_spatial_frame
from envs.spatial_episode import SPATIAL, certified_gamma_of
from planner.defaults import DEFAULT_EPS, DEFAULT_TOLERANCE

__all__ = ["SpatialProbePlacementEnv"]


class SpatialProbePlacementEnv(ProbePlacementEnv):
    """Place line probes on a mesh part until the 6-D worst-case pose error meets a target.

    ## Description
    ProbePlacement in space: each episode draws a mesh (the built-ins of
    ``planner.spatial.shapes``, mesh files, or the user's ``Mesh`` objects) and its valid
    candidate probes (``planner.spatial.probes.spatial_candidates``: a beam that meets
    its target facet in every pose of the 6-D sigma-ball), padded to
    ``max_candidates`` (a seeded subset if there are more). A pose displacement is
    ``(x, y, z, rx, ry, rz)``, weighted ``w = (x, y, z, R r)``; each probe's reading
    changes by ``g . w`` with a 6-D gradient g. The agent adds one candidate per step;
    Gamma(S) of the chosen probes (``planner.core.displacement.gamma`` in 6-D) is the
    worst-case pose error they allow. The episode succeeds when Gamma reaches
    ``(1 + tolerance) * Gamma_all``; the planner's cover (``envs.baselines``) is the
    reference count, and ``certified_gamma()`` gives the finite-sigma certificate of
    the probes chosen (``planner.certificate.spatial``).

    ## Action Space
    ``Discrete(max_candidates)``: the index of a candidate. Padded and already chosen
    indices are masked (``info["action_mask"]`` int8, ``action_masks()``). Anything
    that is not an integer of the action space raises ``EnvArgumentError``.

    ## Observation Space
    A non-nested ``Dict``:

    - ``"candidates"``: ``Box(-10, 10, (max_candidates * 14,))`` float32, row-major, per
      candidate: weighted gradient g (6), contact relative to the centroid over the
      part radius R (3), outward normal (3), selected flag, valid flag (0 for padding);
      clipped to the Box.
    - ``"global"``: ``Box(3)`` float32: ``log(Gamma / Gamma_all)`` now (in [0, 10]; 10
      while Gamma is infinite, below six independent probes), ``log(target /
      Gamma_all)``, probes used over the budget.

    ## Rewards
    As ProbePlacement: each valid step, the drop in clipped ``log Gamma`` minus
    ``probe_cost``; a padded or repeated candidate earns ``invalid_penalty``.

    ## Starting State
    No probe chosen; ``log Gamma`` at its cap.

    ## Episode End
    Terminated when Gamma <= target. Truncated when ``budget`` probes are chosen, or
    after ``2 * budget`` steps. ``step()`` after the end raises ``ResetNeeded``.

    ## Arguments
    ``parts`` (mesh built-in names, ``mesh:NAME``, mesh file paths or ``Mesh`` objects;
    default the four built-ins), ``max_candidates=64`` (>= 6), ``sigma=0.3``,
    ``eps=0.025`` (in the mesh's units), ``tolerance=0.1``, ``probe_cost=0.05``,
    ``budget=16`` (>= 6), ``invalid_penalty=-1.0``, ``render_mode`` (None or
    "rgb_array": a 3-D frame). Arguments out of range raise ``EnvArgumentError``; a
    spec that names no mesh raises ``PartError``. ``reset(options={"part": ...})``
    fixes the next part.

    ## Version History
    - v0: initial release (the ProbePlacement-v0 code with 6-D candidates).

    Examples
    --------
    >>> env = SpatialProbePlacementEnv(parts=["tetrahedron"])
    >>> obs, info = env.reset(seed=0)
    >>> obs["candidates"].shape, env.observation_space.contains(obs), info["candidates"]
    ((896,), True, 12)
    >>> for a in range(12):  # every candidate: Gamma reaches the target
    ...     obs, reward, terminated, truncated, info = env.step(a)
    ...     if terminated or truncated:
    ...         break
    >>> terminated, bool(info["gamma"] <= info["target"]), env.observation_space.contains(obs)
    (True, True, True)
    >>> bool(info["gamma"] <= env.certified_gamma() < 1.5 * info["gamma"])
    True
    """

    kind = SPATIAL

    def __init__(
        self,
        parts: Sequence | None = None,
        max_candidates: int = 64,
        sigma: float = DEFAULT_ENV_SIGMA,
        eps: float = DEFAULT_EPS,
        tolerance: float = DEFAULT_TOLERANCE,
        probe_cost: float = 0.05,
        budget: int = 16,
        invalid_penalty: float = -1.0,
        render_mode: str | None = None,
    ):
        super().__init__(
            parts,
            max_candidates,
            sigma,
            eps,
            tolerance,
            probe_cost,
            budget,
            invalid_penalty,
            render_mode,
        )

    def certified_gamma(self) -> float:
        """The finite-sigma certificate of the probes chosen (``inf`` if it does not close).

        The bound on the pose error for the exact readings over the 6-D sigma-ball
        (:mod:`planner.certificate.spatial`): at least Gamma, a few percent above it
        where the part is large against sigma.
        """
        if self.episode is None:
            return float("inf")
        return certified_gamma_of(self.episode, self._chosen, self.eps, self.sigma)

    def render(self) -> np.ndarray | None:
        """The mesh, its candidates and the chosen beams in 3-D (rgb_array), or None."""
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        ep = self.episode
        chosen = ep.index[self._chosen] if self._chosen else np.zeros(0, int)
        title = (
            f"{ep.part.name}: {len(self._chosen)} probes, "
            f"Gamma {self._gamma:.3g} (target {ep.target:.3g})"
        )
        return render_spatial_frame(ep.part, ep.cands, ep.index, chosen, title)
