"""Conveyor break-beams as line probes: crossings, readings, validity and timing (issue 11).

The part rides a belt past beams fixed across it; in the part's frame a beam is a line
probe against the belt, and every crossing of its line with the boundary is one reading
(an entry, or an exit recorded travelling with the belt). A beam is valid when its
crossings cannot change over the sigma-ball and a scan sees each; eps comes from the
scan timing (:data:`EPS_FORMULA`).

Model: docs/theory/conveyor.md#theory-conveyor-model
Readings: docs/theory/conveyor.md#theory-conveyor-readings
Validity: docs/theory/conveyor.md#theory-conveyor-validity
Timing: docs/theory/conveyor.md#theory-conveyor-timing

Examples
--------
>>> from planner.planar.part import Part
>>> part = Part.builtin("rectangle")
>>> timing_eps(200.0, 1000.0)
0.1
>>> beam = beam_readings(part, 5.0, 30.0, sigma=0.3)
>>> beam.kinds, beam.valid
(('entry', 'exit'), True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.core.displacement import motion_bound, parse_norm
from planner.errors import PlanError
from planner.planar.arc_model import EXTEND
from planner.planar.part import Part
from planner.planar.probes import Probe, gradients
from planner.plans.checks import EPS_FLOOR

__all__ = [
    "EPS_FORMULA",
    "BeamReadings",
    "belt_axes",
    "timing_eps",
    "scan_step",
    "check_timing",
    "resolvable_timing",
    "MAX_DEGREES",
    "crossings",
    "exact_crossings",
    "Crossings",
    "corner_vertices",
    "crossing_slopes",
    "beam_readings",
    "crossing_reach",
    "lateral_extent",
]

#: The reading error bound of a conveyor beam: docs/theory/conveyor.md#theory-conveyor-timing.
EPS_FORMULA = "speed / (2 scan_rate) + speed * jitter + 1 / (2 encoder)"

# Safety margin on the validity tests, relative (floating point only).
_MARGIN = 1e-6

#: Largest belt direction accepted, in degrees either way: beyond it the angle's float
#: spacing grows past 1e-10 degree, and above about 1e16 no digit of it is left after
#: the reduction modulo a turn (1e308 was accepted as some direction or other).
MAX_DEGREES = 1e6


def belt_axes(direction_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """The belt direction b and the lateral axis a (b turned a quarter counter-clockwise).

    Examples
    --------
    >>> b, a = belt_axes(90.0)
    >>> b.round(12).tolist(), a.round(12).tolist()
    ([0.0, 1.0], [-1.0, 0.0])
    """
    deg = float(direction_deg)
    if not (math.isfinite(deg) and abs(deg) <= MAX_DEGREES):
        raise PlanError(
            f"belt direction must be a finite angle within +-{MAX_DEGREES:g} degrees, "
            f"got {direction_deg}"
        )
    rad = math.radians(deg)
    b = np.array([math.cos(rad), math.sin(rad)])
    return b, np.array([-b[1], b[0]])


def check_timing(
    speed: float, scan_rate: float, jitter: float = 0.0, encoder: float | None = None
) -> None:
    """Raise :class:`PlanError` naming the first timing input that is out of range.

    Parameters
    ----------
    speed, scan_rate, jitter, encoder
        As for :func:`timing_eps`; the jitter must stay below half a scan period so
        that scans stay in order.

    Examples
    --------
    >>> check_timing(200.0, 1000.0, jitter=1e-4, encoder=100.0)  # fine: returns None
    >>> check_timing(200.0, 1000.0, jitter=0.001)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: jitter 0.001 s must stay below half a scan period (0.0005 s)
    >>> check_timing(-1.0, 1000.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: speed must be a positive number, got -1.0
    """
    for name, value in (("speed", speed), ("scan_rate", scan_rate)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise PlanError(f"{name} must be a positive number, got {value!r}")
    if not (isinstance(jitter, int | float) and math.isfinite(jitter) and jitter >= 0):
        raise PlanError(f"jitter must be a non-negative number of seconds, got {jitter!r}")
    # Scans stay in order only below half a period (theory-conveyor-timing).
    if jitter >= 0.5 / scan_rate:
        raise PlanError(
            f"jitter {jitter:g} s must stay below half a scan period ({0.5 / scan_rate:g} s)"
        )
    if encoder is not None and not (
        isinstance(encoder, int | float) and math.isfinite(encoder) and encoder > 0
    ):
        raise PlanError(f"encoder must be a positive number of counts per unit, got {encoder!r}")


def timing_eps(
    speed: float, scan_rate: float, jitter: float = 0.0, encoder: float | None = None
) -> float:
    """Reading error bound of centred scan stamps: :data:`EPS_FORMULA`.

    Parameters
    ----------
    speed : float
        Belt speed (part units per second); with an unknown speed, its largest value.
    scan_rate : float
        Scans per second.
    jitter : float
        Bound on the delay between a scan's stamp and its beams' sampling (seconds).
    encoder : float, optional
        Encoder counts per part unit; None when positions come from the clock.

    Examples
    --------
    >>> timing_eps(200.0, 1000.0, jitter=1e-4, encoder=100.0)
    0.125
    """
    check_timing(speed, scan_rate, jitter, encoder)
    # Centred encoder stamps err by half a count at most (theory-conveyor-timing).
    quantum = 0.5 / encoder if encoder else 0.0
    # speed / scan_rate first: 2 scan_rate overflowed to inf at 1e308 and eps became 0.
    return 0.5 * (speed / scan_rate) + speed * jitter + quantum


def scan_step(speed: float, scan_rate: float, jitter: float = 0.0) -> float:
    """Largest belt travel between two samples: ``speed / scan_rate + 2 speed jitter``.

    Consecutive crossings of one beam must stay farther apart than this along the belt,
    or a scan could miss a state change (rule 2 of
    docs/theory/conveyor.md#theory-conveyor-validity).

    Parameters
    ----------
    speed : float
        Belt speed (part units per second); with an unknown speed, its largest value.
    scan_rate : float
        Scans per second.
    jitter : float
        Bound on the sampling delay (seconds): two samples can be ``2 jitter`` farther
        apart than a scan period.

    Examples
    --------
    >>> scan_step(200.0, 1000.0), round(scan_step(200.0, 1000.0, jitter=1e-4), 12)
    (0.2, 0.24)
    """
    # 2 (speed jitter), not (2 speed) jitter: 2 * 1e308 overflowed, and inf * 0 is nan.
    return speed / scan_rate + 2.0 * (speed * jitter)


def resolvable_timing(
    speed: float,
    scan_rate: float,
    jitter: float,
    encoder: float | None,
    radius: float,
    units: str = "",
    speed_tolerance: float | None = None,
    sets_eps: bool = True,
    names: dict | None = None,
) -> float | None:
    """The eps the timing sets, once it and the scan step are known to fit the part.

    Checked before any arithmetic on the part (found by review: a speed of 1e308 leaked
    numpy's overflow warnings and was blamed on the belt angle, a scan rate of 1e308 gave
    "eps must be a positive number, got 0.0"):

    - the eps the timing sets (when it sets eps) must be resolvable, at least
      :data:`planner.plans.checks.EPS_FLOOR` times R, and at most R: a reading that
      coarse cannot place the part at all;
    - the scan step (:func:`scan_step`) must be below the part's diameter 2R: a beam's
      entry and exit are at most 2R apart along the belt, so a longer step leaves no
      beam valid.

    Parameters
    ----------
    speed, scan_rate, jitter, encoder
        As for :func:`timing_eps` (checked by :func:`check_timing`).
    radius : float
        The part radius R.
    units : str, optional
        For the messages.
    speed_tolerance : float, optional
        An unknown speed's fraction: the timing is that of the largest speed.
    sets_eps : bool
        False when eps is given: only the scan step is checked.
    names : dict, optional
        How the messages name the inputs (``{"speed": "--speed", ...}``).

    Returns
    -------
    float or None
        The timing's eps (None when ``sets_eps`` is False).

    Raises
    ------
    PlanError
        Naming the timing inputs that set the value out of range.

    Examples
    --------
    >>> resolvable_timing(200.0, 1000.0, 0.0, None, 23.58, "mm")
    0.1
    >>> resolvable_timing(1e308, 1000.0, 0.0, None, 23.58, "mm")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: speed 1e+308 and scan_rate 1000 set eps 5e+304 mm, more than \
the part's radius (23.58 mm)
    >>> resolvable_timing(200.0, 1e308, 0.0, None, 23.58, "mm", names={"speed": "--speed"})
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: --speed 200 and scan_rate 1e+308 set eps 1e-306 mm, below what \
readings resolve (1e-12 of the part radius R = 23.58 mm)
    """
    check_timing(speed, scan_rate, jitter, encoder)
    name = {k: k for k in ("speed", "scan_rate", "jitter", "encoder")} | dict(names or {})
    unit = f" {units}" if units else ""
    # An unknown speed: the timing is that of the largest one (theory-conveyor-timing).
    v = speed * (1.0 + (speed_tolerance or 0.0))
    given = [f"{name['speed']} {speed:g}", f"{name['scan_rate']} {scan_rate:g}"]
    if jitter:
        given.append(f"{name['jitter']} {jitter:g}")
    if encoder is not None:
        given.append(f"{name['encoder']} {encoder:g}")
    who = ", ".join(given[:-1]) + " and " + given[-1]
    eps = None
    if sets_eps:
        eps = timing_eps(v, scan_rate, jitter, encoder)
        if not eps <= radius:  # inf included
            raise PlanError(
                f"{who} set eps {eps:g}{unit}, more than the part's radius ({radius:.4g}{unit})"
            )
        if eps < EPS_FLOOR * radius:
            raise PlanError(
                f"{who} set eps {eps:g}{unit}, below what readings resolve "
                f"({EPS_FLOOR:g} of the part radius R = {radius:g}{unit})"
            )
    step = scan_step(v, scan_rate, jitter)
    # Entry and exit are at most 2R apart along the belt: a longer step fails rule 2.
    if not step < 2.0 * radius:
        raise PlanError(
            f"{who} set a scan step of {step:g}{unit}, more than the part's diameter "
            f"({2 * radius:.4g}{unit}): no beam's entry and exit are a scan apart"
        )
    return eps


def lateral_extent(part: Part, lateral: np.ndarray) -> tuple[float, float]:
    """Smallest and largest lateral offset of the part's vertices.

    Parameters
    ----------
    part : Part
    lateral : numpy.ndarray, shape (2,)
        The lateral axis a (:func:`belt_axes`).

    Examples
    --------
    The 40 x 25 rectangle on a belt along x spans offsets 0 to 25 (its height):

    >>> b, a = belt_axes(0.0)
    >>> lateral_extent(Part.builtin("rectangle"), a)
    (0.0, 25.0)
    """
    s = part.vertices @ lateral
    return float(s.min()), float(s.max())


def crossings(part: Part, offset: float, belt: np.ndarray, lateral: np.ndarray):
    """Crossings of the beam line ``{offset a + t b}`` with the boundary, in travel order.

    Straight edges are crossed where the line meets them; circular arcs where it meets
    their circles, on the arc (not on its chords): :func:`exact_crossings`.

    Parameters
    ----------
    part : Part
    offset : float
        Lateral offset of the beam along ``lateral``.
    belt, lateral : numpy.ndarray, shape (2,)
        The belt direction b and the lateral axis a (:func:`belt_axes`).

    Returns
    -------
    edges : numpy.ndarray of int
        Crossed edge per crossing, first met first (largest ``b . x`` first); on an
        arc, the chord of it nearest the crossing.
    points : numpy.ndarray, shape (m, 2)
        Nominal crossing points.
    clearance : float
        Smallest distance of a corner (a vertex not inside an arc) from the line
        (rule 1 of the validity test).

    Examples
    --------
    A beam at y = 10 across the rectangle on a belt along +x meets the right edge (1)
    first, then the left edge (3):

    >>> b, a = belt_axes(0.0)
    >>> edges, points, clearance = crossings(Part.builtin("rectangle"), 10.0, b, a)
    >>> edges.tolist(), points.tolist(), clearance
    ([1, 3], [[40.0, 10.0], [0.0, 10.0]], 10.0)
    """
    c = exact_crossings(part, offset, belt, lateral)
    return c.edges, c.points, c.clearance


@dataclass(frozen=True, eq=False)
class Crossings:
    """Where one beam line crosses the exact boundary (:func:`exact_crossings`).

    Attributes
    ----------
    edges, features : numpy.ndarray of int, shape (m,)
        Per crossing, in travel order (largest ``b . x`` first): the polygon edge (on an
        arc, its chord nearest the crossing) and the boundary feature.
    points, normals : numpy.ndarray, shape (m, 2)
        Nominal crossing points and the boundary's outward unit normals there (on an
        arc, of its circle).
    clearance : float
        Smallest distance of a corner from the line (``inf`` when there is none).
    arc_offsets : numpy.ndarray, shape (m,)
        Per crossing on an arc, the circle center's distance from the line (NaN on a
        straight edge): how near tangent the line meets the circle.
    arc_gaps : list of (int, float)
        Arcs the line does not cross, and its distance from each.

    Examples
    --------
    >>> b, a = belt_axes(0.0)
    >>> c = exact_crossings(Part.builtin("rectangle"), 10.0, b, a)
    >>> c.edges.tolist(), c.arc_offsets.tolist(), c.arc_gaps
    ([1, 3], [nan, nan], [])
    """

    edges: np.ndarray
    features: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    clearance: float
    arc_offsets: np.ndarray
    arc_gaps: list


def corner_vertices(part: Part) -> np.ndarray:
    """Indices of the vertices that are not inside an arc: the corners a beam must clear.

    A vertex inside an arc is a chord point of the polygon, not of the part (the arc
    runs on its circle there); every vertex of a polygon without arcs is a corner.

    Examples
    --------
    >>> corner_vertices(Part.builtin("rectangle")).tolist()
    [0, 1, 2, 3]
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> corner_vertices(half_disc).tolist()
    [0, 32]
    """
    owner = part.edge_feature
    is_arc = np.array([f.kind == "arc" for f in part.boundary], bool)
    inside = (owner == np.roll(owner, 1)) & is_arc[owner]
    return np.flatnonzero(~inside)


def _arc_lateral_range(arc, lateral: np.ndarray) -> tuple[float, float]:
    """Smallest and largest ``a . x`` over the arc's points."""
    c = float(np.asarray(arc.center) @ lateral)
    alpha = math.atan2(lateral[1], lateral[0])
    angles = [arc.start_angle, arc.end_angle]
    for extreme in (alpha, alpha + math.pi):
        if bool(arc.contains_angle(extreme)):
            angles.append(extreme)
    values = c + arc.radius * np.cos(np.array(angles) - alpha)
    return float(values.min()), float(values.max())


