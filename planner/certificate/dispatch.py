"""The certificate's entry point: one :func:`certify` and one bisection for every plan kind.

The proof (:mod:`planner.certificate.bound`) is the same for every plan; what differs
between kinds is where the probes' drift rows and gradients come from, and which bounds
are tried:

- planar plans (gradients of dimension 3): each probe's drift by its feature's kind
  (:func:`planner.certificate.arc_drift.probe_drift`: lines and arcs), the per-probe
  bound, and the coupled midpoint bound (:mod:`planner.certificate.coupled`) where the
  first leaves room above Gamma;
- spatial plans (dimension 6): the facet and patch drift of
  :func:`planner.certificate.spatial.spatial_drift` and the per-probe bound.

A plan of fewer coordinates (``--dofs``) is certified over those only: the drift keeps
their columns (:meth:`planner.certificate.bound.Drift.of_dofs`), and the others are held
as :mod:`planner.certificate.held` says: unobservable ones (no gradient moves with them)
free over the ball, each probe's eps raised by what they can move its reading; observable
ones known, which the note says, with what the bound would be were they free.

This module sits above every drift module and imports them; none imports it (the
planners do, to certify what they planned).

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)
>>> c = certify(s)
>>> c.certified and 1.0 <= c.gamma_certified / s.gamma < 1.1
True
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.certificate.arc_drift import probe_drift
from planner.certificate.bound import Certificate, Drift, certified_gamma, with_slack
from planner.certificate.coupled import coupled_gamma_of
from planner.certificate.held import held_as, held_of, held_slack
from planner.core.displacement import per_probe_rows
from planner.core.pose import PLANAR_POSE, SPATIAL_POSE
from planner.errors import PlanError
from planner.spatial.dofs import dof_spec

__all__ = [
    "certify",
    "largest_closing_sigma",
    "uncertified_reason",
    "COUPLED_ABOVE",
    "COUPLED_ENOUGH",
]

#: The coupled bound (:mod:`planner.certificate.coupled`) is tried when the per-probe
#: bound stands more than this fraction above Gamma (or does not close); inf: never.
COUPLED_ABOVE = 0.05
#: ... and refines its cells until they stand within this fraction of Gamma (or its
#: budget ends).
COUPLED_ENOUGH = 0.03


@dataclass(frozen=True)
class _Kind:
    """What differs between plan kinds; :func:`certify` and the bisection do the rest.

    ``bound(strategy, sigma, until)`` returns the proven bound at ``sigma`` (``inf``
    when none closes), the drift it used, which bound closed (``until``: a bound
    that only decreases as it refines may stop below it) and the held coordinates'
    slack per probe (None unless some unobservable ones are held). ``certified_note(strategy,
    g, how)`` and ``uncertified_note(strategy, sigma, closing)`` word the certificate;
    ``closing()`` runs :func:`largest_closing_sigma`, only for the notes that name it.
    """

    bound: Callable[..., tuple[float, Drift, str, np.ndarray | None]]
    certified_note: Callable[..., str]
    uncertified_note: Callable[..., str]
    drift: Callable[..., Drift]


def certify(strategy, sigma: float | None = None) -> Certificate:
    """The certificate of a plan, planar or spatial (at its sigma by default).

    Parameters
    ----------
    strategy : Strategy or SpatialStrategy
    sigma : float, optional
        Certify for this ball instead (at most the plan's sigma: validity was proven
        for the plan's ball only).

    Returns
    -------
    Certificate
        Its note names the bound that closed, or why none did and the largest sigma
        (:func:`largest_closing_sigma`) at which one does.

    Raises
    ------
    PlanError
        ``sigma`` above the plan's.

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("rectangle"), 0.5, 0.025, method="exact")
    >>> round(certify(s).gamma_certified, 4), round(certify(s, sigma=0.25).gamma_certified, 4)
    (0.0722, 0.0715)
    >>> certify(s, sigma=1.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: cannot certify sigma 1 above the plan's 0.5

    A spatial plan goes through the same entry point:

    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.strategy import plan_mesh
    >>> m = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")
    >>> c = certify(m)
    >>> c.certified, c.gamma_certified == m.gamma_certified, c.note.split(" (")[0][-14:]
    (True, True, '6-D sigma-ball')
    """
    s = strategy
    kind = _kind(s)
    sig = s.sigma if sigma is None else float(sigma)
    if sig > s.sigma * (1 + 1e-12):
        raise PlanError(f"cannot certify sigma {sig:g} above the plan's {s.sigma:g}")
    g, drift, how, slack = kind.bound(s, sig, None)
    held = held_as(s.gradients, _dofs(s))
    if math.isfinite(g):
        note = kind.certified_note(s, g, how) + _held_words(s, held, sig)
        return Certificate(g, True, drift, note, held, slack)
    note = kind.uncertified_note(s, sig, lambda: largest_closing_sigma(s))
    return Certificate(math.inf, False, drift, note + _held_words(s, held, sig), held, slack)


def _dofs(s) -> tuple[int, ...]:
    return tuple(getattr(s, "dofs", range(s.POSE.dim)))


def _planned(s, G_full: np.ndarray, full: Drift, sigma: float):
    """The gradients and drift of the planned coordinates, and the slack of the held
    ones (None unless they are unobservable, :mod:`planner.certificate.held`)."""
    dofs = _dofs(s)
    G, drift = G_full[:, list(dofs)], full.of_dofs(dofs)
    if held_as(G_full, dofs) != "unobservable":
        return G, drift, None
    return G, drift, held_slack(G_full, full, dofs, sigma, s.norm)


def _own_bounds(s, G: np.ndarray, drift: Drift, slack):
    """Rows and drift scaled so the plan's eps bounds every probe: each probe's own
    reading bound (a fitted curve's deviation, :func:`planner.core.displacement.per_probe_rows`),
    then a held coordinate's slack, in reading units, on top (:func:`with_slack`)."""
    scale = s.eps / s.probe_eps
    slack = None if slack is None else np.asarray(slack, float) * scale
    G = per_probe_rows(np.asarray(G, float), s.eps, s.probe_eps)
    return with_slack(G, drift.scaled(scale), s.eps, slack)


def _held_words(s, held: str | None, sigma: float) -> str:
    """What the note says of the coordinates a plan holds ('' when it plans every one)."""
    if held is None:
        return ""
    names = ", ".join(s.POSE.coordinates[j] for j in held_of(_dofs(s), s.POSE.dim))
    if held == "unobservable":
        return (
            f"; {names} not observed (no reading moves with it): the bound holds with "
            "it anywhere in the sigma-ball"
        )
    # Observable but not planned: the bound assumes it known; say what freeing it costs.
    g = _free_bound(s, sigma)
    free = f"{g:.6g} {s.part.units}" if math.isfinite(g) else "no bound closes"
    return f"; {names} assumed known (at its nominal value): were it free over the ball, {free}"


def _free_bound(s, sigma: float) -> float:
    """The bound over the planned coordinates with the held ones free over the ball."""
    dofs = _dofs(s)
    full = _KINDS[s.POSE.name].drift(s, sigma)
    G_full = s.gradients
    slack = held_slack(G_full, full, dofs, sigma, s.norm)
    G, drift = _own_bounds(s, G_full[:, list(dofs)], full.of_dofs(dofs), slack)
    return certified_gamma(G, drift, s.eps, sigma, s.norm)


def largest_closing_sigma(strategy, steps: int = 30) -> float:
    """The largest sigma (at most the plan's) at which the same probes certify; 0 if none.

    Parameters
    ----------
    strategy : Strategy or SpatialStrategy
    steps : int
        Bisection steps on ``[0, sigma]``: the answer is within ``sigma / 2**steps``
        below the true threshold (it is the bracket's lower end, so it does close).

    Examples
    --------
    The rectangle's plan certifies at its own sigma, so the bisection only ever moves
    up, ending ``sigma / 2**steps`` short of it; so does a spatial plan's:

    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("rectangle"), 0.5, 0.025, method="exact")
    >>> largest_closing_sigma(s, steps=6), 0.5 * (1 - 2**-6)
    (0.4921875, 0.4921875)
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.strategy import plan_mesh
    >>> m = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=0.025, method="greedy")
    >>> largest_closing_sigma(m, steps=8)
    0.498046875
    """
    bound = _kind(strategy).bound
    lo, hi = 0.0, strategy.sigma
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if mid <= 0:
            break
        # The coupled bound only decreases as it refines: stopping it below 2 sigma
        # agrees with what certify() decides.
        if math.isfinite(bound(strategy, mid, 2.0 * mid)[0]):
            lo = mid
        else:
            hi = mid
    return lo


def _kind(strategy) -> _Kind:
    # By the plan's pose space (planner.plans.base.Plan.POSE), not by its dimension.
    pose = getattr(strategy, "POSE", PLANAR_POSE)
    if pose.name not in _KINDS:
        raise PlanError(f"no finite-sigma certificate for {pose.name} plans")
    return _KINDS[pose.name]


# -- planar plans ---------------------------------------------------------------------


def _planar_bound(s, sigma: float, until: float | None):
    """The smaller of the per-probe bound and the coupled one, and which one it was."""
    G, drift, slack = _planned(s, s.gradients, _planar_drift(s, sigma), sigma)
    g = certified_gamma(*_own_bounds(s, G, drift, slack), s.eps, sigma, s.norm)
    # The coupled bound costs a branch and bound: only where the first leaves room (it
    # covers plans of every coordinate only, so it sees no held slack).
    if math.isfinite(COUPLED_ABOVE) and not g <= s.gamma * (1.0 + COUPLED_ABOVE):
        c = coupled_gamma_of(s, sigma, drift, until=until, enough=s.gamma * (1.0 + COUPLED_ENOUGH))
        if c < min(g, 2.0 * sigma):
            return c, drift, "coupled midpoint bound", slack
    return g, drift, "per-probe drift bound", slack


def _planar_drift(s, sigma: float) -> Drift:
    """Every probe's drift over every coordinate (lines and arcs)."""
    return probe_drift(s.part, s.probes, sigma, s.norm)


def _planar_certified(s, g: float, how: str) -> str:
    over = "" if len(_dofs(s)) == s.POSE.dim else f" in {', '.join(s.DOF_NAMES[d] for d in s.dofs)}"
    return (
        f"certified: pose error{over} <= {g:.6g} {s.part.units} for the exact model over "
        f"the sigma-ball ({g / s.gamma:.4f} Gamma, {how})"
    )


def _planar_uncertified(s, sigma: float, closing) -> str:
    units = s.part.units
    best = closing()
    hint = f"; it closes for sigma <= {best:.3g} {units}" if best > 0 else ""
    why = uncertified_reason(s, sigma)
    return f"no finite-sigma certificate at sigma {sigma:g} {units}: {why}{hint}"


def uncertified_reason(strategy, sigma: float | None = None) -> str:
    """Why a planar certificate may not close: readings no sharper than the ball, arcs
    that curve a lot, or a part too small for the ball.

    The text completes the note of an uncertified plan ("no finite-sigma certificate
    at sigma ...: <reason>"). A bound must end below the sigma-ball's diameter 2 sigma
    (the ball alone bounds the error by that), so where first-order Gamma is not below
    it the readings cannot help at this eps, whatever the part (found by review: the
    triangle at sigma 0.02, eps 0.025 was said to be too small). Otherwise it names the
    smallest radius among the plan's arc probes, or the part's size.

    Parameters
    ----------
    strategy : Strategy
    sigma : float, optional
        The ball's radius (default the plan's).

    Examples
    --------
    >>> import numpy as np
    >>> from planner import Part, plan
    >>> uncertified_reason(plan(Part.resolve("rectangle")))
    'the part is too small for it'
    >>> uncertified_reason(plan(Part.resolve("triangle"), 0.03, 0.025))[:50]
    'Gamma 0.0671 mm is not below the ball diameter 2 s'
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> arc = half_disc.boundary[0]  # radius 10 about the origin; centroid (0, 4.24)
    >>> uncertified_reason(plan(half_disc, 0.5, 0.025))
    'its arc probes (radius down to 10 mm) turn their normals too much over the sigma-ball for it'
    """
    part = strategy.part
    sigma = strategy.sigma if sigma is None else float(sigma)
    if not strategy.gamma < 2.0 * sigma:
        return (
            f"Gamma {strategy.gamma:.3g} {part.units} is not below the ball diameter "
            f"2 sigma = {2.0 * sigma:.3g} {part.units}, which bounds the error without "
            "probes (eps is too large for this sigma)"
        )
    radii = [
        part.boundary[p.feature].radius
        for p in strategy.probes
        if p.feature >= 0 and part.boundary[p.feature].kind == "arc"
    ]
    if radii:
        return (
            f"its arc probes (radius down to {min(radii):.3g} {part.units}) turn their "
            "normals too much over the sigma-ball for it"
        )
    return "the part is too small for it"


# -- spatial plans --------------------------------------------------------------------


def _spatial_bound(s, sigma: float, until: float | None):
    """The per-probe bound of a spatial plan (``until`` unused: it does not refine)."""
    # Imported here: planning a planar part need not load the mesh stack (trimesh).
    from planner.spatial.probes import spatial_gradients

    drift = _spatial_drift(s, sigma)
    if len(s.dofs) == s.POSE.dim:
        # The gradients re-derived from the contacts the drift was bounded at.
        contacts, dirs, normals = (
            np.array([getattr(q, f) for q in s.probes]) for f in ("contact", "direction", "normal")
        )
        G = spatial_gradients(s.part.centroid, s.part.radius, contacts, dirs, normals)
        return (
            certified_gamma(*_own_bounds(s, G, drift, None), s.eps, sigma, s.norm),
            drift,
            "",
            None,
        )
    G, drift, slack = _planned(s, s.gradients, drift, sigma)
    return (
        certified_gamma(*_own_bounds(s, G, drift, slack), s.eps, sigma, s.norm),
        drift,
        "",
        slack,
    )


def _spatial_drift(s, sigma: float) -> Drift:
    """Every probe's drift over every coordinate (facets and patches)."""
    from planner.certificate.spatial import spatial_drift

    starts, dirs, contacts, normals = (
        np.array([getattr(q, f) for q in s.probes])
        for f in ("start", "direction", "contact", "normal")
    )
    # A plan on exact faces bounds its own probes' drift (planner.brep: cylinders).
    own = getattr(s, "probe_drift", None)
    if own is not None:
        return own(sigma)
    return spatial_drift(s.part, starts, dirs, contacts, normals, sigma, s.norm)


def _spatial_certified(s, g: float, how: str) -> str:
    units = s.part.units
    if len(s.dofs) == s.POSE.dim:
        return (
            f"certified: pose error <= {g:.6g} {units} for the exact model over the "
            f"6-D sigma-ball ({g / s.gamma:.4f} Gamma)"
        )
    return (
        f"certified: pose error in {dof_spec(s.dofs)} <= {g:.6g} {units} for the exact model "
        f"over the sigma-ball ({g / s.gamma:.4f} Gamma)"
    )


def _spatial_uncertified(s, sigma: float, closing) -> str:
    units = s.part.units
    if len(s.dofs) != 6:
        return f"no finite-sigma certificate for {dof_spec(s.dofs)} at sigma {sigma:g} {units}"
    best = closing()
    if best > 0:
        why = f"the part is too small; it closes for sigma <= {best:.3g} {units}"
    else:
        # No smaller ball helps: the bound must end below the ball's diameter 2 sigma,
        # and shrinking sigma shrinks that faster than it shrinks the gradients' drift.
        why = (
            f"no sigma up to {sigma:g} closes (Gamma {s.gamma:.3g} {units} is not small "
            "against the ball, or the probes' gradients drift too far over it)"
        )
    return f"no finite-sigma certificate at sigma {sigma:g} {units}: {why}"


_KINDS = {
    PLANAR_POSE.name: _Kind(_planar_bound, _planar_certified, _planar_uncertified, _planar_drift),
    SPATIAL_POSE.name: _Kind(
        _spatial_bound, _spatial_certified, _spatial_uncertified, _spatial_drift
    ),
}
