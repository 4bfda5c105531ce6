"""What the environments share: drawing an episode's part and its padded candidates.

Kept apart from the env classes, as panda-gym keeps its task apart from its env, so
the baselines and scripts can use the same episodes without gymnasium. What differs
between planar polygons and spatial meshes (how a spec names a part, the candidates,
the per-candidate features, the pose's dimension) is an :class:`EpisodeKind`:
:data:`PLANAR` here, :data:`envs.spatial_episode.SPATIAL` for meshes; everything else
is one code path.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from envs.checks import check_int, check_real, check_render_mode
from planner.core.pose import PLANAR_POSE, PoseSpace
from planner.cover import CoverProblem
from planner.errors import PartError, PlanError
from planner.planar.part import Part
from planner.planar.probes import Candidates, candidates

__all__ = [
    "Episode",
    "EpisodeKind",
    "PLANAR",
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
    """``log(Gamma / Gamma_all)`` clipped to [0, LOG_GAMMA_CAP] (infinite Gamma: the cap).

    Parameters
    ----------
    g : float
        Gamma of the chosen probes (infinite below rank 3, or 6 in space).
    g_all : float
        Gamma of all the episode's candidates (finite, positive).

    Examples
    --------
    >>> round(log_gamma(0.2, 0.1), 6), log_gamma(float("inf"), 0.1), log_gamma(0.05, 0.1)
    (0.693147, 10.0, 0.0)
    """
    if not math.isfinite(g):
        return LOG_GAMMA_CAP
    return float(min(max(math.log(g / g_all), 0.0), LOG_GAMMA_CAP))


@dataclass
class Episode:
    """One episode's part and candidates, padded to ``max_candidates``.

    Attributes
    ----------
    part : Part or Mesh
    cands : Candidates or SpatialCandidates
        The valid candidates (at most ``max_candidates``, a seeded subset if more).
    index : numpy.ndarray
        Which of the part's candidates were kept.
    problem : CoverProblem
        Cover problem on the kept candidates.
    target : float
        Gamma to reach: ``(1 + tolerance) Gamma_all`` of the kept candidates.
    features : numpy.ndarray, shape (max_candidates, kind.n_features)
        Static features (selected column zero), float32, padded rows zero.

    Examples
    --------
    >>> from planner import Part
    >>> ep = draw_episode(np.random.default_rng(0), [Part.builtin("triangle")], 16, 0.3,
    ...                   0.025, 0.1)
    >>> ep.n, ep.gradients.shape, ep.features.shape, ep.features.dtype.name
    (6, (6, 3), (16, 9), 'float32')
    >>> ep.features[:, -1].tolist() == [1.0] * 6 + [0.0] * 10  # the valid flags
    True
    >>> round(ep.target / ep.problem.gamma_all, 9)
    1.1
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
        """Weighted gradients of the kept candidates, shape (n, d) (d = 3, or 6 for meshes)."""
        return self.cands.gradients[self.index]


def _resolve(spec, rng: np.random.Generator) -> Part:
    if isinstance(spec, Part):
        return spec
    if spec == "random":
        n = int(rng.integers(12, 80))
        return Part.builtin(f"random:{n}:{int(rng.integers(0, 2**31 - 1))}")
    return Part.resolve(str(spec))


def _planar_spec(spec) -> Part | str:
    if isinstance(spec, Part) or spec == "random":
        return spec
    return Part.resolve(str(spec))


def _planar_geometry(part: Part, cands: Candidates, index: np.ndarray) -> np.ndarray:
    R = part.radius
    return np.hstack(
        [cands.gradients[index], (cands.contacts[index] - part.centroid) / R, cands.normals[index]]
    )


