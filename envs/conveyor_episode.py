"""Conveyor episodes: a part, a belt direction, and the candidate beams across the belt.

Examples
--------
>>> import numpy as np
>>> ep = draw_conveyor_episode(np.random.default_rng(0), ["rectangle"], 32, 0.3, 0.1, 0.1, 30.0)
>>> ep.direction_deg == 30.0 and len(ep.index) > 0
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envs.episode import FEATURE_BOUND, _resolve
from planner.conveyor.beams import belt_axes, lateral_extent
from planner.conveyor.layout import LayoutCandidates, conflict_cliques, layout_candidates
from planner.cover import CoverProblem
from planner.errors import PartError, PlanError
from planner.planar.part import Part

__all__ = ["ConveyorEpisode", "draw_conveyor_episode", "BEAM_FEATURES"]

#: Per-beam features: normalised offset, readings / READINGS_SCALE, RMS gradient (3),
#: the first reading's gradient (3), chosen, valid.
BEAM_FEATURES = 10
# A beam's reading count is reported over this scale (a convex part gives 2).
READINGS_SCALE = 8.0
# Gamma is compared with the target up to this relative rounding slack (as ProbePlacement).
TARGET_RTOL = 1e-9


@dataclass
class ConveyorEpisode:
    """One episode's part, belt direction and candidate beams, padded to ``max_candidates``.

    Attributes
    ----------
    part : Part
    direction_deg : float
        Belt direction in the part's nominal frame.
    layout : LayoutCandidates
        Every candidate beam of the lattice (before any subsampling).
    index : numpy.ndarray
        Which layout elements are the episode's candidates (sorted by offset).
    problem : CoverProblem
        Cover problem on the kept beams (groups: their readings).
    target : float
        ``(1 + tolerance) Gamma_all`` of the kept beams.
    offsets : numpy.ndarray
        Lateral offset of each kept beam.
    cliques : list of numpy.ndarray
        Spacing conflicts among the kept beams (empty without ``min_spacing``).
    features : numpy.ndarray, shape (max_candidates, BEAM_FEATURES)
        Static features (chosen column zero), float32, padded rows zero.

    Examples
    --------
    Beams across a belt at 30 degrees to the rectangle: each crosses the convex part
    twice (an entry and an exit), and beams closer than ``min_spacing`` conflict:

    >>> from planner import Part
    >>> ep = draw_conveyor_episode(np.random.default_rng(0), [Part.builtin("rectangle")],
    ...                            16, 0.3, 0.025, 0.1, direction_deg=30.0, min_spacing=5.0)
    >>> ep.n, ep.problem.G.shape, ep.readings_of([0, 1]).tolist()
    (16, (32, 3), [0, 1, 2, 3])
    >>> bool(np.all(np.diff(ep.offsets) > 0)), ep.cliques[0].tolist()
    (True, [0, 1])
    """

    part: Part
    direction_deg: float
    layout: LayoutCandidates
    index: np.ndarray
    problem: CoverProblem
    target: float
    offsets: np.ndarray
    cliques: list
    features: np.ndarray

    @property
    def n(self) -> int:
        """Number of real (unpadded) candidate beams."""
        return len(self.index)

    def readings_of(self, beams: Sequence[int]) -> np.ndarray:
        """Reading rows of ``problem.G`` taken by the kept beams ``beams``."""
        return self.problem.probes_of(np.asarray(list(beams), int))


def _features(ep_part: Part, lc: LayoutCandidates, index, direction_deg, max_candidates):
    """Static per-beam features of the kept beams (class docstring), padded rows zero."""
    feats = np.zeros((max_candidates, BEAM_FEATURES), np.float32)
    lo, hi = lateral_extent(ep_part, belt_axes(direction_deg)[1])
    G = lc.gradients
    for row, e in enumerate(index):
        g = G[lc.groups[e]]
        feats[row, 0] = 2.0 * (float(lc.offsets[e][0]) - lo) / (hi - lo) - 1.0
        feats[row, 1] = len(g) / READINGS_SCALE
        feats[row, 2:5] = np.sqrt((g * g).mean(0))
        feats[row, 5:8] = g[0]
        feats[row, 9] = 1.0
    # Oblique crossings have large gradients: clip honestly to the Box.
    np.clip(feats, -FEATURE_BOUND, FEATURE_BOUND, out=feats)
    return feats


def draw_conveyor_episode(
    rng: np.random.Generator,
    parts: Sequence,
    max_candidates: int,
    sigma: float,
    eps: float,
    tolerance: float,
    direction_deg: float | None = None,
    step: float = 0.0,
    min_spacing: float = 0.0,
    tries: int = 20,
    cache: dict | None = None,
) -> ConveyorEpisode:
    """Draw a part and a belt direction whose beams constrain the pose, and pad.

    The lattice step is the part's lateral extent over ``max_candidates``; where the
    lattice and the gap midpoints give more valid beams than that, a seeded subset is
    kept. A direction that leaves the pose unobservable is redrawn (with a fixed
    ``direction_deg``, the part is).

    Parameters
    ----------
    cache : dict, optional
        Layouts (and whole episodes, when no subset is drawn) by (index in ``parts``,
        direction), for callers that draw from the same ``parts`` with the same other
        arguments every time. The generator is drawn from exactly as without it.

    Raises
    ------
    PlanError
        No draw in ``tries`` gives a constraining layout.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> rng = np.random.default_rng(0)
    >>> ep = draw_conveyor_episode(rng, [Part.builtin("rectangle")], 16, 0.3, 0.025, 0.1)
    >>> ep.n <= 16, len(ep.readings_of(range(ep.n))) == len(ep.problem.G)
    (True, True)
    >>> bool(ep.target == 1.1 * ep.problem.gamma_all)
    True
    """
    last = None
    for _ in range(tries):
        k = int(rng.integers(0, len(parts)))
        spec = parts[k]
        deg = float(rng.uniform(0.0, 360.0)) if direction_deg is None else float(direction_deg)
        # A "random" spec is a new polygon every draw; a drawn direction never repeats.
        key = None if cache is None or spec == "random" else (k, deg)
        hit = cache.get(key) if key is not None else None
        if isinstance(hit, ConveyorEpisode):
            return hit
        if isinstance(hit, Exception):
            last = hit
            continue
        try:
            part, lc = (
                hit if hit is not None else _layout(spec, rng, deg, sigma, step, max_candidates)
            )
        except (PartError, PlanError) as exc:
            last = exc
            if key is not None:
                cache[key] = exc
            continue
        full = lc.n_elements <= max_candidates
        index = np.arange(lc.n_elements)
        if not full:
            index = np.sort(rng.choice(lc.n_elements, max_candidates, replace=False))
        ep = _episode(part, deg, lc, index, eps, tolerance, min_spacing, max_candidates)
        if key is not None:
            cache[key] = ep if full else (part, lc)
        if isinstance(ep, PlanError):
            last = ep
            continue
        return ep
    raise PlanError(f"no usable part and belt direction in {tries} draws: {last}")


def _layout(spec, rng, deg: float, sigma: float, step: float, max_candidates: int):
    """The part of ``spec`` and its candidate beams at belt direction ``deg``."""
    part = _resolve(spec, rng)
    lo, hi = lateral_extent(part, belt_axes(deg)[1])
    return part, layout_candidates(
        part, deg, sigma, resolution=(hi - lo) / max_candidates, step=step
    )


def _episode(part, deg, lc, index, eps, tolerance, min_spacing, max_candidates):
    """The episode of the kept beams ``index``, or a PlanError if they leave the pose free."""
    groups, start = [], 0
    for e in index:
        groups.append(np.arange(start, start + len(lc.groups[e])))
        start += len(lc.groups[e])
    rows = np.concatenate([lc.groups[e] for e in index])
    problem = CoverProblem(lc.gradients[rows], eps, groups=groups)
    if not math.isfinite(problem.gamma_all):
        return PlanError(f"belt direction {deg:g} deg leaves the pose unobservable")
    offsets = np.array([float(lc.offsets[e][0]) for e in index])
    cliques = conflict_cliques(np.column_stack([offsets, offsets]), min_spacing, grids=False)
    feats = _features(part, lc, index, deg, max_candidates)
    target = (1.0 + tolerance) * problem.gamma_all
    return ConveyorEpisode(part, deg, lc, index, problem, target, offsets, cliques, feats)