def exact_crossings(part: Part, offset: float, belt: np.ndarray, lateral: np.ndarray) -> Crossings:
    """Crossings of the beam line with the part's exact boundary: edges and arcs on circles.

    Model: docs/theory/conveyor.md#theory-conveyor-arcs

    Examples
    --------
    The rectangle's beam at y = 10 on a belt along +x; and a half disc of radius 10
    crossed at x = 6 on a belt along -y: the line meets the circle at (6, 8), not the
    chord under it:

    >>> b, a = belt_axes(0.0)
    >>> c = exact_crossings(Part.builtin("rectangle"), 10.0, b, a)
    >>> c.edges.tolist(), c.features.tolist(), c.normals.tolist()
    ([1, 3], [1, 3], [[1.0, 0.0], [-1.0, 0.0]])
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> b, a = belt_axes(90.0)  # a = (-1, 0): offset -6 is x = 6
    >>> c = exact_crossings(half_disc, -6.0, b, a)
    >>> c.features.tolist(), np.round(c.points, 9).tolist(), np.round(c.normals, 9).tolist()
    ([0, 1], [[6.0, 8.0], [6.0, 0.0]], [[0.6, 0.8], [0.0, -1.0]])
    >>> c.arc_offsets.round(9).tolist()[0], c.clearance
    (6.0, 4.0)
    """
    v = part.vertices
    n = len(v)
    owner = part.edge_feature
    feats = part.boundary
    is_arc = np.array([f.kind == "arc" for f in feats], bool)
    s = v @ lateral - float(offset)
    s_next = np.roll(s, -1)
    corners = corner_vertices(part)
    clearance = float(np.abs(s[corners]).min()) if len(corners) else math.inf
    # Straight edges: strict sign changes (a corner on the line fails rule 1).
    line_edge = ~is_arc[owner]
    crossed = np.flatnonzero((s * s_next < 0) & line_edge)
    p, q = v[crossed], v[(crossed + 1) % n]
    frac = s[crossed] / (s[crossed] - s_next[crossed])
    edges = [*crossed.tolist()]
    points = [*(p + frac[:, None] * (q - p))]
    normals = [*part.normals[crossed]]
    features = [*owner[crossed].tolist()]
    offsets = [math.nan] * len(crossed)
    gaps = []
    o = float(offset)
    for k in np.flatnonzero(is_arc):
        arc = feats[k]
        center = np.asarray(arc.center, float)
        d = float(center @ lateral) - o  # the center's distance from the line
        roots = []
        if abs(d) < arc.radius:
            half = math.sqrt(arc.radius * arc.radius - d * d)
            base = o * lateral + float(center @ belt) * belt
            for sign in (1.0, -1.0):
                x = base + sign * half * belt
                phi = math.atan2(x[1] - center[1], x[0] - center[0])
                if bool(arc.contains_angle(phi)):
                    roots.append(x)
        if not roots:
            lo, hi = _arc_lateral_range(arc, lateral)
            gaps.append((int(k), max(lo - o, o - hi)))
            continue
        own = np.flatnonzero(owner == k)
        mid = 0.5 * (v[own] + v[(own + 1) % n])
        for x in roots:
            out = (x - center) / arc.radius
            edges.append(int(own[np.argmin(np.hypot(*(mid - x).T))]))
            points.append(x)
            normals.append(out if arc.convex else -out)
            features.append(int(k))
            offsets.append(d)
    pts = np.array(points, float).reshape(-1, 2)
    # The belt carries the part along +b: its largest b . x meets the beam first.
    order = np.argsort(-(pts @ belt), kind="stable")
    return Crossings(
        np.array(edges, int)[order],
        np.array(features, int)[order],
        pts[order],
        np.array(normals, float).reshape(-1, 2)[order],
        clearance,
        np.array(offsets, float)[order],
        gaps,
    )


