"""Candidate conveyor layouts: beams (or light grids) at lateral offsets, as cover elements.

Each element of the cover is one beam, or one light grid of ``array`` beams at
``pitch`` (all or none), placed on a lattice of lateral offsets at ``resolution``
inside mounting zones; single beams also sit at the middle of every free gap between
the vertices' exclusion strips that the lattice steps over. An element brings every
valid reading of its beams (:func:`planner.conveyor.beams.beam_readings`). A single
beam is a candidate only where it is valid; in a grid, a beam that is not valid at
that placement (it passes too near a vertex, or misses the part) is *ignored*: the
grid's other beams still count, and the ignored ones are listed so the reader drops
their readings too.

Spacing
-------
Physical layouts need beams ``min_spacing`` apart. Dropping beams after the cover can
break its certificate, so the spacing is a conflict constraint of the cover instead:
each element occupies the span of its beams, widened by ``min_spacing / 2`` on each
side, and two elements whose widened spans overlap conflict. Spans on a line form an
interval graph, whose maximal cliques are "the spans holding the left end of some
span": one ``sum x <= 1`` row per clique encodes every conflict exactly
(:func:`conflict_cliques`). Grids always conflict when their spans overlap.

Examples
--------
>>> from planner.planar.part import Part
>>> lc = layout_candidates(Part.builtin("rectangle"), 30.0, sigma=0.3, resolution=1.0)
>>> lc.n_elements > 10, set(lc.kinds) == {"entry", "exit"}
(True, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.conveyor.beams import BeamReadings, beam_readings, belt_axes, lateral_extent
from planner.core.displacement import motion_bound, parse_norm
from planner.core.pose import PLANAR_POSE
from planner.errors import PlanError
from planner.planar.part import Part
from planner.planar.probes import Probe
from planner.plans.candidates import CandidateSet

__all__ = [
    "LayoutCandidates",
    "layout_candidates",
    "conflict_cliques",
    "parse_zones",
    "check_grid",
    "READINGS",
]

#: Which readings a beam contributes: every crossing, or its leading-edge entry only.
READINGS = ("all", "entry")

#: Default lattice: this many candidate offsets across the part's lateral extent.
_DEFAULT_OFFSETS = 200
# Least and largest beam cost (see _zone_costs).
_COST_RANGE = (1e-6, 1e6)


@dataclass(frozen=True, eq=False)
class LayoutCandidates(CandidateSet):
    """Cover elements of a conveyor layout and their readings.

    The fields of :class:`~planner.plans.candidates.CandidateSet`, one row per reading
    (``part``, sigma, norm; starts, directions, contacts, normals of shape (n, 2);
    gradients (n, 3) over :data:`~planner.core.pose.PLANAR_POSE`), and:

    Attributes
    ----------
    probes : list of Probe
        Every reading of every element, element by element (``lc[i]`` is ``probes[i]``).
    kinds : list of str
        "entry" or "exit" per reading.
    speed_gradients : numpy.ndarray, shape (n,)
        d reading / d (relative speed error) per reading (clock stamps).
    groups : list of numpy.ndarray
        Reading indices per element (a partition).
    offsets : list of numpy.ndarray
        Beam offsets per element (one for a single beam, ``array`` for a grid).
    ignored : list of numpy.ndarray
        Offsets of a grid's beams whose readings are not used at that placement.
    beam_readings : list of list of int
        Per element, per used beam, its reading indices.
    costs : numpy.ndarray
    spans : numpy.ndarray, shape (n_elements, 2)
        Lateral span of each element's beams.
    zones : list of tuple
    resolution : float

    Examples
    --------
    Single beams on a 1 mm lattice across the rectangle at 30 degrees: each element is
    one beam with its entry and exit readings:

    >>> from planner.planar.part import Part
    >>> lc = layout_candidates(Part.builtin("rectangle"), 30.0, sigma=0.3, resolution=1.0)
    >>> lc.n_elements, len(lc.probes), lc.gradients.shape, len(lc)
    (38, 76, (76, 3), 76)
    >>> lc.offsets[0].tolist(), lc.groups[0].tolist(), lc.kinds[:2], lc.spans[0].tolist()
    ([-19.0], [0, 1], ['entry', 'exit'], [-19.0, -19.0])
    """

    pose = PLANAR_POSE

    probes: list
    kinds: list
    speed_gradients: np.ndarray
    groups: list
    offsets: list
    ignored: list
    beam_readings: list
    costs: np.ndarray
    spans: np.ndarray
    zones: list
    resolution: float

    @property
    def n_elements(self) -> int:
        """Number of candidate elements."""
        return len(self.groups)

    def __getitem__(self, i: int) -> Probe:
        return self.probes[i]


def parse_zones(zones, extent: tuple[float, float]) -> list[tuple[float, float]]:
    """Mounting zones as sorted (lo, hi) pairs; None: the part's lateral extent.

    Parameters
    ----------
    zones : sequence of (lo, hi) or None
        Lateral offset ranges.
    extent : (float, float)
        The default zone (the part's lateral extent).

    Raises
    ------
    PlanError
        A zone that is not two finite numbers with lo < hi.

    Examples
    --------
    >>> parse_zones(None, (0.0, 25.0)), parse_zones([(5, 9), [0, 2]], (0.0, 25.0))
    ([(0.0, 25.0)], [(0.0, 2.0), (5.0, 9.0)])
    >>> parse_zones([(3, 1)], (0.0, 25.0))
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: a zone must have finite ends with lo < hi, got (3, 1)
    """
    if zones is None:
        return [tuple(extent)]
    out = []
    for z in zones:
        try:
            lo, hi = (float(v) for v in z)
        except (TypeError, ValueError):
            raise PlanError(f"a zone must be a pair (lo, hi) of offsets, got {z!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise PlanError(f"a zone must have finite ends with lo < hi, got {z!r}")
        out.append((lo, hi))
    if not out:
        raise PlanError("zones: give at least one (lo, hi) range")
    return sorted(out)


def _zone_costs(beam_cost, n_zones: int) -> np.ndarray:
    costs = (
        np.broadcast_to(np.asarray(beam_cost, float), (n_zones,))
        if np.ndim(beam_cost) == 0
        else np.asarray(beam_cost, float)
    )
    if costs.shape != (n_zones,) or not (np.isfinite(costs).all() and (costs > 0).all()):
        raise PlanError(f"beam_cost must be a positive number or one per zone ({n_zones})")
    # Costs are relative; beyond this range the cover's sums and ratios over- and
    # underflowed (1e308 and 1e-308 leaked numpy's warnings).
    if not ((costs >= _COST_RANGE[0]) & (costs <= _COST_RANGE[1])).all():
        raise PlanError(
            f"beam_cost must lie between {_COST_RANGE[0]:g} and {_COST_RANGE[1]:g} (costs are "
            f"relative: scale them), got {', '.join(f'{c:g}' for c in costs)}"
        )
    return np.array(costs, float)


def layout_candidates(
    part: Part,
    direction_deg: float,
    sigma: float,
    norm: str = "2",
    zones: Sequence[Sequence[float]] | None = None,
    resolution: float | None = None,
    step: float = 0.0,
    array: int | None = None,
    pitch: float | None = None,
    beam_cost: float | Sequence[float] = 1.0,
    readings: str = "all",
) -> LayoutCandidates:
    """Candidate beams (or grids) on a lattice of offsets in the zones, with their readings.

    Parameters
    ----------
    part : Part
    direction_deg : float
        Belt direction in the part's nominal frame.
    sigma : float
    norm : {"1", "2", "inf"}
    zones : sequence of (lo, hi), optional
        Lateral ranges where sensors can be mounted (default: the part's extent,
        widened by a grid's length for grids).
    resolution : float, optional
        Lattice step of candidate offsets (default: the extent / 200).
    step : float
        Scan step (:func:`planner.conveyor.beams.scan_step`) for the crossing gaps.
    array : int, optional
        Beams per light grid; None for single beams.
    pitch : float, optional
        Grid pitch (required with ``array``).
    beam_cost : float or sequence of float
        Cost per element (beam, or grid), or one per zone.
    readings : {"all", "entry"}
        Every crossing, or only each beam's leading-edge entry.

    Returns
    -------
    LayoutCandidates

    Raises
    ------
    PlanError
        Bad zones, costs, array or pitch, or no valid candidate in the zones.

    Examples
    --------
    Two mounting zones with their own beam costs, and light grids of 4 beams at pitch 2
    (a grid's beams that miss the part are ignored, not fatal):

    >>> from planner.planar.part import Part
    >>> part = Part.builtin("rectangle")
    >>> lc = layout_candidates(part, 30.0, 0.3, resolution=1.0,
    ...                        zones=[(-20, -10), (10, 20)], beam_cost=[1.0, 2.0])
    >>> lc.n_elements, sorted(set(lc.costs.tolist()))
    (21, [1.0, 2.0])
    >>> grids = layout_candidates(part, 30.0, 0.3, resolution=1.0, array=4, pitch=2.0)
    >>> grids.offsets[0].tolist(), grids.ignored[0].tolist()
    ([-25.0, -23.0, -21.0, -19.0], [-25.0, -23.0, -21.0])
    >>> layout_candidates(part, 30.0, 0.3, zones=[(100, 200)])
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: no valid beam in the zones: none reaches the part, which across ...
    """
    lay, costs_by_zone = _check_inputs(
        part, direction_deg, sigma, norm, zones, resolution, array, pitch, beam_cost, readings
    )
    beam = _beam_cache(part, direction_deg, sigma, norm, step)
    found = _Elements(readings)
    walked = False
    for zi, (lo, hi) in enumerate(lay.zones):
        starts = lay.lattice(lo, hi)
        walked = walked or bool(starts)
        if lay.singles:
            gaps = _gap_midpoints(part, lay.lateral, lo, hi, lay.h, starts)
            starts = sorted(set(starts) | set(gaps))
        for o0 in starts:
            beams = [beam(o0 + i * lay.pitch) for i in range(lay.n_beams)]
            found.add(beams, lay.singles, costs_by_zone[zi], (o0, o0 + lay.length))
    _check_found(lay, walked, found, direction_deg, sigma)
    return found.candidates(part, float(sigma), parse_norm(norm), lay)


# -- the stages of layout_candidates() --------------------------------------------------
@dataclass(frozen=True)
class _Lattice:
    """The checked layout options: where the lattice of element starts runs."""

    lateral: np.ndarray  # the belt's lateral axis a
    extent: tuple[float, float]  # the part's lateral extent along a
    singles: bool  # single beams (else light grids)
    n_beams: int
    pitch: float  # 0 for single beams
    length: float  # an element's span: (n_beams - 1) pitch
    zones: list
    resolution: float
    h: float  # how far a part point moves over the sigma-ball

    def lattice(self, lo: float, hi: float) -> list:
        """Lattice offsets of element starts in the zone [lo, hi] that may be valid."""
        step, length, (e0, e1) = self.resolution, self.length, self.extent
        first, last = math.ceil(lo / step - 1e-9), math.floor((hi - length) / step + 1e-9)
        # Only starts where some beam comes within h of the part can be valid: the rest
        # of a wide zone is skipped, not walked (--zone=-1e11:1e11 stepped 1e12 offsets).
        first = max(first, math.floor((e0 - self.h - length) / step) - 1)
        last = min(last, math.ceil((e1 + self.h) / step) + 1)
        return [k * step for k in range(first, last + 1)]


def _check_inputs(
    part: Part, direction_deg, sigma, norm, zones, resolution, array, pitch, beam_cost, readings
):
    """Range checks of the options (readings, array, pitch, zones, costs, resolution, grid).

    Returns the lattice and the element cost of each zone.
    """
    if readings not in READINGS:
        raise PlanError(f"readings must be one of {', '.join(READINGS)}, got {readings!r}")
    _, a = belt_axes(direction_deg)
    extent = lateral_extent(part, a)
    n_beams = 1
    if array is not None:
        if isinstance(array, bool) or not isinstance(array, int | np.integer) or array < 1:
            raise PlanError(f"array must be a positive number of beams, got {array!r}")
        if pitch is None or not (math.isfinite(pitch) and pitch > 0):
            raise PlanError(f"a light grid needs a positive pitch, got {pitch!r}")
        n_beams = int(array)
    length = (n_beams - 1) * (pitch or 0.0)
    default = (extent[0] - length, extent[1] + length) if array is not None else extent
    zone_list = parse_zones(zones, default)
    costs_by_zone = _zone_costs(beam_cost, len(zone_list))
    if resolution is None:
        resolution = (extent[1] - extent[0]) / _DEFAULT_OFFSETS
    if not (math.isfinite(resolution) and resolution > 0):
        raise PlanError(f"resolution must be a positive length, got {resolution!r}")
    h = motion_bound(sigma, parse_norm(norm))
    if array is not None:
        check_grid(n_beams, float(pitch), extent, h, resolution, units=part.units)
    singles = array is None
    lay = _Lattice(a, extent, singles, n_beams, pitch or 0.0, length, zone_list, resolution, h)
    return lay, costs_by_zone


def _beam_cache(part: Part, direction_deg, sigma, norm, step):
    """``beam(offset)``: that beam's readings, each offset computed once (grids overlap)."""
    cache: dict[float, BeamReadings] = {}

    def beam(o: float) -> BeamReadings:
        key = round(o, 12)
        if key not in cache:
            cache[key] = beam_readings(part, o, direction_deg, sigma, norm, step)
        return cache[key]

    return beam


class _Elements:
    """The elements found so far and their readings, in the order of their offsets."""

    def __init__(self, readings: str) -> None:
        self.readings = readings
        self.probes, self.kinds, self.speed = [], [], []
        self.groups, self.offsets, self.ignored, self.per_beam = [], [], [], []
        self.costs, self.spans = [], []

    def add(self, beams: list, singles: bool, cost: float, span: tuple) -> None:
        """One element of these beams, unless none is valid (or a single beam is not)."""
        used = [bm for bm in beams if bm.valid]
        if not used or (singles and not beams[0].valid):
            return
        idx, rows = [], []
        for bm in used:
            take = 1 if self.readings == "entry" else len(bm.probes)
            rows.append(list(range(len(self.probes), len(self.probes) + take)))
            idx.extend(rows[-1])
            self.probes.extend(bm.probes[:take])
            self.kinds.extend(bm.kinds[:take])
            self.speed.extend(bm.speed_gradient[:take].tolist())
        self.groups.append(np.array(idx, int))
        self.offsets.append(np.array([bm.offset for bm in beams]))
        self.ignored.append(np.array([bm.offset for bm in beams if not bm.valid]))
        self.per_beam.append(rows)
        self.costs.append(cost)
        self.spans.append(span)

    def candidates(self, part: Part, sigma: float, norm: str, lay: _Lattice) -> LayoutCandidates:
        """The candidate set: every reading's probe as the shared arrays, and the elements."""

        def rows(name: str) -> np.ndarray:
            width = lay.lateral.size if name != "gradient" else LayoutCandidates.pose.dim
            return np.array([getattr(p, name) for p in self.probes]).reshape(-1, width)

        return LayoutCandidates(
            part,
            sigma,
            norm,
            rows("start"),
            rows("direction"),
            rows("contact"),
            rows("normal"),
            rows("gradient"),
            probes=self.probes,
            kinds=self.kinds,
            speed_gradients=np.array(self.speed, float),
            groups=self.groups,
            offsets=self.offsets,
            ignored=self.ignored,
            beam_readings=self.per_beam,
            costs=np.array(self.costs, float),
            spans=np.array(self.spans, float).reshape(-1, 2),
            zones=lay.zones,
            resolution=float(lay.resolution),
        )


def _check_found(lay: _Lattice, walked: bool, found: _Elements, direction_deg, sigma) -> None:
    """Refuse zones the lattice never reached, or where no candidate was valid."""
    if not walked:
        raise PlanError(
            f"no valid beam in the zones: none reaches the part, which across a belt at "
            f"{float(direction_deg):g} deg spans offsets {lay.extent[0]:.6g} to "
            f"{lay.extent[1]:.6g}"
        )
    if not found.groups:
        raise PlanError(
            f"no valid beam in the zones for belt direction {float(direction_deg):g} deg "
            f"at sigma {sigma:g}: every candidate offset passes too near a vertex"
        )


def check_grid(
    array: int,
    pitch: float,
    extent: tuple[float, float],
    h: float,
    resolution: float | None = None,
    names: dict | None = None,
    units: str = "",
) -> None:
    """Refuse a light grid far wider than the part, or finer than the candidate lattice.

    At most ``floor((width + 2 h) / pitch) + 1`` beams of a grid can cross the part at
    once (width: its lateral extent; h: how far a point moves over the sigma-ball); a
    grid of more than twice that many is refused, for its other beams never cross the
    part at any placement worth a candidate. A pitch finer than the lattice step puts
    more beams across the part than candidate offsets. Both are refused before any
    beam is computed (found by review: ``--array 100000 --pitch 1`` ran for minutes).

    Parameters
    ----------
    array : int
        Beams per grid.
    pitch : float
    extent : (float, float)
        The part's lateral extent (:func:`planner.conveyor.beams.lateral_extent`).
    h : float
        The sigma-ball's motion bound.
    resolution : float, optional
        Lattice step of the candidate offsets (default: :func:`layout_candidates`'s).
    names : dict, optional
        How the messages name ``array`` and ``pitch`` (``{"array": "--array", ...}``).
    units : str, optional
        For the messages.

    Raises
    ------
    PlanError

    Examples
    --------
    >>> check_grid(8, 2.0, (0.0, 25.0), 0.4, 0.125)  # 13 beams can cross: fine
    >>> check_grid(100000, 1.0, (0.0, 25.0), 0.4, 0.125)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: array 100000 at pitch 1 spans 99999, more than twice the part's \
width across the belt (25): at most 26 of its beams cross the part at once; use 52 or fewer
    >>> check_grid(8, 0.01, (0.0, 25.0), 0.4, 0.125, names={"pitch": "--pitch"})
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: --pitch 0.01 is finer than the candidate offsets' step (0.125, \
1/200 of the part's width across the belt by default)
    """
    name = {"array": "array", "pitch": "pitch"} | dict(names or {})
    unit = f" {units}" if units else ""
    width = extent[1] - extent[0]
    if resolution is None:
        resolution = width / _DEFAULT_OFFSETS
    if pitch < resolution:
        raise PlanError(
            f"{name['pitch']} {pitch:g}{unit} is finer than the candidate offsets' step "
            f"({resolution:g}{unit}, 1/{_DEFAULT_OFFSETS} of the part's width across the belt by "
            "default)"
        )
    if pitch > width + 2.0 * h:
        # One beam at a time crosses the part: single beams are the same layout, and the
        # grid's span walked a lattice of 1e300 / step offsets (--pitch 1e300 hung).
        raise PlanError(
            f"{name['pitch']} {pitch:g}{unit} is wider than the part across the belt "
            f"({width + 2.0 * h:.4g}{unit} with its motion): no two of the grid's beams cross "
            "it at once; plan single beams instead"
        )
    crossing = math.floor((width + 2.0 * h) / pitch) + 1
    if array > 2 * crossing:
        raise PlanError(
            f"{name['array']} {array} at {name['pitch']} {pitch:g} spans "
            f"{(array - 1) * pitch:g}{unit}, more than twice the part's width across the belt "
            f"({width:.4g}{unit}): at most {crossing} of its beams cross the part at once; "
            f"use {2 * crossing} or fewer"
        )


def _gap_midpoints(part: Part, lateral, lo: float, hi: float, h: float, lattice) -> list:
    """Midpoints of the free gaps between vertex exclusion strips that hold no lattice point.

    On parts with many vertices the strips ``|a . v - o| <= h`` leave narrow gaps a
    lattice can step over; each such gap gets one candidate at its middle.
    """
    proj = np.sort(part.vertices @ lateral)
    left, right = proj[:-1] + h, proj[1:] - h
    keep = (right > left) & (right > lo) & (left < hi)
    grid = np.asarray(lattice, float)
    out = []
    for g0, g1 in zip(left[keep], right[keep], strict=True):
        if not ((grid > g0) & (grid < g1)).any():
            mid = 0.5 * (g0 + g1)
            if lo <= mid <= hi:
                out.append(float(mid))
    return out


def conflict_cliques(spans: np.ndarray, min_spacing: float, grids: bool) -> list[np.ndarray]:
    """Maximal cliques of the conflict (interval) graph of the elements' spans.

    Two elements conflict when their spans come closer than ``min_spacing`` (or overlap,
    for grids). Each clique is the set of widened spans holding some span's left end;
    one ``sum x <= 1`` per clique is the whole conflict structure. Cliques of one
    element are dropped.

    Examples
    --------
    >>> spans = np.array([[0.0, 0.0], [1.0, 1.0], [2.4, 2.4]])
    >>> [c.tolist() for c in conflict_cliques(spans, 1.5, grids=False)]
    [[0, 1], [1, 2]]
    """
    spans = np.asarray(spans, float).reshape(-1, 2)
    if min_spacing <= 0 and not grids:
        return []
    half = 0.5 * float(min_spacing)
    # Spacing exactly min_spacing is allowed: shrink the widened spans by a hair.
    slack = 1e-9 * max(1.0, float(np.abs(spans).max(initial=0.0)))
    lo, hi = spans[:, 0] - half + slack, spans[:, 1] + half - slack
    if min_spacing <= 0:  # grids only: their own spans must not overlap
        lo, hi = spans[:, 0] - slack, spans[:, 1] + slack
    out, seen = [], set()
    for x in np.unique(lo):
        members = np.flatnonzero((lo <= x) & (hi > x) | (lo == x))
        key = tuple(members.tolist())
        if len(members) > 1 and key not in seen:
            seen.add(key)
            out.append(members)
    # Keep maximal cliques only (a clique inside another adds nothing).
    sets = [set(c.tolist()) for c in out]
    return [
        c
        for i, c in enumerate(out)
        if not any(i != j and sets[i] < sets[j] for j in range(len(out)))
    ]
