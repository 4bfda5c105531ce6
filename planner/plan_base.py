"""What planar and spatial plans share: one base for :class:`planner.Strategy` and
:class:`planner.spatial_plan.SpatialStrategy`, and the steps both planners run.

A plan is a set of probes with weighted gradients of dimension ``d`` (3 for planar
poses ``(x, y, R theta)``, 6 for spatial ``(x, y, z, R rx, R ry, R rz)``), planned for
the coordinates ``dofs`` (all of them unless ``--dofs`` said otherwise). Everything
here depends only on that: the certificate's accessors, the witness, the JSON text,
reading and writing files, the checks of the targets and the cover run.

Examples
--------
>>> positive("sigma", "0.5"), json_float(float("inf"))
(0.5, None)
>>> check_targets(None, None, None)
(0.1, None, None)
>>> check_targets(None, None, 4)
(None, None, 4)
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar

import numpy as np

from planner.cover import CoverProblem, best_with_k, solve
from planner.defaults import DEFAULT_TOLERANCE
from planner.displacement import Witness, gamma, parse_norm, witness
from planner.errors import PartError, PlanError

__all__ = [
    "PlanBase",
    "CoverRun",
    "check_targets",
    "run_cover",
    "fixed_k",
    "parse_plan_text",
    "read_plan_file",
    "malformed_fields",
    "common_fields",
    "finish_gamma",
    "json_float",
    "positive",
    "resolvable_eps",
    "resolvable_sigma",
    "EPS_FLOOR",
]


@dataclass
class PlanBase:
    """The fields, accessors, witness and file I/O of planar and spatial strategies.

    A subclass adds its own fields (with defaults) and ``dofs``, sets the class
    constants ``GRADIENT_DIM``, ``ROTATIONS`` and ``DOF_NAMES``, defines
    ``from_json``, and may add keys to the JSON with ``_dict_head`` (after the schema)
    and ``_dict_tail`` (before ``elapsed_s``). See :class:`planner.Strategy` for the
    meaning of each field.

    Examples
    --------
    A planar plan is a PlanBase with 3-D gradients:

    >>> import tempfile
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"))
    >>> isinstance(s, PlanBase), s.GRADIENT_DIM, s.count, s.gradients.shape
    (True, 3, 5, (5, 3))
    >>> np.round(s.nominal_readings(), 4).tolist()
    [1.4142, 1.4142, 1.4142, 1.4142, 1.4142]
    >>> w = s.witness()  # the vertex of S where Gamma is attained
    >>> bool(abs(w.gamma - s.gamma) <= 1e-9 * s.gamma)
    True
    >>> f = Path(tempfile.mkdtemp()) / "triangle.json"
    >>> s.save(f)
    >>> type(s).load(f).count, s.to_dict()["schema"]
    (5, 'probe-plan/2')
    """

    part: object
    sigma: float
    eps: float
    norm: str
    target: dict
    method: str
    seed: int | None
    n_candidates: int
    probes: list
    gamma: float
    gamma_all: float
    lower_bound: int | None
    elapsed_s: float
    candidates: object | None = field(default=None, repr=False)
    notes: list[str] = field(default_factory=list)
    certificate: object | None = field(default=None, repr=False)

    GRADIENT_DIM: ClassVar[int] = 3
    ROTATIONS: ClassVar[tuple[int, ...]] = (2,)
    DOF_NAMES: ClassVar[tuple[str, ...]] = ("x", "y", "theta")
    SCHEMA: ClassVar[str] = "probe-plan/2"

    @property
    def gamma_certified(self) -> float:
        """The finite-sigma bound on the pose error (``inf`` when it does not close)."""
        return self.certificate.gamma_certified

    @property
    def certified(self) -> bool:
        """True when the finite-sigma certificate closed."""
        return self.certificate.certified

    @property
    def count(self) -> int:
        """Number of probes."""
        return len(self.probes)

    @property
    def gradients(self) -> np.ndarray:
        """The chosen probes' weighted gradients, shape (count, d)."""
        return np.array([p.gradient for p in self.probes]).reshape(-1, self.GRADIENT_DIM)

    @property
    def dof_gradients(self) -> np.ndarray:
        """The gradients' columns of the planned DOFs, shape (count, len(dofs))."""
        return self.gradients[:, list(self.dofs)]

    def witness(self) -> Witness:
        """The adversarial vertex of S (planned coordinates) and readings explained by it
        and by the nominal pose."""
        # Rotation columns are counted within the planned coordinates, so a plan that
        # drops a coordinate still unweights the right ones.
        rot = [i for i, d in enumerate(self.dofs) if d in self.ROTATIONS]
        return witness(self.dof_gradients, self.eps, self.part.radius, self.norm, rot)

    def nominal_readings(self) -> np.ndarray:
        """Each probe's reading at the nominal pose."""
        return np.array([p.nominal_reading for p in self.probes])

    def _dict_head(self) -> dict:
        return {}

    def _dict_tail(self) -> dict:
        return {}

    def to_dict(self) -> dict:
        """The ``probe-plan/2`` object (see the module of each subclass for its keys)."""
        return {
            "schema": self.SCHEMA,
            **self._dict_head(),
            "sigma": self.sigma,
            "eps": self.eps,
            "norm": self.norm,
            "dofs": [self.DOF_NAMES[d] for d in self.dofs],
            "target": dict(self.target),
            "method": self.method,
            "seed": self.seed,
            "candidates": self.n_candidates,
            "probes": [p.to_dict() for p in self.probes],
            "gamma": json_float(self.gamma),
            "gamma_all": json_float(self.gamma_all),
            "gamma_certified": json_float(self.gamma_certified),
            "certified": self.certified,
            "certificate_note": self.certificate.note,
            "lower_bound": self.lower_bound,
            **self._dict_tail(),
            "elapsed_s": self.elapsed_s,
            "notes": list(self.notes),
        }

    def to_json(self, indent: int | None = 1) -> str:
        """Serialize as ``probe-plan/2`` JSON text (strict: no NaN or infinity)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def save(self, path: str | Path) -> None:
        """Write ``to_json()`` to a file."""
        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path):
        """Read a plan file of this class (errors name the file)."""
        text = read_plan_file(path)
        try:
            return cls.from_json(text)
        except PlanError as exc:
            raise PlanError(f"{path}: {exc}") from None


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
    >>> from planner.strategy import parse_dofs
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
    g = gamma(G, fields["eps"], fields["norm"])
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


def positive(name: str, value) -> float:
    """``value`` as a positive finite float, or a PlanError naming ``name``.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        Anything ``float()`` accepts (a number, a numeric string).

    Examples
    --------
    >>> positive("eps", 2), positive("sigma", "0.5")
    (2.0, 0.5)
    >>> positive("sigma", "half")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: sigma must be a number, got 'half'
    >>> positive("eps", float("inf"))
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: eps must be positive, got inf
    """
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise PlanError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise PlanError(f"{name} must be positive, got {value:g}")
    return value


def check_targets(tolerance, target_gamma, max_probes) -> tuple:
    """The one target of a plan, checked: ``(tolerance, target_gamma, max_probes)``.

    The default tolerance (0.1) applies when none is given.

    Parameters
    ----------
    tolerance : float or None
        Relative target: ``Gamma <= (1 + tolerance) Gamma_all``, at least 0.
    target_gamma : float or None
        Absolute target on Gamma, positive.
    max_probes : int or None
        Best Gamma with at most this many probes, a positive integer.

    Raises
    ------
    PlanError
        More than one target, or one out of range.

    Examples
    --------
    >>> check_targets(None, None, None), check_targets(None, 0.07, None)
    ((0.1, None, None), (None, 0.07, None))
    >>> check_targets(0.1, None, 3)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: give at most one of tolerance, target_gamma and max_probes
    >>> check_targets(None, None, 2.5)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: max_probes must be a positive integer, got 2.5
    """
    chosen = [t for t in (tolerance, target_gamma, max_probes) if t is not None]
    if len(chosen) > 1:
        raise PlanError("give at most one of tolerance, target_gamma and max_probes")
    if not chosen:
        tolerance = DEFAULT_TOLERANCE
    if tolerance is not None:
        tolerance = float(tolerance)
        if not (math.isfinite(tolerance) and tolerance >= 0):
            raise PlanError(f"tolerance must be >= 0, got {tolerance:g}")
    if target_gamma is not None:
        target_gamma = positive("target_gamma", target_gamma)
    if max_probes is not None:
        if isinstance(max_probes, bool) or int(max_probes) != max_probes or max_probes < 1:
            raise PlanError(f"max_probes must be a positive integer, got {max_probes}")
        max_probes = int(max_probes)
    return tolerance, target_gamma, max_probes


def fixed_k(
    problem: CoverProblem, k: int, method: str, seed, time_limit: float, multistart: bool = True
):
    """The best k probes the planner finds: a local search on Gamma itself.

    :func:`planner.cover.best_with_k` gives the cover's k probes (filled up to k by the
    probe that lowers Gamma most, where the cover needs fewer). Unless elements are
    groups, single swaps on Gamma
    (:func:`planner.peers.swap_polish`) improve them; with ``multistart`` the same
    swaps also start from the max-min greedy and the A- and D-optimal designs, and
    the lowest Gamma wins. Swaps never raise Gamma, so the result is no worse than any of
    its starts (by construction: say so when comparing with those peers).

    Parameters
    ----------
    problem : planner.cover.CoverProblem
    k : int
        The number of probes.
    method : str
        The cover method for the first k (see :func:`planner.cover.solve`).
    seed : int or None
    time_limit : float
        Seconds for an exact method.
    multistart : bool
        Also polish the max-min, A- and D-optimal starts.

    Returns
    -------
    planner.cover.CoverResult

    Examples
    --------
    The best 3 of the rectangle's 8 candidates (a cover within 10% of Gamma_all needs 4;
    3 still bound x, y and theta, at a larger Gamma):

    >>> from planner import Part
    >>> from planner.cover import CoverProblem
    >>> from planner.probes import candidates
    >>> G = candidates(Part.builtin("rectangle"), 0.5).gradients
    >>> r = fixed_k(CoverProblem(G, 0.025, "2"), 3, "greedy", 0, 5.0)
    >>> len(r.probes), round(r.gamma, 4)
    (3, 0.1011)
    """
    from planner.peers import (  # peers imports the planar candidates
        a_optimal,
        best_addition,
        d_optimal,
        max_min,
        swap_polish,
    )

    result = best_with_k(problem, k, method, seed, time_limit)
    # The swaps run even after a claimed optimum: they cost little, and a claim they
    # beat is wrong (seen with the MILP's bisection on 6-D meshes).
    if problem.min_elements != problem.dim or not len(result.probes):
        return result
    G, eps, norm = problem.G, problem.eps, problem.norm
    chosen = [int(j) for j in result.probes]
    while len(chosen) < min(k, len(G)):  # a cover below k: more probes only lower Gamma
        free = np.ones(len(G), bool)
        free[chosen] = False
        chosen.append(best_addition(G, chosen, np.flatnonzero(free), eps, norm)[0])
    starts = {"cover": chosen}
    if multistart and k <= len(G):
        starts.update({"max-min": max_min(G, k, eps, norm), "a-optimal": a_optimal(G, k)})
        starts["d-optimal"] = d_optimal(G, k)
    best_name, best, g = "cover", None, math.inf
    for name, start in starts.items():
        polished = swap_polish(G, start, eps, norm)
        value = gamma(G[polished], eps, norm)
        if value < g * (1 - 1e-12):
            best_name, best, g = name, polished, value
    if not g < result.gamma * (1 - 1e-9):
        return result
    note = (
        f"swaps on Gamma from the {best_name} start lowered it from {result.gamma:.6g} to {g:.6g}"
    )
    return replace(result, elements=best, probes=best, gamma=g, notes=[*result.notes, note])


@dataclass(frozen=True)
class CoverRun:
    """What :func:`run_cover` found: the cover, Gamma_all, the proven count bound, and
    the seconds spent on the hull (Gamma_all) and on the cover.

    Attributes
    ----------
    result : planner.cover.CoverResult
    gamma_all : float
        Gamma with every candidate.
    lower_count : int or None
        A proven lower bound on the probe count (unit costs, no groups, no fixed k).
    hull_s, cover_s : float
        Seconds for Gamma_all and for the cover.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.probes import candidates
    >>> G = candidates(Part.builtin("rectangle"), 0.5).gradients
    >>> run = run_cover(G, 0.025, "2", check_targets(None, None, None), "exact", 0, 10.0)
    >>> isinstance(run, CoverRun), len(run.result.probes), run.lower_count
    (True, 4, 4)
    >>> round(run.gamma_all, 4), run.hull_s >= 0 and run.cover_s >= 0
    (0.0707, True)
    """

    result: object
    gamma_all: float
    lower_count: int | None
    hull_s: float = 0.0
    cover_s: float = 0.0


def run_cover(
    G: np.ndarray,
    eps: float,
    norm: str,
    targets: tuple,
    method: str,
    seed,
    time_limit: float,
    groups=None,
    costs=None,
) -> CoverRun:
    """Solve the cover for the checked ``targets`` (:func:`check_targets`) on gradients G.

    The lower bound is a probe count only for unit costs, no groups and no fixed k.

    Parameters
    ----------
    G : numpy.ndarray, shape (n, d)
        Candidate gradients over the planned coordinates.
    eps : float
    norm : str
    targets : tuple
        ``(tolerance, target_gamma, max_probes)`` from :func:`check_targets`.
    method, seed, time_limit
        As for :func:`planner.cover.solve`.
    groups, costs : optional
        Candidate groups chosen all or none, and costs per candidate or group.

    Returns
    -------
    CoverRun

    Examples
    --------
    >>> from planner import Part
    >>> from planner.probes import candidates
    >>> G = candidates(Part.builtin("rectangle"), 0.5).gradients
    >>> run = run_cover(G, 0.025, "2", check_targets(None, None, 3), "exact", 0, 10.0)
    >>> len(run.result.probes), round(run.result.gamma, 4), run.lower_count  # fixed k
    (3, 0.1011, None)
    """
    tolerance, target_gamma, max_probes = targets
    t0 = time.perf_counter()
    problem = CoverProblem(G, eps, norm, groups=groups, costs=costs)
    g_all = problem.gamma_all
    t1 = time.perf_counter()
    if max_probes is not None:
        result = fixed_k(problem, max_probes, method, seed, time_limit)
    else:
        target = target_gamma if target_gamma is not None else (1.0 + tolerance) * g_all
        result = solve(problem, target, method, seed, time_limit)
    lower = result.lower_bound
    lower_count = None
    if lower is not None and problem.unit_costs and groups is None and max_probes is None:
        lower_count = int(lower)
    return CoverRun(result, g_all, lower_count, t1 - t0, time.perf_counter() - t1)


#: The smallest eps, as a fraction of the part radius, that readings can resolve: a
#: reading of a length about R carries rounding of ~1e-16 R, and below ~1e-300 Gamma
#: itself underflows to 0 (found by review: ``--eps 1e-320`` was refused as "target
#: Gamma must be a positive number").
EPS_FLOOR = 1e-12


def resolvable_eps(eps: float, radius: float, units: str = "") -> float:
    """``eps`` back when readings of a part of this radius can resolve it.

    Parameters
    ----------
    eps : float
        The reading error bound (already checked positive).
    radius : float
        The part radius R, in the same units.
    units : str, optional
        For the message.

    Returns
    -------
    float

    Raises
    ------
    PlanError
        ``eps`` below :data:`EPS_FLOOR` times R, or not below R.

    Examples
    --------
    >>> resolvable_eps(0.025, 30.0)
    0.025
    >>> resolvable_eps(1e-320, 30.0, "mm")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: eps=9.99989e-321 mm is below what readings resolve (1e-12 ...
    """
    if not eps < radius:
        # Beyond R a reading says nothing of the pose (found by review: --eps 1e308 was
        # refused as "target Gamma must be a positive number, got inf").
        unit = f" {units}" if units else ""
        raise PlanError(
            f"eps={eps:g}{unit} is not below the part radius R = {radius:g}{unit}: "
            "readings that loose say nothing of the pose"
        )
    return _above_floor("eps", "readings", eps, radius, units)


def resolvable_sigma(sigma: float, radius: float, units: str = "") -> float:
    """``sigma`` back when poses of a part of this radius can resolve it.

    Below :data:`EPS_FLOOR` times R a displacement is lost in the rounding of the
    part's own coordinates, and the certificate's arithmetic over- and underflows
    (found by review: ``--sigma 1e-150`` printed numpy's overflow warnings, and at
    ``1e-200`` an underflowed bound of 5e-324 was called certified).

    Parameters
    ----------
    sigma : float
        The pose uncertainty (already checked positive).
    radius : float
        The part radius R, in the same units.
    units : str, optional
        For the message.

    Returns
    -------
    float

    Raises
    ------
    PlanError
        ``sigma`` below :data:`EPS_FLOOR` times R.

    Examples
    --------
    >>> resolvable_sigma(0.5, 30.0)
    0.5
    >>> resolvable_sigma(1e-150, 30.0, "mm")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: sigma=1e-150 mm is below what poses resolve (1e-12 of ...
    """
    return _above_floor("sigma", "poses", sigma, radius, units)


def _above_floor(name: str, what: str, value: float, radius: float, units: str) -> float:
    """``value`` back unless it is below :data:`EPS_FLOOR` times R (then a PlanError)."""
    if value < EPS_FLOOR * radius:
        unit = f" {units}" if units else ""
        raise PlanError(
            f"{name}={value:g}{unit} is below what {what} resolve "
            f"({EPS_FLOOR:g} of the part radius R = {radius:g}{unit})"
        )
    return value
