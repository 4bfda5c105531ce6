"""Certified plans for curved parts: the largest sigma at which a sigma-valid plan certifies.

Why
---
A probe on an arc of radius r reads a contact that slides along the curve as the part
moves: over the sigma-ball its normal turns by about ``asin(h / r)`` (h the largest
motion of a part point), and its weighted gradient with it
(:func:`planner.certificate.arc_drift.arc_gradient_drift`). The finite-sigma certificate
contracts only when ``Gamma delta / (2 eps)`` is below one (``delta`` the drift), so on a
part whose every probe-able feature curves tightly (the lobes of a cycloidal disc:
r = 0.068 in, h = 0.028 in at the default sigma, ``delta ~ 0.45``) no plan valid at that
sigma certifies. Such a part certifies only for a smaller pose uncertainty; what a user
needs then is that sigma, named, and a plan made for it.

:func:`plan_certified` plans at the requested sigma; if that plan certifies it is
returned as it is. Otherwise it searches for the largest sigma below the requested one
at which a plan made for that sigma (so valid over its ball: validity is checked for
every pose of the ball the plan is for) certifies: steps down by :data:`SIGMA_SHRINK`
until one does, then bisects (geometrically) between the last failure and it. The plan
found is returned; its certificate note starts with one line naming both sigmas.
Certification need not be monotone in sigma, so this is the largest sigma *found*.

Examples
--------
>>> from planner import Part
>>> s = plan_certified(Part.builtin("rectangle"), 0.5, 0.025)
>>> s.certified, s.sigma
(True, 0.5)
"""

from __future__ import annotations

import dataclasses
import math

from planner.core.units import convert
from planner.errors import PlanError
from planner.planar.strategy import plan

__all__ = ["plan_certified", "SIGMA_SHRINK", "SIGMA_BISECTIONS"]

#: Factor by which the sigma search steps down until a plan certifies.
SIGMA_SHRINK = 0.8
#: Bisections between the last sigma that failed and the first that certified.
SIGMA_BISECTIONS = 4
# Steps down before giving up: 0.8^30 ~ 1e-3 of the requested sigma.
_MAX_STEPS = 30


def plan_certified(part, sigma, eps, plan_fn=None, **options):
    """A plan whose finite-sigma certificate closes, at the largest sigma found that allows one.

    Parameters
    ----------
    part : Part
    sigma, eps : float or Length
        As for :func:`planner.plan`.
    plan_fn : callable, optional
        The planner, ``plan_fn(part, sigma, eps, **options) -> Strategy``; default
        :func:`planner.plan`.
    **options
        Passed to ``plan_fn`` (norm, tolerance, method, directions, ...).

    Returns
    -------
    Strategy
        Certified at the requested sigma when possible; else certified at the largest
        sigma found below it, its certificate note starting with one line that names the
        requested sigma and the one planned for; else the plan at the requested sigma,
        uncertified, as :func:`planner.plan` made it.

    Raises
    ------
    PlanError
        When no plan exists at the requested sigma itself (its PlanError, unchanged):
        the search steps down only from a plan that fails to certify, so a sigma that
        leaves no probeable edge is the caller's to lower (found by review: the
        cycloidal disc at 0.5 mm in the inf-norm plans and certifies at 0.1 mm).

    Examples
    --------
    The search, with a planner whose certificate (as if the part curved tightly)
    fails for sigma above 0.45: it steps down to 0.4, then bisects geometrically
    between 0.4 and 0.5, ending at 0.4472:

    >>> import dataclasses, math
    >>> from planner import Part, plan
    >>> def fussy(part, sigma, eps, **options):
    ...     s = plan(part, sigma, eps, **options)
    ...     if sigma > 0.45:
    ...         s.certificate = dataclasses.replace(
    ...             s.certificate, gamma_certified=math.inf, certified=False)
    ...     return s
    >>> s = plan_certified(Part.builtin("rectangle"), 0.5, 0.025, plan_fn=fussy, method="greedy")
    >>> round(s.sigma, 4), s.certified
    (0.4472, True)
    >>> s.certificate.note.split(": ")[0]
    'no sigma-valid plan certifies at sigma 0.5 mm; the largest sigma found that does is 0.4472 mm'
    """
    if plan_fn is None:
        plan_fn = plan

    first = plan_fn(part, sigma, eps, **options)
    if first.certified:
        return first
    sigma0 = first.sigma  # in the part's units (a Length was converted)

    def attempt(s: float):
        try:
            out = plan_fn(part, s, eps, **options)
        except (PlanError, ValueError):  # no valid candidate at this sigma: not certified
            return None
        return out if out.certified else None

    best, fail = None, sigma0
    s = sigma0
    for _ in range(_MAX_STEPS):
        s *= SIGMA_SHRINK
        best = attempt(s)
        if best is not None:
            break
        fail = s
    if best is None:
        return first
    lo = best.sigma
    for _ in range(SIGMA_BISECTIONS):
        mid = math.sqrt(lo * fail)  # geometric: sigma spans decades
        got = attempt(mid)
        if got is not None:
            best, lo = got, mid
        else:
            fail = mid
    units = part.units
    in_mm = "" if units == "mm" else f" ({convert(best.sigma, units, 'mm'):.3g} mm)"
    line = (
        f"no sigma-valid plan certifies at sigma {sigma0:.4g} {units}; the largest sigma "
        f"found that does is {best.sigma:.4g} {units}{in_mm}: this plan is for that sigma"
    )
    cert = best.certificate
    best.certificate = dataclasses.replace(cert, note=f"{line}. {cert.note}")
    best.notes = [line if n == cert.note else n for n in best.notes] + [cert.note]
    return best
