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
    "json_number",
    "json_count",
    "json_seed",
    "json_text",
    "json_target",
    "stored_notes",
    "STORED_NOTE",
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
    g_all = data.get("gamma_all")
    return {
        "sigma": positive("sigma", json_number("sigma", data["sigma"])),
        "eps": positive("eps", json_number("eps", data["eps"])),
        "norm": parse_norm(json_text("norm", data["norm"])),
        "dofs": parse_dofs(data.get("dofs")),
        "target": json_target(data["target"]),
        "method": json_text("method", data["method"]),
        "seed": json_seed(data.get("seed")),
        "n_candidates": json_count("candidates", data["candidates"], least=1),
        "lower_bound": data.get("lower_bound"),
        "elapsed_s": json_number("elapsed_s", data["elapsed_s"], least=0.0),
        "notes": stored_notes(data),
        "gamma_all": math.inf if g_all is None else json_number("gamma_all", g_all),
    }


# -- field types: one place for every kind's reader -----------------------------------
# Found by review: "candidates": -3 was printed as "of -3 candidates", "seed": "abc" and
# "sigma": "0.5" were accepted (float() and int() take strings and truncate floats).


def json_number(name: str, value, least: float | None = None) -> float:
    """A JSON number field as a finite float (never a string or a boolean).

    Examples
    --------
    >>> json_number("sigma", 0.5), json_number("elapsed_s", 0, least=0.0)
    (0.5, 0.0)
    >>> json_number("sigma", "0.5")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: sigma must be a number, got '0.5'
    >>> json_number("elapsed_s", -1.0, least=0.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: elapsed_s must be at least 0, got -1
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise PlanError(f"{name} must be a number, got {value!r:.40}")
    if not math.isfinite(value):
        raise PlanError(f"{name} must be finite, got {value!r}")
    if least is not None and value < least:
        raise PlanError(f"{name} must be at least {least:g}, got {value:g}")
    return float(value)


def json_count(name: str, value, least: int = 0) -> int:
    """A JSON whole-number field (``3`` or ``3.0``) at least ``least``.

    Examples
    --------
    >>> json_count("candidates", 38), json_count("candidates", 38.0)
    (38, 38)
    >>> json_count("candidates", -3, least=1)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: candidates must be a whole number of at least 1, got -3
    >>> json_count("candidates", 2.5)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: candidates must be a whole number of at least 0, got 2.5
    """
    ok = not isinstance(value, bool) and isinstance(value, int | float)
    if not (ok and math.isfinite(value) and value == int(value) and value >= least):
        raise PlanError(f"{name} must be a whole number of at least {least}, got {value!r:.40}")
    return int(value)


def json_seed(value) -> int | None:
    """A plan's ``seed``: null or a non-negative whole number.

    Examples
    --------
    >>> json_seed(None), json_seed(7)
    (None, 7)
    >>> json_seed("abc")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: seed must be null or a whole number of at least 0, got 'abc'
    """
    if value is None:
        return None
    try:
        return json_count("seed", value)
    except PlanError:
        msg = f"seed must be null or a whole number of at least 0, got {value!r:.40}"
        raise PlanError(msg) from None


def json_text(name: str, value) -> str:
    """A JSON string field, non-empty.

    Examples
    --------
    >>> json_text("method", "bg")
    'bg'
    >>> json_text("method", 3)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: method must be a non-empty string, got 3
    """
    if not isinstance(value, str) or not value:
        raise PlanError(f"{name} must be a non-empty string, got {value!r:.40}")
    return value


#: The keys of a plan's ``target`` and what each holds (null when unused).
_TARGET_KEYS = {"tolerance": 0.0, "target_gamma": 0.0, "max_probes": 1}  # the least of each


def json_target(value) -> dict:
    """A plan's ``target``: ``tolerance``, ``target_gamma`` and ``max_probes``, each null
    or a number (``max_probes`` a whole one); no other keys.

    Examples
    --------
    >>> json_target({"tolerance": 0.1, "target_gamma": None, "max_probes": None})
    {'tolerance': 0.1, 'target_gamma': None, 'max_probes': None}
    >>> json_target({"tolerance": "0.1"})
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: target.tolerance must be a number, got '0.1'
    """
    if not isinstance(value, dict):
        raise PlanError("target must be an object")
    extra = sorted(set(value) - set(_TARGET_KEYS))
    if extra:
        raise PlanError(f"target has unknown key {extra[0]!r:.40}")
    out = {}
    for key, least in _TARGET_KEYS.items():
        v = value.get(key)
        if v is None:
            out[key] = None
        elif key == "max_probes":
            out[key] = json_count(f"target.{key}", v, least=least)
        else:
            out[key] = json_number(f"target.{key}", v, least=least)
    return out


#: How a note read from a plan file is shown: as the file's, never as the tool's own.
STORED_NOTE = "plan file says: "


def stored_notes(data: dict) -> list[str]:
    """The notes of a plan document, marked as the file's.

    Notes are re-derived, not copied (found by review: a stale ``certified ... <=
    0.078477 mm`` note was printed beside the re-derived 0.0307, and a forged
    ``"notes"`` list as the tool's own). The file's certificate notes are dropped (the
    reader re-derives the certificate and adds its note), as is the solver's per-method
    bookkeeping (``auto: ...``); the rest (how its part was read) are kept, each starting
    :data:`STORED_NOTE`, until the part is read again beside the plan and its own notes
    replace them.

    Raises
    ------
    PlanError
        ``notes`` not a list of strings.

    Examples
    --------
    >>> stored_notes({"notes": ["2 polygons in the file; the largest is the part",
    ...                         "certified: pose error <= 0.078477 mm", "auto: bg gave cost 3"]})
    ['plan file says: 2 polygons in the file; the largest is the part']
    >>> stored_notes({"notes": "forged"})
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: notes must be a list of strings
    """
    notes = data.get("notes", [])
    if not isinstance(notes, list) or not all(isinstance(n, str) for n in notes):
        raise PlanError("notes must be a list of strings")
    cert = data.get("certificate_note")
    out = []
    for n in notes:
        text = n.removeprefix(STORED_NOTE)
        if n == cert or text.startswith(_NOT_THE_FILES) or ("pose error" in text and "<=" in text):
            continue  # the certificate's (re-derived) or the solver's bookkeeping
        out.append(STORED_NOTE + text)
    return out


#: Notes a plan file cannot carry: the certificate's and the solver's own (per-method
#: runs, what exact proved or where a budget stopped it).
_NOT_THE_FILES = (
    "certified", "not certified", "uncertified", "auto: ", "exact ", "bg stopped",
)  # fmt: skip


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
    n_cand = fields.get("n_candidates")
    if n_cand is not None and n_cand < count:
        # The probes are chosen among the candidates (found by review: -3 was printed).
        raise PlanError(f"plan: candidates {n_cand} is below the plan's {count} probes")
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
