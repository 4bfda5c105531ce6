"""Plan a probing strategy end to end, and the ``probe-plan/1`` JSON contract.

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025, method="exact")
>>> s.count, s.lower_bound
(4, 4)
>>> s2 = Strategy.from_json(s.to_json())
>>> s2.count == s.count and abs(s2.gamma - s.gamma) < 1e-12
True
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from planner.certificate.dispatch import certify
from planner.core.displacement import gamma, motion_bound, parse_norm, per_probe_rows
from planner.core.units import Length
from planner.defaults import (
    DEFAULT_EPS,
    DEFAULT_METHOD,
    DEFAULT_NORM,
    DEFAULT_SIGMA,
    DEFAULT_TIME_LIMIT,
    DEFAULT_TOLERANCE,
)
from planner.errors import PlanError
from planner.planar.arc_probes import ray_arc_hit
from planner.planar.features import feature_from_dict
from planner.planar.fit_error import probe_eps
from planner.planar.matching import check_same_part, min_incidence
from planner.planar.part import Part, original_from_dict
from planner.planar.probes import Probe, candidates, gradients
from planner.planar.validity import invalid_probes
from planner.plans.base import PlanBase
from planner.plans.checks import (
    check_targets,
    informative_eps,
    positive,
    resolvable_eps,
    resolvable_sigma,
)
from planner.plans.run import run_cover
from planner.plans.schema import (
    common_fields,
    finish_gamma,
    malformed_fields,
    parse_plan_text,
)
from planner.progress import stage

__all__ = [
    "Strategy",
    "plan",
    "parse_dofs",
    "DOF_NAMES",
    "SCHEMA",
    "READABLE_SCHEMAS",
    "DEFAULT_SIGMA",
    "DEFAULT_EPS",
    "DEFAULT_TOLERANCE",
]

SCHEMA = PlanBase.SCHEMA
#: Every plan schema :meth:`Strategy.from_json` reads (version 1: polygons, no features).
READABLE_SCHEMAS = ("probe-plan/1", "probe-plan/2")


@dataclass
class Strategy(PlanBase):
    """A chosen set of probes and how good it is.

    Attributes
    ----------
    part : Part
    sigma, eps : float
        Pose uncertainty and reading error, in the part's units.
    norm : str
        "1", "2" or "inf": the weighted pose metric.
    target : dict
        ``{"tolerance", "target_gamma", "max_probes"}``, unused ones None.
    method : str
        Which algorithm produced the probes.
    seed : int or None
    n_candidates : int
    probes : list of Probe
    gamma : float
        Gamma(S) of the chosen probes: the worst-case pose error they allow.
    gamma_all : float
        Gamma with every candidate: the best any subset can do.
    lower_bound : int or None
        Proven lower bound on the optimal count, where known.
    gamma_certified : float
        Bound on the pose error for the exact reading model over the whole sigma-ball
        (:mod:`planner.certificate.bound`); ``inf`` when it does not close.
    certified : bool
        True when ``gamma_certified`` is finite.
    elapsed_s : float
        Planning time (candidates included).
    candidates : Candidates or None
        All candidates (not serialized; None after ``from_json``).
    notes : list of str
    dofs : tuple of int
        The pose coordinates planned for (0 x, 1 y, 2 theta); Gamma and the
        certificate are over these. All three unless ``--dofs`` said otherwise.

    Examples
    --------
    >>> s = plan(Part.resolve("triangle"))  # sigma 0.5 mm, eps 0.025 mm, tolerance 0.1
    >>> s.count, s.lower_bound, s.n_candidates  # 5 of the 6 candidates, proven minimal
    (5, 5, 6)
    >>> round(s.gamma_all, 4), s.gamma <= 1.1 * s.gamma_all
    (0.0636, True)
    >>> s.certified, bool(s.gamma <= s.gamma_certified < 1.05 * s.gamma)
    (True, True)
    >>> round(s.strip_half_width / s.sigma, 6)  # sqrt(2) sigma in the 2-norm
    1.414214
    >>> back = Strategy.from_json(s.to_json())
    >>> back.count, back.candidates is None, abs(back.gamma - s.gamma) < 1e-12
    (5, True, True)
    >>> back.check_matches(Part.resolve("rectangle"))
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: the plan was made for part 'triangle' (3 edges), not for ...
    """

    dofs: tuple[int, ...] = (0, 1, 2)

    def __post_init__(self) -> None:
        self._fill_probe_eps()
        if self.certificate is None:
            self.certificate = certify(self)

    @property
    def strip_half_width(self) -> float:
        """Largest motion of any part point over the sigma-ball (probe validity)."""
        return motion_bound(self.sigma, self.norm)

    # -- JSON ------------------------------------------------------------------------
    def _dict_head(self) -> dict:
        # part.boundary lists the features; probes name theirs.
        return {"part": self.part.to_dict(), "units": self.part.units}

    @classmethod
    def from_json(cls, data: str | dict) -> Strategy:
        """Rebuild a strategy from ``probe-plan/1`` or ``/2`` JSON text or its parsed object.

        Raises
        ------
        PlanError
            Not a probe-plan document, or fields missing or inconsistent.
        """
        data = parse_plan_text(data)
        if data.get("dim", 2) != 2:
            dim = data.get("dim")
            raise PlanError(
                f"plan: a dim-{dim} plan is not planar (planner.kinds.load_plan reads it)"
            )
        if data.get("schema") not in READABLE_SCHEMAS:
            raise PlanError(f"plan: expected schema {' or '.join(map(repr, READABLE_SCHEMAS))}")
        if not isinstance(data.get("part"), dict):
            raise PlanError("plan: part must be an object with the part's vertices")
        pd = data["part"]
        with malformed_fields():
            boundary = pd.get("boundary") if data["schema"] != "probe-plan/1" else None
            if boundary is not None and not isinstance(boundary, list):
                raise PlanError("part.boundary must be a list of features")
            part = Part(
                pd["vertices"],
                name=pd.get("name", "part"),
                units=pd.get("units", "mm"),
                boundary=None if boundary is None else [feature_from_dict(f) for f in boundary],
                original=None if "original" not in pd else original_from_dict(pd["original"]),
            )
            if not isinstance(data["probes"], list) or not data["probes"]:
                raise PlanError("probes must be a non-empty list")
            probes = [Probe.from_dict(p) for p in data["probes"]]
            fields = common_fields(data, parse_dofs)
        if len(part.vertices) != len(pd["vertices"]):
            raise PlanError("plan: the part's vertices are not in stored (cleaned, CCW) form")
        probes = [_checked_probe(part, i, p) for i, p in enumerate(probes)]
        low = [i for i, p in enumerate(probes) if p.eps is not None and p.eps < fields["eps"]]
        if low:
            raise PlanError(
                f"plan: probe {low[0]}'s eps {probes[low[0]].eps:g} is below the plan's eps "
                f"{fields['eps']:g}: a probe is certified with at least the plan's bound"
            )
        bad = invalid_probes(part, probes, fields["sigma"], fields["norm"])
        if bad:
            i, why = bad[0]
            more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
            raise PlanError(
                f"plan: probe {i}{more} is not valid at the file's sigma "
                f"{fields['sigma']:g} {part.units}: {why}; plan again at that sigma"
            )
        if part.original is not None:  # the file keeps its drawing: check the bounds on it
            # A probe's own eps, or the plan's, against what the drawing gives it.
            low = cls.check_probe_eps
            view = _ProbeBounds(probes, fields["eps"], fields["sigma"], fields["norm"])
            low(view, part)
        s = cls(part=part, probes=probes, gamma=finish_gamma(probes, fields), **fields)
        s.notes.append(s.certificate.note)  # re-derived; the file's notes are marked its own
        return s.check_held_claim(data)

    def check_matches(self, part: Part) -> None:
        """Raise PlanError unless ``part`` is the part this plan was made for: its
        polygon and every boundary feature (lines, and arcs' centre, radius and angles)
        within eps/1000 times the probes' least incidence, so that no reading moves by
        more than eps/1000 (:func:`planner.planar.matching.check_same_part`), and no
        probe carries less eps than the part gives it (:meth:`check_probe_eps`)."""
        check_same_part(self.part, part, self.eps, incidence=min_incidence(self.probes))
        self.check_probe_eps(part)

    def check_probe_eps(self, part: Part) -> None:
        """Raise PlanError where a probe's stored ``eps`` is below what ``part`` gives it.

        A part read from a drawing with fitted curves adds the fit's deviation along each
        probe's ray to eps (:func:`planner.planar.fit_error.probe_eps`); a plan file whose
        probes carry less (an edited file, or one made without the drawing) would certify
        a model, not the part.

        Examples
        --------
        >>> s = plan(Part.resolve("rectangle"))
        >>> s.check_probe_eps(Part.resolve("rectangle"))  # nothing fitted: eps is enough
        """
        P = self.probes
        feats = [p.feature if p.feature >= 0 else int(part.edge_feature[p.edge]) for p in P]
        need = probe_eps(
            part,
            feats,
            [p.contact for p in P],
            [p.direction for p in P],
            [p.normal for p in P],
            self.sigma,
            self.norm,
            self.eps,
        )
        have = self.probe_eps
        # 1e-6: the same bound recomputed (from JSON, after a unit conversion) rounds.
        short = np.flatnonzero(have < need * (1.0 - 1e-6))
        if short.size:
            i = int(short[0])
            raise PlanError(
                f"probe {i} carries eps {have[i]:.6g} {part.units}, but its feature "
                f"{feats[i]} is fitted to the drawing's curve: it needs eps >= "
                f"{need[i]:.6g} {part.units} (plan again with this part)"
            )

    # -- plot ------------------------------------------------------------------------
    def plot(self, path: str | Path | None = None, ax=None):
        """Draw the part, all candidates, and the chosen probes with their strips.

        Parameters
        ----------
        path : str or Path, optional
            Write a PNG there.
        ax : matplotlib Axes, optional
            Draw into it instead of a new figure.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from planner.planar.plot import plot_strategy

        return plot_strategy(self, path, ax)


@dataclass
class _ProbeBounds:
    """What :meth:`Strategy.check_probe_eps` reads, before the strategy is built."""

    probes: list
    eps: float
    sigma: float
    norm: str

    @property
    def probe_eps(self) -> np.ndarray:
        return np.array([self.eps if p.eps is None else p.eps for p in self.probes], float)


def _checked_probe(part: Part, i: int, p: Probe) -> Probe:
    """The probe with contact, normal and gradient re-derived from its start, direction
    and edge (or arc); a plan whose stored geometry disagrees with its own part is refused."""
    if not 0 <= p.edge < part.n_edges:
        raise PlanError(f"plan: probe {i} targets edge {p.edge}, the part has {part.n_edges}")
    if not -1 <= p.feature < len(part.boundary):
        raise PlanError(f"plan: probe {i} targets feature {p.feature}, the part has fewer")
    feature = p.feature if p.feature >= 0 else int(part.edge_feature[p.edge])
    if part.boundary[feature].kind == "arc":
        return _checked_arc_probe(part, i, p, feature)
    a = part.vertices[p.edge]
    b = part.vertices[(p.edge + 1) % part.n_edges]
    n = part.normals[p.edge]
    denom = float(n @ p.direction)
    if not abs(denom) > 1e-9:
        raise PlanError(f"plan: probe {i} travels parallel to its edge {p.edge}")
    contact = p.start + float(n @ (a - p.start)) / denom * p.direction
    tol = 1e-6 * part.radius
    along = float((contact - a) @ (b - a)) / float((b - a) @ (b - a))
    length = float(np.linalg.norm(b - a))
    if (
        not (-tol / length <= along <= 1 + tol / length)
        or np.linalg.norm(contact - p.contact) > tol
    ):
        raise PlanError(
            f"plan: probe {i} does not meet edge {p.edge} at its stored contact "
            f"(the beam meets that edge's line at {contact.round(6).tolist()})"
        )
    g = gradients(part, contact[None], p.direction[None], n[None])[0]
    feature = int(part.edge_feature[p.edge])
    return Probe(p.start, p.direction, p.edge, contact, n.copy(), g, feature, p.eps)


def _checked_arc_probe(part: Part, i: int, p: Probe, feature: int) -> Probe:
    arc = part.boundary[feature]
    t = float(ray_arc_hit(p.start, p.direction, arc.center, arc.radius))
    tol = 1e-6 * part.radius
    contact = p.start + t * p.direction if math.isfinite(t) else None
    if contact is None or np.linalg.norm(contact - p.contact) > tol:
        raise PlanError(
            f"plan: probe {i} does not meet arc feature {feature} at its stored contact"
        )
    rel = contact - np.asarray(arc.center)
    if not arc.contains_angle(math.atan2(rel[1], rel[0])):
        raise PlanError(f"plan: probe {i} meets the circle of feature {feature} off the arc")
    n = rel / arc.radius
    g = gradients(part, contact[None], p.direction[None], n[None])[0]
    return Probe(p.start, p.direction, p.edge, contact, n, g, feature, p.eps)


#: Names of the pose coordinates, as ``--dofs`` and the plan JSON spell them.
DOF_NAMES = ("x", "y", "theta")


def parse_dofs(spec: str | Sequence[int] | Sequence[str] | None) -> tuple[int, ...]:
    """Pose coordinates to plan for: ``"xy"``, ``"x,theta"``, ``["x", "y"]``, ``(0, 2)``.

    Raises
    ------
    PlanError
        An unknown name, a repeat, or none.

    Examples
    --------
    >>> parse_dofs("xy"), parse_dofs("x,theta"), parse_dofs(None)
    ((0, 1), (0, 2), (0, 1, 2))
    """
    if spec is None:
        return (0, 1, 2)
    if isinstance(spec, str):
        text = spec.strip().lower().replace(" ", "")
        items: list = (
            text.split(",")
            if "," in text
            else ([text] if text in ("theta", "t") else list(text.replace("theta", "t")))
        )
    else:
        items = list(spec)
    out = []
    for item in items:
        if isinstance(item, int) and not isinstance(item, bool) and 0 <= item < 3:
            out.append(item)
        elif isinstance(item, str) and item in ("x", "y", "theta", "t", "th"):
            out.append({"x": 0, "y": 1}.get(item, 2))
        else:
            raise PlanError(f"dofs: expected x, y and/or theta (like xy or x,theta), got {spec!r}")
    if not out or len(set(out)) != len(out):
        raise PlanError(f"dofs: name each of x, y, theta at most once, got {spec!r}")
    return tuple(sorted(out))


def plan(
    part: Part,
    sigma: float = DEFAULT_SIGMA,
    eps: float = DEFAULT_EPS,
    norm: str = DEFAULT_NORM,
    tolerance: float | None = None,
    target_gamma: float | None = None,
    max_probes: int | None = None,
    method: str = DEFAULT_METHOD,
    directions: str | Sequence[float] | np.ndarray | None = None,
    interior: int = 0,
    groups: Sequence[Sequence[int]] | None = None,
    costs: Sequence[float] | None = None,
    seed: int | None = 0,
    time_limit: float = DEFAULT_TIME_LIMIT,
    dofs: str | Sequence[int] | None = None,
) -> Strategy:
    """Compute a near-minimal probing strategy for ``part``.

    Parameters
    ----------
    part : Part
    sigma : float or Length
        Pose uncertainty (radius of the weighted-norm ball), part units; a
        :class:`~planner.core.units.Length` with a unit is converted into them.
    eps : float or Length
        Reading error bound, part units (or a :class:`~planner.core.units.Length`).
    norm : {"1", "2", "inf"}
    tolerance : float, optional
        Target ``Gamma <= (1 + tolerance) Gamma_all``; the default target (0.1) when
        neither of the other two is given.
    target_gamma : float, optional
        Absolute target on Gamma.
    max_probes : int, optional
        Best Gamma with at most this many probes.
    method : {"auto", "bg", "greedy", "exact"}
    directions : optional
        Allowed travel directions: "normal" (default), "axis" or angles in degrees.
    interior : int
        Extra interior candidates per edge.
    groups : sequence of index sequences, optional
        Candidate indices chosen all or none (scanning arrays).
    costs : sequence of float, optional
        Cost per candidate (or per group).
    seed : int, optional
        Seed for bg; same inputs and seed, same strategy.
    time_limit : float
        Seconds for exact (and the auto default's exact run).
    dofs : str or sequence of int, optional
        Plan for these pose coordinates only (``"xy"``, ``"x,theta"``, ``(0, 1)``):
        for a part whose boundary leaves a motion unobservable (a disc's rotation).

    Returns
    -------
    Strategy

    Raises
    ------
    PlanError
        Bad parameters, no constraining candidates (naming an unobservable motion),
        or an unreachable target.

    Examples
    --------
    >>> part = Part.resolve("rectangle")
    >>> s = plan(part, sigma=0.5, eps=0.025, method="exact")
    >>> s.count, s.lower_bound, round(s.gamma, 4)  # exact proves 4 probes are needed
    (4, 4, 0.0707)
    >>> s.notes[-1][:40]
    'certified: pose error <= 0.0722435 mm fo'
    >>> t = plan(Part.resolve("triangle"), max_probes=3, method="exact")
    >>> t.count, round(t.gamma, 4)
    (3, 0.0744)
    >>> plan(part, sigma=0.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: sigma must be positive, got 0
    """
    t0 = time.perf_counter()
    # A Length with a unit (planner.core.units) is converted into the part's units here.
    sigma = sigma.in_units(part.units) if isinstance(sigma, Length) else sigma
    eps = eps.in_units(part.units) if isinstance(eps, Length) else eps
    if isinstance(target_gamma, Length):
        target_gamma = target_gamma.in_units(part.units)
    sigma = positive("sigma", sigma)
    eps = positive("eps", eps)
    time_limit = positive("time_limit", time_limit)
    norm = parse_norm(norm)
    tolerance, target_gamma, max_probes = check_targets(tolerance, target_gamma, max_probes)
    if max_probes is not None and costs is not None:
        raise PlanError("costs apply to the tolerance and target_gamma targets, not max_probes")
    eps = resolvable_eps(eps, part.radius, part.units)
    sigma = resolvable_sigma(sigma, part.radius, part.units)
    eps = informative_eps(eps, sigma, part.units)
    dof_idx = parse_dofs(dofs)
    stage("plan", "candidates")  # planner.progress: a listener's bar, if any
    cands = candidates(part, sigma, norm, directions=directions, interior=interior, dofs=dof_idx)
    # Each candidate's reading bound: eps, plus a fitted curve's deviation along its ray
    # (planner.planar.fit_error); the cover sees rows scaled to the common eps.
    cand_eps = probe_eps(
        part, cands.features, cands.contacts, cands.directions, cands.normals, sigma, norm, eps
    )
    G_all = per_probe_rows(cands.gradients[:, list(dof_idx)], eps, cand_eps)
    stage("plan", "cover")
    run = run_cover(
        G_all,
        eps,
        norm,
        (tolerance, target_gamma, max_probes),
        method,
        seed,
        time_limit,
        groups=groups,
        costs=costs,
    )
    result = run.result
    out = Strategy(
        part=part,
        sigma=sigma,
        eps=eps,
        norm=norm,
        target={"tolerance": tolerance, "target_gamma": target_gamma, "max_probes": max_probes},
        method=result.method,
        seed=seed,
        n_candidates=len(cands),
        probes=[
            replace(p, eps=float(cand_eps[i]))
            for i, p in zip(result.probes, cands.probes(result.probes), strict=True)
        ],
        gamma=gamma(G_all[result.probes], eps, norm),
        gamma_all=run.gamma_all,
        lower_bound=run.lower_count,
        elapsed_s=time.perf_counter() - t0,
        candidates=cands,
        notes=[*part.notes, *result.notes],
        dofs=dof_idx,
    )
    stage("plan", "certificate")
    fitted = out.probe_eps > eps
    if fitted.any():
        out.notes.append(
            f"{int(fitted.sum())} of {out.count} probes meet fitted curves: certified with "
            f"eps up to {float(out.probe_eps.max()):.6g} {part.units} (the fit's deviation "
            "from the drawing along the ray added)"
        )
    out.notes.append(out.certificate.note)
    return out
