"""Range checks every plan applies to its inputs before any arithmetic."""

from __future__ import annotations

import math

from planner.defaults import DEFAULT_TOLERANCE
from planner.errors import PlanError

__all__ = [
    "positive",
    "check_targets",
    "EPS_FLOOR",
    "resolvable_eps",
    "informative_eps",
    "resolvable_sigma",
    "check_uncertainty",
]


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


def informative_eps(eps: float, sigma: float, units: str = "") -> float:
    """``eps`` back when it is below ``sigma``: readings that tell more than the prior.

    A reading known only within the prior's own uncertainty cannot narrow the pose
    (found by a new user's review: such plans ran and reported a Gamma above sigma).

    Raises
    ------
    PlanError
        ``eps`` not below ``sigma``.

    Examples
    --------
    >>> informative_eps(0.025, 0.5)
    0.025
    >>> informative_eps(0.5, 0.5, "mm")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: eps=0.5 mm is not below sigma=0.5 mm: readings that loose \
know less of the pose than the prior does
    """
    if not eps < sigma:
        unit = f" {units}" if units else ""
        raise PlanError(
            f"eps={eps:g}{unit} is not below sigma={sigma:g}{unit}: readings that loose "
            "know less of the pose than the prior does"
        )
    return eps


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


def check_uncertainty(sigma, eps, radius: float, units: str = "") -> tuple[float, float]:
    """``(sigma, eps)`` checked as every plan checks them, for a part of radius ``radius``.

    The one range check of the pose uncertainty and the reading error that the planners
    and the gymnasium environments share (:func:`positive`, :func:`resolvable_eps`,
    :func:`resolvable_sigma`, :func:`informative_eps`, in that order), so each refuses
    the same values with the same one-line message.

    Parameters
    ----------
    sigma, eps : float
        The pose uncertainty and the reading error bound, in the part's units.
    radius : float
        The part radius R.
    units : str, optional
        For the messages.

    Returns
    -------
    (float, float)

    Raises
    ------
    PlanError
        Either not a positive finite number, eps not below R or not below sigma, or
        either below what the part's coordinates resolve.

    Examples
    --------
    >>> check_uncertainty(0.3, 0.025, 30.0)
    (0.3, 0.025)
    >>> check_uncertainty(0.3, 1e10, 30.0, "mm")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: eps=1e+10 mm is not below the part radius R = 30 mm: readings \
that loose say nothing of the pose
    """
    sigma = positive("sigma", sigma)
    eps = positive("eps", eps)
    eps = resolvable_eps(eps, radius, units)
    sigma = resolvable_sigma(sigma, radius, units)
    return sigma, informative_eps(eps, sigma, units)