@dataclass(frozen=True)
class EpisodeKind:
    """What differs between the planar and the spatial environments' episodes.

    Attributes
    ----------
    name : str
    pose : planner.core.pose.PoseSpace
        The planner's pose space of this kind of part: its coordinates, and which are
        rotations (weighted by the part radius R).
    n_features : int
        Per-candidate features: the geometry columns, then selected, then valid.
    default_parts : tuple
        Drawn from when the env is given no parts.
    resolve_spec : callable
        ``spec -> part`` at construction (``"random"`` may stay a string, drawn per
        episode); raises ``PartError`` for a spec that names no part.
    draw_part : callable
        ``(resolved spec, rng) -> part`` per episode.
    candidates : callable
        ``(part, sigma) -> candidates`` (raises ``PlanError`` or ``PartError``).
    geometry : callable
        ``(part, candidates, index) -> (len(index), n_features - 2)`` array: gradient,
        contact relative to the centroid over R, outward normal.

    Examples
    --------
    >>> from envs.spatial_episode import SPATIAL
    >>> [(k.name, k.pose_dim, k.n_features, k.selected_column) for k in (PLANAR, SPATIAL)]
    [('planar', 3, 9, 7), ('spatial', 6, ..., ...)]
    >>> SPATIAL.weights(2.0).tolist()
    [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    """

    name: str
    pose: PoseSpace
    n_features: int
    default_parts: tuple
    resolve_spec: Callable
    draw_part: Callable
    candidates: Callable
    geometry: Callable

    @property
    def pose_dim(self) -> int:
        """Coordinates of a pose displacement: 3 ``(x, y, theta)`` or 6 ``(x, y, z, r)``."""
        return self.pose.dim

    @property
    def selected_column(self) -> int:
        """The feature column flagging chosen (or read) candidates."""
        return self.n_features - 2

    def weights(self, radius: float) -> np.ndarray:
        """Per-coordinate weights of the pose metric: 1 for translations, R for rotations.

        Examples
        --------
        >>> PLANAR.weights(2.0).tolist()
        [1.0, 1.0, 2.0]
        """
        return self.pose.scale(float(radius))


#: Planar polygons (``planner.planar.part.Part``) and their candidates (``planner.planar.probes``).
PLANAR = EpisodeKind(
    name="planar",
    pose=PLANAR_POSE,
    n_features=FEATURES,
    default_parts=DEFAULT_PARTS,
    resolve_spec=_planar_spec,
    draw_part=lambda spec, rng: _resolve(spec, rng),
    candidates=candidates,
    geometry=_planar_geometry,
)


def _cached_candidates(kind: EpisodeKind, part, sigma: float, cache: dict | None):
    # Keyed by identity, with the part kept in the entry: a recycled id() never matches.
    if cache is None:
        return kind.candidates(part, sigma)
    hit = cache.get(id(part))
    if hit is None or hit[0] is not part:
        hit = (part, kind.candidates(part, sigma))
        cache[id(part)] = hit
    return hit[1]


def draw_episode(
    rng: np.random.Generator,
    parts: Sequence,
    max_candidates: int,
    sigma: float,
    eps: float,
    tolerance: float,
    tries: int = 20,
    kind: EpisodeKind = PLANAR,
    cache: dict | None = None,
) -> Episode:
    """Draw a part (redrawing ones that admit no constraining candidates) and pad.

    Parameters
    ----------
    rng : numpy.random.Generator
    parts : sequence
        Resolved specs (``kind.resolve_spec``).
    max_candidates : int
    sigma, eps, tolerance : float
    tries : int
    kind : EpisodeKind
        :data:`PLANAR` (the default) or :data:`envs.spatial_episode.SPATIAL`.
    cache : dict, optional
        Candidates per part object, reused across calls (they depend on the part and
        sigma only; give one cache per sigma). Random parts are new objects every draw.

    Returns
    -------
    Episode

    Raises
    ------
    PlanError
        No part in ``tries`` draws admits a constraining candidate set.

    Examples
    --------
    With more candidates than ``max_candidates`` a seeded subset is kept; a cache
    makes the next draw of the same part reuse its candidates:

    >>> from planner import Part
    >>> part = Part.builtin("l-bracket")
    >>> cache = {}
    >>> ep = draw_episode(np.random.default_rng(0), [part], 4, 0.3, 0.025, 0.1, cache=cache)
    >>> len(ep.cands) > 4, ep.n, ep.index.tolist() == sorted(ep.index.tolist()), len(cache)
    (True, 4, True, 1)
    >>> again = draw_episode(np.random.default_rng(1), [part], 4, 0.3, 0.025, 0.1, cache=cache)
    >>> again.cands is ep.cands
    True
    """
    last = None
    for _ in range(tries):
        spec = parts[int(rng.integers(0, len(parts)))]
        try:
            part = kind.draw_part(spec, rng)
            # Parts drawn anew (random polygons) are never cached: the cache would grow.
            cands = _cached_candidates(kind, part, sigma, cache if part is spec else None)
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
        feats = np.zeros((max_candidates, kind.n_features), np.float32)
        feats[: len(index), : kind.n_features - 2] = kind.geometry(part, cands, index)
        feats[: len(index), kind.n_features - 1] = 1.0
        np.clip(feats, -FEATURE_BOUND, FEATURE_BOUND, out=feats)
        return Episode(part, cands, index, problem, (1 + tolerance) * problem.gamma_all, feats)
    raise PlanError(f"no usable part in {tries} draws: {last}")
