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
from pathlib import Path

from planner.conveyor.plan import ConveyorPlan
from planner.errors import PlanError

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
    return ConveyorPlan.from_json(data)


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
