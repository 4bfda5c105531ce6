"""Plan JSON shared by every kind: reading the common fields, checking claims."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from planner.core.displacement import gamma, parse_norm, per_probe_rows
from planner.errors import PartError, PlanError
from planner.plans.checks import positive

__all__ = [
    "malformed_fields",
    "common_fields",
    "finish_gamma",
    "probe_eps_of",
    "read_plan_file",
    "parse_plan_text",
    "json_float",
]


@contextmanager
def malformed_fields():
    """Turn a missing or malformed field of a plan document into one PlanError line.

    A ``KeyError``, ``TypeError`` or ``ValueError`` raised in the ``with`` block becomes a
    :class:`PlanError` starting ``plan:`` (a PartError or PlanError keeps its message).

    Examples
    --------
    >>> with malformed_fields():
    ...     {"eps": 0.025}["sigma"]
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: plan: missing or malformed field ('sigma')
    >>> with malformed_fields():
    ...     positive("eps", -1)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: plan: eps must be positive, got -1
    """
    try:
        yield
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, PartError | PlanError):
            raise PlanError(f"plan: {exc}") from None
        raise PlanError(f"plan: missing or malformed field ({exc})") from None


def common_fields(data: dict, parse_dofs: Callable) -> dict:
    """The fields every plan document has, checked, as keyword arguments of the class
    (all but ``part``, ``probes`` and ``gamma``, which :func:`finish_gamma` gives).

    Parameters
    ----------
    data : dict
        The parsed plan document.
    parse_dofs : callable
        Reads the document's ``"dofs"`` (planar or spatial names).

    Raises
    ------
    PlanError
        A field missing or malformed (inside :func:`malformed_fields`).

    Examples
    --------
    >>> import json
    >>> from planner import Part, plan
    >>> from planner.planar.strategy import parse_dofs
    >>> s = plan(Part.resolve("triangle"))
    >>> fields = common_fields(json.loads(s.to_json()), parse_dofs)
    >>> fields["sigma"], fields["dofs"], fields["n_candidates"]
    (0.5, (0, 1, 2), 6)
    >>> abs(finish_gamma(s.probes, fields) - s.gamma) < 1e-12
    True
    """
    if not isinstance(data["target"], dict):
        raise PlanError("target must be an object")
    g_all = data.get("gamma_all")
    return {
        "sigma": positive("sigma", data["sigma"]),
        "eps": positive("eps", data["eps"]),
        "norm": parse_norm(data["norm"]),
        "dofs": parse_dofs(data.get("dofs")),
        "target": dict(data["target"]),
        "method": str(data["method"]),
        "seed": data.get("seed"),
        "n_candidates": int(data["candidates"]),
        "lower_bound": data.get("lower_bound"),
        "elapsed_s": float(data["elapsed_s"]),
        "notes": [str(n) for n in data.get("notes", [])],
        "gamma_all": float(g_all) if g_all is not None else math.inf,
    }


def probe_eps_of(data: dict) -> float | None:
    """A probe record's own reading bound ``eps`` (None when the file has none: the
    plan's eps then; files before per-probe bounds carry none).

    Raises
    ------
    PlanError
        Not a positive finite number.

    Examples
    --------
    >>> probe_eps_of({"eps": 0.03}), probe_eps_of({})
    (0.03, None)
    """
    if "eps" not in data:
        return None
    value = data["eps"]
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value > 0):
        raise PlanError(f"a probe's eps must be a positive finite number, got {value!r:.40}")
    return float(value)


def finish_gamma(probes: list, fields: dict) -> float:
    """Gamma of re-derived probes over the planned coordinates of ``fields``.

    Parameters
    ----------
    probes : list
        Probes with a ``gradient`` each (planar or spatial).
    fields : dict
        At least ``dofs``, ``eps`` and ``norm``, as :func:`common_fields` gives them.

    Examples
    --------
    Two orthogonal probes leave the rotation free; x and y alone are bounded by 2 eps:

    >>> from types import SimpleNamespace as P
    >>> probes = [P(gradient=np.array([1.0, 0, 0])), P(gradient=np.array([0, 1.0, 0]))]
    >>> finish_gamma(probes, {"dofs": (0, 1, 2), "eps": 0.025, "norm": "2"})
    inf
    >>> round(finish_gamma(probes, {"dofs": (0, 1), "eps": 0.025, "norm": "inf"}), 6)
    0.05
    """
    G = np.array([p.gradient for p in probes])[:, list(fields["dofs"])]
    # Each probe's own bound where the file gives one (planner.core.displacement.per_probe_rows).
    own = [getattr(p, "eps", None) for p in probes]
    e = [fields["eps"] if v is None else v for v in own]
    g = gamma(per_probe_rows(G, fields["eps"], e), fields["eps"], fields["norm"])
    _check_claims(fields, len(probes), g)
    return g


def _check_claims(fields: dict, count: int, g: float) -> None:
    """Refuse stored claims the probes contradict (found by review: a lower bound of 99
    on a 4-probe plan, and Gamma_all below the plan's Gamma, both loaded and were copied
    into validate's plan.json). Gamma itself is always re-derived, never read."""
    lower = fields.get("lower_bound")
    if lower is not None:
        if isinstance(lower, bool) or not isinstance(lower, int | float) or lower != int(lower):
            raise PlanError(f"plan: lower_bound must be a whole number or null, got {lower!r}")
        if not 0 <= lower <= count:
            raise PlanError(
                f"plan: lower_bound {lower:g} is not between 0 and the plan's {count} probes"
            )
        fields["lower_bound"] = int(lower)
    g_all = fields.get("gamma_all", math.inf)
    # Gamma of every candidate is at most Gamma of any subset (more halfspaces, smaller S).
    if math.isfinite(g_all) and math.isfinite(g) and g_all > g * (1.0 + 1e-9):
        raise PlanError(f"plan: gamma_all {g_all:.6g} is above the probes' Gamma {g:.6g}")
    if not g_all > 0:
        raise PlanError(f"plan: gamma_all must be positive, got {g_all!r}")


def read_plan_file(path: str | Path) -> str:
    """The text of a plan file, or a one-line PlanError naming it.

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / "p.json").write_text("{}")
    >>> read_plan_file(d / "p.json")
    '{}'
    >>> read_plan_file(d / "missing.json")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: .../missing.json: cannot read plan (No such file or directory)
    """
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanError(f"{path}: cannot read plan ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise PlanError(f"{path}: not a text file (a plan is JSON)") from None


def parse_plan_text(data: str | dict) -> dict:
    """JSON text (or an already parsed object) as the plan's top-level dict.

    Raises
    ------
    PlanError
        Invalid JSON, nesting too deep, or not an object.

    Examples
    --------
    >>> parse_plan_text('{"schema": "probe-plan/2"}')
    {'schema': 'probe-plan/2'}
    >>> parse_plan_text("[1")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: plan: not valid JSON (Expecting ',' delimiter at line 1)
    """
    if isinstance(data, str):
        try:
            data = json.loads(data)
        except json.JSONDecodeError as exc:
            raise PlanError(f"plan: not valid JSON ({exc.msg} at line {exc.lineno})") from None
        except RecursionError:
            raise PlanError("plan: JSON nested too deeply") from None
    if not isinstance(data, dict):
        raise PlanError("plan: expected a JSON object with a probe-plan schema")
    return data


def json_float(x: float) -> float | None:
    """``x`` as a JSON number, or None where it is not finite.

    Strict JSON has no NaN or infinity; an unbounded Gamma is written as ``null``.

    Examples
    --------
    >>> json_float(np.float64(0.25)), json_float(float("inf")), json_float(float("nan"))
    (0.25, None, None)
    """
    return None if not math.isfinite(x) else float(x)
