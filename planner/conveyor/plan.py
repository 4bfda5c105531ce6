"""Plan conveyor break-beam layouts and scanning arrays (issue 11; thesis Figure 3).

The part rides a belt past vertical beams fixed across it; every beam reports where it
breaks and unbreaks, and each of those readings is a line probe in the part's frame
(:mod:`planner.conveyor.beams`: conventions, gradients, validity and the timing bound
``eps = speed / (2 scan_rate) + speed jitter + 1 / (2 encoder)``). Candidate beams or
light grids on a lattice of lateral offsets in the mounting zones are the elements of
the cover (:mod:`planner.conveyor.layout`), each bringing all its readings; spacing is
a conflict constraint (:mod:`planner.conveyor.cover`).

Unknown belt speed
------------------
With clock stamps and a speed known within a fraction FRAC, the reported position is
``X / (1 + delta)``, ``|delta| <= FRAC``: a reading moves by ``-X delta`` to first order
(the clock is zeroed when the nominal part sits over the beam row, ``X = 0``). delta
becomes a fourth unknown, d = 4, with gradient column ``speed_gradient / c`` in the
coordinate ``u = c delta`` and one more row, the prior ``|delta_1 - delta_2| <= 2 FRAC``
(``|u| <= 2 c FRAC``), kept in every cover. Gamma is wanted over the pose only,
``max_{w in S} ||w_{1..3}||``: the generic 4-D cover certifies
``||(w, u)||_m``, which is at least that and at most it plus ``2 c FRAC``; with
``c = 1e-6 sigma / FRAC`` the excess is below ``2e-6 sigma`` and conservative. The
reported ``gamma`` is the exact projection (the largest pose norm of a vertex of S).
The finite-sigma certificate (:mod:`planner.certificate.bound`) covers a known speed only.
An encoder measures position directly: with one, the speed tolerance only widens eps.

Examples
--------
>>> from planner.planar.part import Part
>>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, speed=200.0, scan_rate=1000.0)
>>> p.eps, p.count <= 3, p.gamma <= p.target_gamma
(0.1, True, True)
>>> sorted(p.to_dict()["conveyor"])
['direction_deg', 'encoder', 'eps_formula', 'jitter', 'scan_rate', 'speed', 'speed_tolerance']
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.conveyor.beams import (
    EPS_FORMULA,
    beam_readings,
    belt_axes,
    resolvable_timing,
    scan_step,
)
from planner.conveyor.cover import solve_with_conflicts
from planner.conveyor.layout import LayoutCandidates, conflict_cliques, layout_candidates
from planner.conveyor.model import certify_readings
from planner.core.displacement import norm_values, parse_norm, vertices
from planner.cover import METHODS, CoverProblem
from planner.defaults import DEFAULT_NORM, DEFAULT_TIME_LIMIT, DEFAULT_TOLERANCE
from planner.errors import PartError, PlanError
from planner.planar.features import feature_from_dict
from planner.planar.part import Part
from planner.plans.base import Plan
from planner.plans.checks import informative_eps, positive, resolvable_eps, resolvable_sigma
from planner.plans.schema import json_count, json_number, json_text, stored_notes

__all__ = ["ConveyorPlan", "plan_conveyor", "layout_gamma", "SCHEMA"]

#: Schema of :meth:`ConveyorPlan.to_dict`: probe-plan/1 plus the conveyor additions.
SCHEMA = "probe-plan-conveyor/1"
# Weight of the speed coordinate, relative to sigma / FRAC (module docstring).
_SPEED_WEIGHT = 1e-6


@dataclass
class ConveyorPlan(Plan):
    """A chosen conveyor layout and how good it is.

    Attributes
    ----------
    part : Part
    direction_deg, sigma, eps : float
    norm : str
    timing : dict
        ``speed, scan_rate, jitter, encoder, speed_tolerance`` (None where not given).
    probes : list of Probe
        Every reading of the chosen beams, as line probes.
    kinds : list of str
        "entry" or "exit" per reading.
    beams : list of dict
        ``{"offset", "readings"}``: each used beam and its reading indices.
    arrays : list of dict
        ``{"offset", "pitch", "beams", "ignored"}`` per light grid (empty without grids).
    gamma, gamma_all, target_gamma : float
        Gamma over the pose of the chosen readings, of every candidate, and the target.
    cost : float
    method : str
    lower_bound : float or None
    gamma_certified : float or None
        The finite-sigma bound (None with an unknown speed, inf when it does not close).
    n_candidates : int
    elapsed_s : float
    speed_gradients : numpy.ndarray
        d reading / d delta per reading (unused unless the speed is unknown).
    notes : list of str
    resolution : float or None
        Lattice step of the candidate offsets.

    Examples
    --------
    The rectangle on a belt at 30 degrees, 200 mm/s past beams scanned at 1 kHz (eps
    0.1 mm): two beams, each reading an entry and an exit:

    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, speed=200.0,
    ...                   scan_rate=1000.0)
    >>> p.count, p.kinds, p.gradients.shape
    (2, ['entry', 'exit', 'entry', 'exit'], (4, 3))
    >>> [b["readings"] for b in p.beams], p.arrays
    ([[0, 1], [2, 3]], [])
    >>> round(p.gamma, 4), round(p.target_gamma, 4), p.cost, round(p.gamma_certified, 4)
    (0.2, 0.22, 2.0, 0.2074)
    >>> d = p.to_dict()
    >>> d["schema"], d["certified"], d["conveyor"]["speed"]
    ('probe-plan-conveyor/1', True, 200.0)
    """

    part: Part
    direction_deg: float
    sigma: float
    eps: float
    norm: str
    timing: dict
    probes: list
    kinds: list
    beams: list
    arrays: list
    gamma: float
    gamma_all: float
    target_gamma: float
    cost: float
    method: str
    lower_bound: float | None
    gamma_certified: float | None
    n_candidates: int
    elapsed_s: float
    speed_gradients: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    notes: list = field(default_factory=list)
    resolution: float | None = None

    @property
    def count(self) -> int:
        """Number of beams used (grids count every beam whose readings are used)."""
        return len(self.beams)

    def to_dict(self) -> dict:
        """The plan as JSON: probe-plan/1's fields plus ``conveyor``, ``beams``, ``arrays``."""
        cert = self.gamma_certified
        return {
            "schema": SCHEMA,
            "part": self.part.to_dict(),
            "sigma": self.sigma,
            "eps": self.eps,
            "norm": self.norm,
            "method": self.method,
            "conveyor": {
                "direction_deg": self.direction_deg,
                "speed": self.timing.get("speed"),
                "scan_rate": self.timing.get("scan_rate"),
                "jitter": self.timing.get("jitter"),
                "encoder": self.timing.get("encoder"),
                "speed_tolerance": self.timing.get("speed_tolerance"),
                "eps_formula": EPS_FORMULA if self.timing.get("speed") else None,
            },
            "beams": [{"offset": b["offset"], "readings": list(b["readings"])} for b in self.beams],
            "arrays": [dict(a) for a in self.arrays],
            "probes": [
                {**p.to_dict(), "kind": k} for p, k in zip(self.probes, self.kinds, strict=True)
            ],
            "gamma": self.gamma,
            "gamma_all": self.gamma_all,
            "target_gamma": self.target_gamma,
            "cost": self.cost,
            "lower_bound": self.lower_bound,
            "gamma_certified": cert if self.certified else None,
            "certified": self.certified,
            "n_candidates": self.n_candidates,
            "resolution": self.resolution,
            "elapsed_s": self.elapsed_s,
            "notes": list(self.notes),
        }

    @property
    def certified(self) -> bool:
        """True when the finite-sigma certificate closed (never with an unknown speed)."""
        return self.gamma_certified is not None and math.isfinite(self.gamma_certified)

    def plot(self, path: str | Path | None = None, ax=None):
        """Draw the layout (:func:`planner.conveyor.plot.plot_conveyor`); see there."""
        from planner.conveyor.plot import plot_conveyor  # matplotlib: only when drawing

        return plot_conveyor(self, path, ax)

    @classmethod
    def from_json(cls, data: str | dict) -> ConveyorPlan:
        """Rebuild and re-check a plan from its JSON (see
        :func:`planner.conveyor.io.conveyor_plan_from_json`)."""
        return _from_dict(data)