def crossing_reach(part: Part, edges: np.ndarray, belt: np.ndarray, h: float) -> np.ndarray:
    """How far each crossing can move along the beam over the ball: ``h (1 + slant)``.

    Parameters
    ----------
    part : Part
    edges : numpy.ndarray of int
        The crossed edges.
    belt : numpy.ndarray, shape (2,)
        The belt direction b.
    h : float
        Largest motion of a part point over the ball.

    Returns
    -------
    numpy.ndarray
        ``h (1 + sqrt(1 - c^2) / c)``, ``c = |n . b|``: an edge square to the belt
        moves its crossing by h, a slanted one farther.

    Examples
    --------
    >>> part = Part.builtin("rectangle")
    >>> b, _ = belt_axes(0.0)
    >>> crossing_reach(part, np.array([1, 3]), b, 0.5).tolist()  # square edges: h
    [0.5, 0.5]
    >>> b, _ = belt_axes(30.0)
    >>> np.round(crossing_reach(part, np.array([2, 3]), b, 0.5), 4).tolist()
    [1.366, 0.7887]
    """
    c = np.abs(part.normals[edges] @ belt)
    # clip: 1 - c^2 rounds below 0 for an edge square to the belt.
    return h * (1.0 + np.sqrt(np.clip(1.0 - c * c, 0.0, None)) / c)


