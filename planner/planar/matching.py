"""Whether a plan's part is the real part: every boundary feature, not only the chords.

A plan file carries its part (the polygon and, beside it, the exact lines and arcs the
certificate was proven on). When the real part is given beside the plan, each feature
of the plan's boundary must be the part's own within :func:`match_tolerance`
(a thousandth of eps, scaled by the probes' least incidence: no reading moves by more): a line's
ends, an arc's centre, radius and end points (its angles times its radius), and its
side (convex or concave). Comparing the chord polygon alone let an arc moved by 1 eps
in the file pass, and the plan then certified a part that does not exist (found by
review: wrench.dxf's arc 14 moved by 1 eps, a consistent pose pair 1.235 x the bound).

Examples
--------
A half disc, and the same outline with its arc's centre moved by 0.026 mm (its chords
kept, so the polygon alone cannot tell them apart):

>>> import numpy as np
>>> from planner.planar.features import Arc
>>> from planner.planar.part import Part
>>> t = np.linspace(0, np.pi, 17)
>>> half = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
>>> arc, line = half.boundary
>>> moved = Part(half.vertices, boundary=[Arc((0.026, 0.0), 10.0, 0.0, np.pi), line])
>>> feature_mismatch(half, half, 2.5e-5) is None
True
>>> feature_mismatch(moved, half, 2.5e-5)
"arc 0 of the plan differs from the part's by 0.026 mm in its centre"
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import PlanError
from planner.planar.features import Feature

__all__ = [
    "MATCH_FRACTION",
    "match_tolerance",
    "min_incidence",
    "feature_mismatch",
    "check_same_part",
]

#: A plan's features must match the part's within this fraction of eps, times the
#: smallest incidence ``|n.d|`` of the plan's probes. A feature displaced by ``t``
#: moves a reading that meets it at incidence ``|n.d|`` by at most ``t / |n.d|`` (to
#: first order), so at ``t = eps |n.d|_min / 1000`` every reading of the plan moves by
#: at most a thousandth of its error bound, and Gamma (linear in eps) by as little.
#: Far above the rounding of reading one file twice (bit-identical) or of a unit
#: conversion (~1e-15 R).
MATCH_FRACTION = 1e-3

#: Floor of the tolerance, as a fraction of the part radius R: below it a length is lost
#: in the rounding of the part's own coordinates (only for eps below 1e-9 R).
_ROUNDING = 1e-12


def match_tolerance(eps: float, radius: float, incidence: float = 1.0) -> float:
    """How far a plan's feature may lie from the part's: ``eps |n.d|_min / 1000`` (or
    1e-12 R, the rounding floor, where that is larger).

    Parameters
    ----------
    eps : float
        The plan's reading error bound.
    radius : float
        The part radius R.
    incidence : float
        The smallest ``|n.d|`` of the plan's probes (:func:`min_incidence`).

    Examples
    --------
    >>> match_tolerance(0.025, 30.0)
    2.5e-05
    >>> match_tolerance(0.025, 30.0, incidence=0.5)
    1.25e-05
    >>> match_tolerance(1e-12, 30.0)
    3e-11
    """
    return max(MATCH_FRACTION * float(eps) * float(incidence), _ROUNDING * float(radius))


def min_incidence(probes) -> float:
    """The smallest ``|n.d|`` of probes with a ``normal`` and a ``direction`` (1 without any).

    Examples
    --------
    >>> from types import SimpleNamespace as P
    >>> min_incidence([P(normal=np.array([0.0, 1.0]), direction=np.array([0.6, -0.8]))])
    0.8
    """
    values = [abs(float(np.dot(p.normal, p.direction))) for p in probes]
    return min(values, default=1.0)


def _wrap(a: float) -> float:
    """An angle difference in (-pi, pi]."""
    return math.remainder(a, 2.0 * math.pi)


def _differences(f: Feature, g: Feature) -> list[tuple[str, float]]:
    """Each compared quantity of two features of one kind, as a length."""
    if f.kind == "line":
        return [
            ("start", math.dist(f.start, g.start)),
            ("end", math.dist(f.end, g.end)),
        ]
    r = max(f.radius, g.radius)
    return [
        ("centre", math.dist(f.center, g.center)),
        ("radius", abs(f.radius - g.radius)),
        ("start angle", r * abs(_wrap(f.start_angle - g.start_angle))),
        ("end angle", r * abs(_wrap(f.end_angle - g.end_angle))),
        ("span", r * abs(f.span - g.span)),
    ]


def feature_mismatch(stored, given, tol: float) -> str | None:
    """What first differs between two parts' boundaries by more than ``tol``, or None.

    Parameters
    ----------
    stored, given : Part
        The plan's part and the real one (same units).
    tol : float
        Largest allowed difference, a length (:func:`match_tolerance`).

    Returns
    -------
    str or None
        ``"arc 14 of the plan differs from the part's by 0.026 mm in its centre"``,
        or a count or kind mismatch; None when every feature matches.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> sq = Part([[0, 0], [10, 0], [10, 10], [0, 10]])
    >>> feature_mismatch(sq, Part([[0, 0], [10, 0], [10, 10.001], [0, 10]]), 2.5e-5)
    "line 1 of the plan differs from the part's by 0.001 mm in its end"
    >>> feature_mismatch(sq, Part([[0, 0], [10, 0], [0, 10]]), 2.5e-5)
    'the plan has 4 boundary features, the part 3'
    """
    u = stored.units
    a, b = stored.boundary, given.boundary
    if len(a) != len(b):
        return f"the plan has {len(a)} boundary features, the part {len(b)}"
    for k, (f, g) in enumerate(zip(a, b, strict=True)):
        if f.kind != g.kind:
            return f"feature {k} is {_a(f.kind)} in the plan but {_a(g.kind)} in the part"
        if f.kind == "arc" and f.convex != g.convex:
            side = "convex" if f.convex else "concave"
            return f"arc {k} of the plan is {side}, the part's is not"
        for what, d in _differences(f, g):
            if not d <= tol:  # NaN fails too
                return (
                    f"{f.kind} {k} of the plan differs from the part's by {d:.3g} {u} in its {what}"
                )
    return None


def _a(kind: str) -> str:
    return "an arc" if kind == "arc" else "a line"


def check_same_part(
    stored, given, eps: float, features: bool = True, incidence: float = 1.0
) -> None:
    """Refuse a plan whose part is not ``given``: its polygon and its features.

    Parameters
    ----------
    stored : Part
        The plan's part.
    given : Part
        The real part (the PART given beside ``--plan``), read in the plan's units.
    eps : float
        The plan's reading error bound (sets :func:`match_tolerance`).
    features : bool
        Compare the lines and arcs too (a plan modelled on the chord polygon, as
        conveyor layouts are, has line features only: its polygon is its model).
    incidence : float
        The smallest ``|n.d|`` of the plan's probes (:func:`min_incidence`).

    Raises
    ------
    PlanError
        One line: another part altogether (its name and edge count), or the feature
        that differs and by how much.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> tri = Part.builtin("triangle")
    >>> check_same_part(tri, tri, 0.025)
    >>> check_same_part(tri, Part.builtin("rectangle"), 0.025)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: the plan was made for part 'triangle' (3 edges), not for ...
    """
    tol = match_tolerance(eps, stored.radius, incidence)
    a, b = stored.vertices, given.vertices
    if a.shape != b.shape or not bool(np.all(np.abs(a - b) <= tol)):
        # The same name and edge count in other units read as no difference at all.
        ua, ub = stored.units, given.units
        units = ("", "") if ua == ub else (f" in {ua}", f" in {ub}")
        why = "" if ua == ub else f": the units differ ({ua}, not {ub})"
        if not why and stored.name == given.name and a.shape == b.shape:
            # Same name, same count: say where they differ (another view of a drawing).
            pa, pb = (tuple(float(f"{c:.6g}") for c in v.min(axis=0)) for v in (a, b))
            why = f": another outline (lowest-left point {pa} in the plan, {pb} given)"
        raise PlanError(
            f"the plan was made for part {stored.name!r} ({stored.n_edges} edges)"
            f"{units[0]}, not for {given.name!r} ({given.n_edges} edges){units[1]}{why}"
        )
    why = feature_mismatch(stored, given, tol) if features else None
    if why is not None:
        raise PlanError(
            f"plan: {why} (features must match within {tol:.3g} {stored.units}: "
            f"eps/{1 / MATCH_FRACTION:g} times the probes' least incidence {incidence:.3g})"
        )