def _speed_problem(lc: LayoutCandidates, eps: float, norm: str, sigma: float, frac: float):
    """The 4-D cover (module docstring): gradients, groups and the prior's element."""
    c = _SPEED_WEIGHT * sigma / frac
    G = np.column_stack([lc.gradients, lc.speed_gradients / c])
    prior = np.zeros((1, 4))
    prior[0, 3] = eps / (c * frac)  # |prior . w| <= 2 eps  <=>  |u| <= 2 c FRAC
    groups = [*lc.groups, np.array([len(G)])]
    costs = np.append(lc.costs, 1e-6 * lc.costs.min())
    return CoverProblem(np.vstack([G, prior]), eps, norm, groups=groups, costs=costs)


def layout_gamma(G: np.ndarray, eps: float, norm: str, pose_dims: int = 3) -> float:
    """Gamma over the first ``pose_dims`` coordinates: the largest pose norm of a vertex of S.

    Examples
    --------
    >>> import numpy as np
    >>> G = np.array([[1, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    >>> round(layout_gamma(G, 0.5, "inf"), 9)   # |x| <= |x + u| + |u| <= 2
    2.0
    """
    v = vertices(np.asarray(G, float), eps)
    return math.inf if v is None else float(norm_values(v[:, :pose_dims], norm).max())