@dataclass(frozen=True, eq=False)
class BeamReadings:
    """One beam's readings (entry, exit and inner crossings) as line probes.

    Attributes
    ----------
    offset : float
        Lateral offset of the beam (along a, from the part file's origin).
    probes : tuple of Probe
        One record per crossing, in the order the beam meets them.
    kinds : tuple of str
        "entry" or "exit" per record.
    valid : bool
        True when every reading is valid over the sigma-ball
        (docs/theory/conveyor.md#theory-conveyor-validity).
    reason : str
        Why not, when invalid ("" otherwise).
    speed_gradient : numpy.ndarray, shape (m,)
        d reading / d delta for a relative belt-speed error delta with clock stamps
        (``b . x`` for an entry, ``-b . x`` for an exit; module :mod:`planner.conveyor.plan`).

    Examples
    --------
    A beam at y = 10 across the rectangle on a belt along +x: the entry (right edge)
    shrinks and the exit (left edge) grows as the part moves forward (gradient x
    components -1 and +1):

    >>> beam = beam_readings(Part.builtin("rectangle"), 10.0, 0.0, sigma=0.3)
    >>> beam.valid, beam.kinds, beam.reason
    (True, ('entry', 'exit'), '')
    >>> [(np.round(p.gradient, 4) + 0.0).tolist() for p in beam.probes]
    [[-1.0, 0.0, -0.106], [1.0, 0.0, 0.106]]
    >>> (beam.speed_gradient + 0.0).tolist()
    [40.0, 0.0]
    """

    offset: float
    probes: tuple
    kinds: tuple
    valid: bool
    reason: str
    speed_gradient: np.ndarray


