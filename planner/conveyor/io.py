"""Reading and writing conveyor plans (``probe-plan-conveyor/1`` JSON).

A stored plan is checked when read, as probe-plan files are: every beam's readings are
re-derived from the part, the belt direction and the sigma-ball
(:func:`planner.conveyor.beams.beam_readings`), a beam that is no longer valid or
whose stored readings name other edges or kinds is refused, and Gamma and the
certificate are recomputed from the re-derived gradients (the stored numbers are not
trusted).

Examples
--------
>>> from planner.planar.part import Part
>>> from planner.conveyor.plan import plan_conveyor
>>> p = plan_conveyor(Part.builtin("star"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
>>> q = conveyor_plan_from_json(conveyor_plan_to_json(p))
>>> q.count == p.count and abs(q.gamma - p.gamma) < 1e-12
True
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from planner.certificate.bound import certify_probes
from planner.conveyor.beams import beam_readings, resolvable_timing, scan_step
from planner.conveyor.plan import SCHEMA, ConveyorPlan, layout_gamma
from planner.core.displacement import parse_norm
from planner.errors import PartError, PlanError
from planner.planar.part import Part
from planner.plans.checks import resolvable_eps, resolvable_sigma

__all__ = [
    "conveyor_plan_to_json",
    "conveyor_plan_from_json",
    "save_conveyor_plan",
    "load_conveyor_plan",
]


def conveyor_plan_to_json(plan: ConveyorPlan, indent: int | None = 1) -> str:
    """The plan as strict JSON text (no NaN or infinity).

    Parameters
    ----------
    plan : ConveyorPlan
    indent : int or None
        As for :func:`json.dumps` (None: one line).

    Examples
    --------
    >>> import json
    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> d = json.loads(conveyor_plan_to_json(p))
    >>> d["schema"], len(d["beams"]), round(d["gamma"], 4)
    ('probe-plan-conveyor/1', 2, 0.2)
    >>> conveyor_plan_to_json(p, indent=None)[:40]
    '{"schema": "probe-plan-conveyor/1", "par'
    """
    return json.dumps(plan.to_dict(), indent=indent, allow_nan=False)


def save_conveyor_plan(plan: ConveyorPlan, path: str | Path) -> None:
    """Write :func:`conveyor_plan_to_json` to a file.

    Parameters
    ----------
    plan : ConveyorPlan
    path : str or Path
        The file to write (overwritten), UTF-8 with a final newline.

    Examples
    --------
    >>> import tempfile
    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> f = Path(tempfile.mkdtemp()) / "belt.json"
    >>> save_conveyor_plan(p, f)
    >>> load_conveyor_plan(f).count
    2
    """
    Path(path).write_text(conveyor_plan_to_json(plan) + "\n", encoding="utf-8")


def _number(data: dict, key: str, positive: bool = True) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PlanError(f"plan: {key} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise PlanError(f"plan: {key} must be positive, got {value!r}")
    return float(value)


def conveyor_plan_from_json(data: str | dict) -> ConveyorPlan:
    """Rebuild and re-check a conveyor plan from its JSON text or parsed object.

    Raises
    ------
    PlanError
        Not a conveyor plan, fields missing or malformed, or a beam whose readings do
        not re-derive from the part.

    Examples
    --------
    Gamma is recomputed from the beams, not read: a beam moved by 2 mm gives its own
    Gamma; one moved onto a vertex is refused:

    >>> import json
    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> d = json.loads(conveyor_plan_to_json(p))
    >>> d["beams"][0]["offset"] -= 2.0
    >>> round(conveyor_plan_from_json(d).gamma, 4), round(p.gamma, 4)
    (0.2227, 0.2)
    >>> d["beams"][0]["offset"] = 0.0
    >>> conveyor_plan_from_json(d)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: plan: beam 0 at offset 0 is not valid: passes 0 from a vertex ...
    >>> conveyor_plan_from_json('{"schema": "probe-plan/2"}')
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: plan: expected schema 'probe-plan-conveyor/1'
    """
    if isinstance(data, str):
        try:
            data = json.loads(data)
        except json.JSONDecodeError as exc:
            raise PlanError(f"plan: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict) or data.get("schema") != SCHEMA:
        raise PlanError(f"plan: expected schema {SCHEMA!r}")
    try:
        pd, conv = data["part"], data["conveyor"]
        part = Part(pd["vertices"], name=pd.get("name", "part"), units=pd.get("units", "mm"))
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
        cert = certify_probes(
            part, [p.start for p in probes], [p.direction for p in probes],
            [p.edge for p in probes], eps, sigma, norm,
        )  # fmt: skip
    arrays = [dict(a) for a in data.get("arrays", []) if isinstance(a, dict)]
    return ConveyorPlan(
        part, deg, sigma, eps, norm, timing, probes, kinds, beams, arrays, gamma,
        float(data.get("gamma_all") or math.inf), float(data.get("target_gamma") or gamma),
        float(data.get("cost") or len(beams)), str(data.get("method", "")),
        data.get("lower_bound"), cert, int(data.get("n_candidates") or 0),
        float(data.get("elapsed_s") or 0.0), np.array(speed),
        [str(n) for n in data.get("notes", [])], data.get("resolution"),
    )  # fmt: skip


def load_conveyor_plan(path: str | Path) -> ConveyorPlan:
    """Read a ``probe-plan-conveyor/1`` file (checked as :func:`conveyor_plan_from_json`).

    Raises
    ------
    PlanError
        The file cannot be read, or its plan does not check; the message names the file.

    Examples
    --------
    >>> import tempfile
    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> f = Path(tempfile.mkdtemp()) / "belt.json"
    >>> save_conveyor_plan(p, f)
    >>> q = load_conveyor_plan(f)
    >>> q.count, abs(q.gamma - p.gamma) < 1e-12, q.gamma_certified == p.gamma_certified
    (2, True, True)
    >>> load_conveyor_plan(f.parent / "missing.json")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: .../missing.json: cannot read plan (No such file or directory)
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanError(f"{path}: cannot read plan ({exc.strerror})") from None
    try:
        return conveyor_plan_from_json(text)
    except PlanError as exc:
        raise PlanError(f"{path}: {exc}") from None