def plan_conveyor(
    part: Part,
    direction_deg: float,
    sigma: float,
    eps: float | None = None,
    speed: float | None = None,
    scan_rate: float | None = None,
    jitter: float = 0.0,
    encoder: float | None = None,
    zones: Sequence[Sequence[float]] | None = None,
    min_spacing: float = 0.0,
    beam_cost: float | Sequence[float] = 1.0,
    array: int | None = None,
    pitch: float | None = None,
    speed_tolerance: float | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    method: str = "auto",
    norm: str = DEFAULT_NORM,
    resolution: float | None = None,
    readings: str = "all",
    target_gamma: float | None = None,
    time_limit: float = DEFAULT_TIME_LIMIT,
) -> ConveyorPlan:
    """Plan the cheapest conveyor layout whose Gamma meets the target.

    Parameters
    ----------
    part : Part
    direction_deg : float
        Belt direction in the part's nominal frame (degrees).
    sigma : float
        Pose uncertainty on the belt.
    eps : float, optional
        Reading error bound; default from the timing (:data:`EPS_FORMULA`).
    speed, scan_rate, jitter, encoder
        Belt speed (units/s), scans per second, sampling jitter (s), encoder counts per
        unit. ``speed`` and ``scan_rate`` are required unless ``eps`` is given; they also
        set the scan step that consecutive crossings must exceed.
    zones : sequence of (lo, hi), optional
        Lateral mounting ranges (default: across the part).
    min_spacing : float
        Least lateral distance between two beams (a conflict constraint of the cover).
    beam_cost : float or sequence of float
        Cost per beam (per grid with ``array``), or one per zone.
    array, pitch : int, float, optional
        Choose light grids of ``array`` beams at ``pitch`` instead of single beams.
    speed_tolerance : float, optional
        Relative speed uncertainty FRAC: the speed becomes a fourth unknown (clock
        stamps only).
    tolerance : float
        Target ``Gamma <= (1 + tolerance) Gamma_all`` (unless ``target_gamma``).
    method : {"auto", "bg", "greedy", "exact"}
        Cover method without conflicts; with spacing or grids the conflict MILP runs.
    norm : {"1", "2", "inf"}
    resolution : float, optional
        Lattice step of candidate offsets.
    readings : {"all", "entry"}
        Use every crossing, or each beam's leading-edge entry only.
    target_gamma : float, optional
        Absolute target.
    time_limit : float

    Returns
    -------
    ConveyorPlan

    Raises
    ------
    PlanError
        Bad inputs, no valid beam, or an unreachable target (one-line messages).

    Examples
    --------
    With eps given directly and beams at least 5 mm apart (the conflict MILP runs):

    >>> part = Part.builtin("rectangle")
    >>> p = plan_conveyor(part, 30.0, sigma=0.3, eps=0.05, min_spacing=5.0)
    >>> offsets = sorted(b["offset"] for b in p.beams)
    >>> p.count, p.method, offsets[1] - offsets[0] >= 5.0
    (2, 'exact-conflicts', True)
    >>> plan_conveyor(part, 0.0, sigma=0.3, eps=0.05)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: belt direction 0 deg leaves the pose unobservable ...
    >>> plan_conveyor(part, 30.0, sigma=0.3, speed=200.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: give both speed and scan_rate (or neither, with eps)
    """
    t0 = time.perf_counter()
    norm = parse_norm(norm)
    for name, value in (("sigma", sigma), ("min_spacing", min_spacing), ("tolerance", tolerance)):
        if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
            raise PlanError(f"{name} must be a number, got {value!r}")
    for name, value in (("eps", eps), ("speed_tolerance", speed_tolerance)):
        if value is not None and not isinstance(value, int | float | np.floating):
            raise PlanError(f"{name} must be a number, got {value!r}")
    sigma = float(sigma)
    if not (math.isfinite(sigma) and sigma > 0):
        raise PlanError(f"sigma must be a positive number, got {sigma}")
    frac = None if speed_tolerance is None else float(speed_tolerance)
    if frac is not None and not (math.isfinite(frac) and 0 < frac < 1):
        raise PlanError(f"speed_tolerance must be a fraction in (0, 1), got {speed_tolerance!r}")
    belt_axes(direction_deg)  # a direction out of range is refused before any arithmetic
    step = 0.0
    if speed is not None or scan_rate is not None:
        if speed is None or scan_rate is None:
            raise PlanError("give both speed and scan_rate (or neither, with eps)")
        # Range first, naming the timing inputs (1e308 leaked numpy's overflow warnings).
        timed = resolvable_timing(
            speed, scan_rate, jitter, encoder, part.radius, part.units, frac, eps is None
        )
        step = scan_step(speed * (1.0 + (frac or 0.0)), scan_rate, jitter)
        if eps is None:
            eps = timed
    if eps is None:
        raise PlanError("give eps, or the timing (speed and scan_rate) that sets it")
    eps = float(eps)
    if not (math.isfinite(eps) and eps > 0):
        raise PlanError(f"eps must be a positive number, got {eps}")
    # Not below R: a reading error beyond the part's size places nothing (and overflows
    # the hulls); below 1e-12 R: readings do not resolve it.
    eps = resolvable_eps(eps, part.radius, part.units)
    sigma = resolvable_sigma(sigma, part.radius, part.units)
    eps = informative_eps(eps, sigma, part.units)
    if not (math.isfinite(min_spacing) and min_spacing >= 0):
        raise PlanError(f"min_spacing must be a non-negative length, got {min_spacing!r}")
    if method not in METHODS:
        raise PlanError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise PlanError(f"tolerance must be a non-negative number, got {tolerance!r}")
    lc = layout_candidates(
        part, direction_deg, sigma, norm, zones, resolution, step, array, pitch, beam_cost,
        readings,
    )  # fmt: skip
    unknown_speed = frac is not None and encoder is None
    if unknown_speed:
        problem = _speed_problem(lc, eps, norm, sigma, frac)
        forced = [problem.n_elements - 1]
        gamma_all = layout_gamma(problem.G, eps, norm)
    else:
        problem = CoverProblem(lc.gradients, eps, norm, groups=lc.groups, costs=lc.costs)
        forced = []
        gamma_all = problem.gamma_all
    if not math.isfinite(gamma_all):
        raise PlanError(
            f"belt direction {float(direction_deg):g} deg leaves the pose unobservable from "
            "beams across the belt (every crossed edge is square to it): choose another angle"
        )
    cover_all = problem.gamma_all  # what the (conservative) cover can reach
    target = (1.0 + tolerance) * cover_all if target_gamma is None else float(target_gamma)
    if not (math.isfinite(target) and target > 0):
        raise PlanError(f"target Gamma must be a positive number, got {target_gamma!r}")
    if target < cover_all * (1 - 1e-9):
        raise PlanError(
            f"target Gamma {target:.6g} is unreachable: every candidate beam together "
            f"reaches {cover_all:.6g}"
        )
    cliques = conflict_cliques(lc.spans, min_spacing, grids=array is not None)
    result = solve_with_conflicts(problem, target, cliques, method, time_limit, forced)
    elements = [e for e in result.elements.tolist() if e < lc.n_elements]
    return _assemble(
        part, direction_deg, sigma, eps, norm, lc, elements, result, target, gamma_all,
        dict(speed=speed, scan_rate=scan_rate, jitter=jitter, encoder=encoder,
             speed_tolerance=frac),
        unknown_speed, array, pitch, time.perf_counter() - t0,
    )  # fmt: skip