def beam_readings(
    part: Part,
    offset: float,
    direction_deg: float,
    sigma: float,
    norm: str = "2",
    step: float = 0.0,
) -> BeamReadings:
    """The readings of the beam at ``offset`` and whether they are valid over the ball.

    Parameters
    ----------
    part : Part
    offset : float
        Lateral offset (part units).
    direction_deg : float
        Belt direction in the part's nominal frame.
    sigma : float
        Pose uncertainty (weighted m-norm ball).
    norm : {"1", "2", "inf"}
    step : float
        Scan step :func:`scan_step`: consecutive crossings must stay farther apart.

    Returns
    -------
    BeamReadings
        Invalid ones say why in ``reason``.

    Examples
    --------
    >>> part = Part.builtin("rectangle")
    >>> beam_readings(part, 0.2, 0.0, sigma=0.3).reason  # h = 0.3 sqrt(2)
    'passes 0.2 from a vertex (needs more than 0.424)'
    >>> beam_readings(part, 30.0, 0.0, sigma=0.3).reason
    'misses the part'
    >>> beam_readings(part, 5.0, 30.0, sigma=0.3, step=40.0).reason
    'two crossings can come 36.6 apart (scan step 40)'
    """
    b, a = belt_axes(direction_deg)
    # h a little larger: a margin against rounding (theory-conveyor-validity).
    h = motion_bound(sigma, parse_norm(norm)) * (1.0 + _MARGIN) + 1e-12 * part.radius
    cross = exact_crossings(part, offset, b, a)
    edges, pts, clearance = cross.edges, cross.points, cross.clearance
    slack = part.boundary_slack  # how far the polygon (and a corner's step) lies off the arcs
    along = part.vertices @ b
    standoff = 2.0 * h + 0.05 * part.radius + slack  # starts clear the part in every pose
    ahead, behind = float(along.max()) + standoff, float(along.min()) - standoff
    normals = cross.normals
    # Entries face the belt's direction (theory-conveyor-readings); exits travel along +b.
    is_entry = normals @ b > 0
    dirs = np.where(is_entry[:, None], -b, b)
    base = float(offset) * a
    starts = np.where(is_entry[:, None], base + ahead * b, base + behind * b)
    grads = gradients(part, pts, dirs, normals) if len(edges) else np.zeros((0, 3))
    on_arc = np.isfinite(cross.arc_offsets)
    feats = np.where(on_arc, cross.features, -1)
    probes = tuple(
        Probe(starts[k], dirs[k], int(edges[k]), pts[k], normals[k], grads[k], int(feats[k]))
        for k in range(len(edges))
    )
    kinds = tuple("entry" if e else "exit" for e in is_entry)
    proj = pts @ b
    speed_grad = np.where(is_entry, proj, -proj)
    reason = ""
    # Rules of docs/theory/conveyor.md#theory-conveyor-validity and #theory-conveyor-arcs.
    near_arc = [(k, g) for k, g in cross.arc_gaps if not g > h * (1.0 + slack / part.radius)]
    h_center, tangent = _arc_motion(part, cross, h)
    if not len(edges):
        reason = "misses the part"
    # Rule 1: corners farther than h (and the arcs' corner steps).
    elif clearance <= h + slack:
        reason = f"passes {clearance:.3g} from a vertex (needs more than {h + slack:.3g})"
    elif near_arc:
        k, g = near_arc[0]
        reason = (
            f"passes {max(g, 0.0):.3g} from arc {k} without crossing it (needs more than {h:.3g})"
        )
    elif (tangent >= EXTEND).any():
        k = int(cross.features[np.argmax(tangent)])
        reason = f"meets arc {k} too near its tangent for the sigma-ball"
    else:
        reach = crossing_reach(part, edges, b, h)
        # On an arc: the center's motion over the slope the ball allows there.
        reach[on_arc] = h_center[on_arc] / np.sqrt(1.0 - tangent[on_arc] ** 2)
        # Rule 2: consecutive crossings, each moved toward the other by its reach.
        gaps = -np.diff(proj) - reach[:-1] - reach[1:]
        if len(gaps) and gaps.min() <= step * (1.0 + _MARGIN):
            reason = (
                f"two crossings can come {max(gaps.min(), 0.0):.3g} apart (scan step {step:.3g})"
            )
    return BeamReadings(float(offset), probes, kinds, not reason, reason, speed_grad)


