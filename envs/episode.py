"""What both environments share: drawing an episode's part and its padded candidates.

Kept apart from the env classes, as panda-gym keeps its task apart from its env, so
the baselines and scripts can use the same episodes without gymnasium.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envs.checks import check_int, check_real, check_render_mode
from planner.cover import CoverProblem
from planner.errors import PartError, PlanError
from planner.part import Part
from planner.probes import Candidates, candidates

__all__ = [
    "Episode",
    "draw_episode",
    "DEFAULT_PARTS",
    "DEFAULT_ENV_SIGMA",
    "FEATURES",
    "FEATURE_BOUND",
    "check_arguments",
    "log_gamma",
]

#: Built-ins drawn from by default; ``random`` stands for a seeded random polygon.
DEFAULT_PARTS = ("triangle", "rectangle", "l-bracket", "t-slot", "star", "gear:12", "random")
#: The environments' default pose uncertainty: smaller than the planner's
#: ``DEFAULT_SIGMA`` so that the default parts keep many valid candidates.
DEFAULT_ENV_SIGMA = 0.3
#: Per-candidate features: gradient (3), contact and normal in the centroid frame
#: scaled by R (2 + 2), selected, valid.
FEATURES = 9
# log Gamma is reported relative to Gamma_all, clipped: Gamma is infinite below rank 3.
LOG_GAMMA_CAP = 10.0
#: Bound of every feature box. With the default (normal) approach gradient components
#: and centroid-frame coordinates lie in [-1, 1]; oblique probes can exceed that, so
#: features are clipped here.
FEATURE_BOUND = 10.0


def check_arguments(render_mode, metadata, max_candidates, budget, sigma, eps) -> None:
    """The constructor checks both environments share (kept for callers of the old API).

    Raises
    ------
    envs.errors.EnvArgumentError
        A ValueError naming the argument out of range.

    Examples
    --------
    >>> check_arguments(None, {"render_modes": ["rgb_array"]}, 64, 12, 0.3, float("inf"))
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: eps must be a finite number > 0, got inf
    """
    check_render_mode(render_mode, metadata["render_modes"])
    check_int("max_candidates", max_candidates, 3)
    check_int("budget", budget, 3)
    check_real("sigma", sigma, 0.0)
    check_real("eps", eps, 0.0)


def log_gamma(g: float, g_all: float) -> float:
    """``log(Gamma / Gamma_all)`` clipped to [0, LOG_GAMMA_CAP] (infinite Gamma: the cap)."""
    if not math.isfinite(g):
        return LOG_GAMMA_CAP
    return float(min(max(math.log(g / g_all), 0.0), LOG_GAMMA_CAP))


@dataclass
class Episode:
    """One episode's part and candidates, padded to ``max_candidates``.

    Attributes
    ----------
    part : Part
    cands : Candidates
        The valid candidates (at most ``max_candidates``, a seeded subset if more).
    index : numpy.ndarray
        Which of the part's candidates were kept.
    problem : CoverProblem
        Cover problem on the kept candidates.
    target : float
        Gamma to reach: ``(1 + tolerance) Gamma_all`` of the kept candidates.
    features : numpy.ndarray, shape (max_candidates, FEATURES)
        Static features (selected column zero), float32, padded rows zero.
    """

    part: Part
    cands: Candidates
    index: np.ndarray
    problem: CoverProblem
    target: float
    features: np.ndarray

    @property
    def n(self) -> int:
        """Number of real (unpadded) candidates."""
        return len(self.index)

    @property
    def gradients(self) -> np.ndarray:
        """Weighted gradients of the kept candidates, shape (n, 3)."""
        return self.cands.gradients[self.index]


def _resolve(spec, rng: np.random.Generator) -> Part:
    if isinstance(spec, Part):
        return spec
    if spec == "random":
        n = int(rng.integers(12, 80))
        return Part.builtin(f"random:{n}:{int(rng.integers(0, 2**31 - 1))}")
    return Part.resolve(str(spec))


def draw_episode(
    rng: np.random.Generator,
    parts: Sequence,
    max_candidates: int,
    sigma: float,
    eps: float,
    tolerance: float,
    tries: int = 20,
) -> Episode:
    """Draw a part (redrawing ones that admit no constraining candidates) and pad.

    Raises
    ------
    PlanError
        No part in ``tries`` draws admits a constraining candidate set.
    """
    last = None
    for _ in range(tries):
        spec = parts[int(rng.integers(0, len(parts)))]
        try:
            part = _resolve(spec, rng)
            cands = candidates(part, sigma)
        except (PartError, PlanError) as exc:
            last = exc
            continue
        index = np.arange(len(cands))
        if len(index) > max_candidates:
            index = np.sort(rng.choice(len(cands), max_candidates, replace=False))
        problem = CoverProblem(cands.gradients[index], eps)
        if not math.isfinite(problem.gamma_all):
            last = PlanError("the kept candidates do not constrain the pose")
            continue
        feats = np.zeros((max_candidates, FEATURES), np.float32)
        R = part.radius
        feats[: len(index), 0:3] = cands.gradients[index]
        feats[: len(index), 3:5] = (cands.contacts[index] - part.centroid) / R
        feats[: len(index), 5:7] = cands.normals[index]
        feats[: len(index), 8] = 1.0
        np.clip(feats, -FEATURE_BOUND, FEATURE_BOUND, out=feats)
        return Episode(part, cands, index, problem, (1 + tolerance) * problem.gamma_all, feats)
    raise PlanError(f"no usable part in {tries} draws: {last}")