def _assemble(
    part, direction_deg, sigma, eps, norm, lc, elements, result, target, gamma_all, timing,
    unknown_speed, array, pitch, elapsed,
) -> ConveyorPlan:  # fmt: skip
    """The plan of the chosen elements: readings renumbered, beams and grids listed."""
    probes, kinds, speed, beams, arrays = [], [], [], [], []
    for e in elements:
        first_beam = len(beams)
        used = [o for o in lc.offsets[e].tolist() if o not in set(lc.ignored[e].tolist())]
        for o, rows in zip(used, lc.beam_readings[e], strict=True):
            idx = list(range(len(probes), len(probes) + len(rows)))
            probes.extend(lc.probes[r] for r in rows)
            kinds.extend(lc.kinds[r] for r in rows)
            speed.extend(float(lc.speed_gradients[r]) for r in rows)
            beams.append({"offset": float(o), "readings": idx})
        if array is not None:
            arrays.append(
                {
                    "offset": float(lc.offsets[e][0]),
                    "pitch": float(pitch),
                    "beams": list(range(first_beam, len(beams))),
                    "ignored": lc.ignored[e].tolist(),
                }
            )
    G = np.array([p.gradient for p in probes]).reshape(-1, 3)
    if unknown_speed:
        c = _SPEED_WEIGHT * sigma / timing["speed_tolerance"]
        G4 = np.column_stack([G, np.array(speed) / c])
        prior = np.zeros((1, 4))
        prior[0, 3] = eps / (c * timing["speed_tolerance"])
        gamma = layout_gamma(np.vstack([G4, prior]), eps, norm)
        cert = None
    else:
        gamma = layout_gamma(G, eps, norm)
        cert = certify_readings(part, probes, eps, sigma, norm)
    notes = _derived_notes(unknown_speed, cert, sigma)
    return ConveyorPlan(
        part, float(direction_deg), sigma, eps, norm, timing, probes, kinds, beams, arrays,
        gamma, gamma_all, float(target), float(sum(lc.costs[e] for e in elements)),
        result.method, result.lower_bound, cert, lc.n_elements, elapsed, np.array(speed),
        notes + list(result.notes), lc.resolution,
    )  # fmt: skip