def crossing_slopes(part: Part, cross: Crossings, belt: np.ndarray, sigma: float, norm: str):
    """The least ``|n . b|`` each crossing can have over the sigma-ball (how square the
    beam meets the boundary there): a boundary point within d of the beam line is
    within ``d / slope`` of its crossing along it.

    On an edge, its normal turned by the largest rotation ``sigma / R``; on an arc,
    ``sqrt(1 - (|P| / r)^2)`` at the largest offset ``|P|`` of the line from the
    circle's center (docs/theory/conveyor.md#theory-conveyor-arcs).

    Examples
    --------
    >>> b, a = belt_axes(0.0)
    >>> c = exact_crossings(Part.builtin("rectangle"), 10.0, b, a)
    >>> crossing_slopes(Part.builtin("rectangle"), c, b, 0.3, "2").round(6).tolist()
    [0.999919, 0.999919]
    """
    h = motion_bound(sigma, parse_norm(norm)) * (1.0 + _MARGIN) + 1e-12 * part.radius
    c0 = np.clip(np.abs(cross.normals @ belt), 0.0, 1.0)
    turn = min(float(sigma) / part.radius, math.pi / 2)
    out = np.cos(np.minimum(np.arccos(c0) + turn, math.pi / 2))
    _, tangent = _arc_motion(part, cross, h)
    on_arc = np.isfinite(cross.arc_offsets)
    out[on_arc] = np.sqrt(np.clip(1.0 - tangent[on_arc] ** 2, 0.0, None))
    return out


def _arc_motion(part: Part, cross: Crossings, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Per crossing on an arc: how far its circle's center moves over the ball, and the
    largest ``|P| / r`` the line's offset P from the center reaches (0 on edges)."""
    k = len(cross.edges)
    h_center, tangent = np.full(k, h), np.zeros(k)
    for i in np.flatnonzero(np.isfinite(cross.arc_offsets)):
        arc = part.boundary[cross.features[i]]
        far = float(np.hypot(*(np.asarray(arc.center) - part.centroid)))
        # A point at distance rho moves by |t| + rho |theta|: h scaled for rho > R.
        h_center[i] = h * max(1.0, far / part.radius)
        tangent[i] = (abs(cross.arc_offsets[i]) + h_center[i]) / arc.radius
    return h_center, tangent