# -- reading a stored layout back (probe-plan-conveyor/1) ----------------------------
def _derived_notes(unknown_speed: bool, cert: float | None, sigma: float) -> list[str]:
    """What the certificate of a layout says of itself (planned or read back alike)."""
    if unknown_speed:
        return ["unknown belt speed: the finite-sigma certificate covers a known speed"]
    if not math.isfinite(cert):
        return [f"no finite-sigma certificate at sigma {sigma:g}"]
    return []


def _stored_fields(data: dict) -> dict:
    """The layout's bookkeeping fields, type-checked as every plan's are
    (:mod:`planner.plans.schema`): never copied blindly into a report."""
    opt = data.get
    lower = opt("lower_bound")
    n_cand = json_count("n_candidates", opt("n_candidates") or 0)
    return {
        "method": json_text("method", opt("method")) if opt("method") is not None else "",
        "gamma_all": math.inf if opt("gamma_all") is None else positive(
            "gamma_all", json_number("gamma_all", opt("gamma_all"))),
        "target_gamma": None if opt("target_gamma") is None else positive(
            "target_gamma", json_number("target_gamma", opt("target_gamma"))),
        "cost": None if opt("cost") is None else positive(
            "cost", json_number("cost", opt("cost"))),
        "lower_bound": None if lower is None else json_number("lower_bound", lower, least=0.0),
        "n_candidates": n_cand,
        "elapsed_s": json_number("elapsed_s", opt("elapsed_s") or 0.0, least=0.0),
        "resolution": None if opt("resolution") is None else positive(
            "resolution", json_number("resolution", opt("resolution"))),
        "notes": stored_notes(data),
    }  # fmt: skip


def _number(data: dict, key: str, positive: bool = True) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PlanError(f"plan: {key} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise PlanError(f"plan: {key} must be positive, got {value!r}")
    return float(value)


def _from_dict(data: str | dict) -> ConveyorPlan:
    """The stored layout, every beam's readings re-derived and Gamma recomputed."""
    if isinstance(data, str):
        try:
            data = json.loads(data)
        except json.JSONDecodeError as exc:
            raise PlanError(f"plan: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise PlanError(f"plan: expected schema {SCHEMA!r}")
    try:
        pd, conv = data["part"], data["conveyor"]
        # The boundary as stored: arcs stay arcs (without it every edge is a line).
        boundary = pd.get("boundary")
        part = Part(
            pd["vertices"], name=pd.get("name", "part"), units=pd.get("units", "mm"),
            boundary=None if boundary is None else [feature_from_dict(f) for f in boundary],
        )  # fmt: skip
        sigma, eps = _number(data, "sigma"), _number(data, "eps")
        norm = parse_norm(data["norm"])
        deg = _number(conv, "direction_deg", positive=False)
        timing = {k: conv.get(k) for k in ("speed", "scan_rate", "jitter", "encoder")}
        timing["speed_tolerance"] = conv.get("speed_tolerance")
        stored = data["probes"]
        beams_in = data["beams"]
        if not isinstance(beams_in, list) or not beams_in or not isinstance(stored, list):
            raise PlanError("beams and probes must be non-empty lists")
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, PartError | PlanError):
            raise PlanError(f"plan: {exc}".replace("plan: plan: ", "plan: ")) from None
        raise PlanError(f"plan: missing or malformed field ({exc})") from None
    if len(part.vertices) != len(pd["vertices"]):
        raise PlanError("plan: the part's vertices are not in stored (cleaned, CCW) form")
    # As plan_conveyor refuses them, before any arithmetic: a hand-edited eps of 1e308 or
    # 1e-320 leaked numpy's divide warnings from the hull.
    try:  # eps below 1e-12 R or not below R, sigma below 1e-12 R
        eps = resolvable_eps(eps, part.radius, part.units)
        sigma = resolvable_sigma(sigma, part.radius, part.units)
    except PlanError as exc:
        raise PlanError(f"plan: {exc}") from None
    step = 0.0
    if timing["speed"] is not None:
        resolvable_timing(timing["speed"], timing["scan_rate"], timing["jitter"] or 0.0,
                          timing["encoder"], part.radius, part.units,
                          timing["speed_tolerance"], sets_eps=False)  # fmt: skip
        v = timing["speed"] * (1.0 + (timing["speed_tolerance"] or 0.0))
        step = scan_step(v, timing["scan_rate"], timing["jitter"] or 0.0)
    probes, kinds, speed, beams = [], [], [], []
    for i, b in enumerate(beams_in):
        try:
            offset = _number(b, "offset", positive=False)
            idx = [int(k) for k in b["readings"]]
            recs = [stored[k] for k in idx]
        except (KeyError, TypeError, ValueError, IndexError):
            raise PlanError(f"plan: beam {i} is malformed") from None
        bm = beam_readings(part, offset, deg, sigma, norm, step)
        if not bm.valid:
            raise PlanError(f"plan: beam {i} at offset {offset:g} is not valid: {bm.reason}")
        n = len(recs)
        same = 0 < n <= len(bm.probes) and all(
            isinstance(r, dict) and r.get("edge") == p.edge and r.get("kind") == k
            for r, p, k in zip(recs, bm.probes, bm.kinds, strict=False)
        )
        if not same:
            raise PlanError(f"plan: beam {i}'s stored readings do not match the part's crossings")
        beams.append({"offset": offset, "readings": list(range(len(probes), len(probes) + n))})
        probes.extend(bm.probes[:n])
        kinds.extend(bm.kinds[:n])
        speed.extend(bm.speed_gradient[:n].tolist())
    G = np.array([p.gradient for p in probes]).reshape(-1, 3)
    unknown = timing["speed_tolerance"] is not None and not timing["encoder"]
    if unknown:
        gamma, cert = _number(data, "gamma"), None  # the 4-D Gamma is stored, not re-derived
    else:
        gamma = layout_gamma(G, eps, norm)
        cert = certify_readings(part, probes, eps, sigma, norm)
    arrays = [dict(a) for a in data.get("arrays", []) if isinstance(a, dict)]
    try:
        f = _stored_fields(data)
    except PlanError as exc:
        raise PlanError(f"plan: {exc}") from None
    return ConveyorPlan(
        part, deg, sigma, eps, norm, timing, probes, kinds, beams, arrays, gamma,
        f["gamma_all"], gamma if f["target_gamma"] is None else f["target_gamma"],
        float(len(beams)) if f["cost"] is None else f["cost"], f["method"],
        f["lower_bound"], cert, f["n_candidates"], f["elapsed_s"], np.array(speed),
        [*_derived_notes(unknown, cert, sigma), *f["notes"]], f["resolution"],
    )  # fmt: skip
