"""A prior over poses: a rotation range (or any rotation) and a window of positions.

The prior says where the part may be before any reading: its rotation about the
centroid anywhere on the circle (``any``) or within +-DEG of nominal, and its
centroid's displacement anywhere in a disc of radius ``window`` (in the part's units).
It is independent of the kind of part: a pose space's rotation coordinate is turned,
its translation coordinates moved within the disc; poses are displacements in the
planar convention (rotate about the centroid, then translate).

Derivation: docs/theory/identification.md#theory-prior

Examples
--------
>>> prior = PosePrior(None, 10.0)
>>> prior.describe(), prior.theta_domain(4)
('any rotation, centroid within 10 mm', (0.0, 1.5707963267948966))
>>> PosePrior.from_dict(prior.to_dict()) == prior
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import PlanError

__all__ = ["PosePrior", "parse_rotation", "wrap_angle", "pose_distance"]


def parse_rotation(text: str | float | None) -> float | None:
    """``"any"`` (None: the whole circle) or a half range in degrees in (0, 180].

    Raises
    ------
    PlanError
        Not ``any`` and not a number in (0, 180].

    Examples
    --------
    >>> parse_rotation("any"), parse_rotation("30"), parse_rotation(None)
    (None, 30.0, None)
    >>> parse_rotation("200")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: rotation must be 'any' or degrees in (0, 180], got '200'
    """
    if text is None or (isinstance(text, str) and text.strip().lower() == "any"):
        return None
    try:
        deg = float(text)
    except (TypeError, ValueError):
        deg = math.nan
    if not (0.0 < deg <= 180.0):
        raise PlanError(f"rotation must be 'any' or degrees in (0, 180], got {text!r}")
    return deg


def wrap_angle(a, period: float) -> np.ndarray:
    """Angles folded into ``(-period / 2, period / 2]``.

    Examples
    --------
    >>> wrap_angle(np.array([3.0, -3.0, 0.5]), math.pi).round(4).tolist()
    [-0.1416, 0.1416, 0.5]
    """
    a = np.asarray(a, float)
    return a - period * np.ceil(a / period - 0.5)


def pose_distance(a, b, radius: float, symmetry: int = 1) -> np.ndarray:
    """Weighted 2-norm distance ``||(dx, dy, R dtheta)||`` of poses, dtheta modulo
    ``2 pi / symmetry`` (a part of symmetry n looks the same turned by 2 pi / n).

    Examples
    --------
    >>> pose_distance([0.0, 0, 0], [[3.0, 4, 0], [0, 0, math.pi]], 10.0, 2).round(9).tolist()
    [5.0, 0.0]
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    dth = wrap_angle(d[..., 2], 2.0 * math.pi / symmetry)
    return np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (radius * dth) ** 2)


@dataclass(frozen=True)
class PosePrior:
    """Where the part may be: a rotation range and a disc of centroid positions.

    Parameters
    ----------
    rotation_deg : float or None
        Half range of the rotation about the centroid, degrees in (0, 180]; None for
        any rotation.
    window : float
        Radius of the disc the centroid's displacement lies in, in ``units`` (> 0).
    units : str
        The part's length unit.

    Raises
    ------
    PlanError
        A window that is not positive and finite, or a rotation out of (0, 180].

    Examples
    --------
    >>> p = PosePrior(30.0, 5.0)
    >>> p.describe(), [round(t, 4) for t in p.theta_domain(1)]
    ('rotation within +-30 deg, centroid within 5 mm', [-0.5236, 0.5236])
    >>> s = p.sample(np.random.default_rng(0), 1000, 1)
    >>> bool((np.hypot(s[:, 0], s[:, 1]) <= 5).all() and (abs(s[:, 2]) <= 0.5236).all())
    True
    >>> PosePrior(None, 0.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: window must be a positive length, got 0.0
    """

    rotation_deg: float | None
    window: float
    units: str = "mm"

    def __post_init__(self) -> None:
        w = self.window
        if isinstance(w, bool) or not isinstance(w, int | float) or not (0 < w < math.inf):
            raise PlanError(f"window must be a positive length, got {w!r}")
        object.__setattr__(self, "window", float(w))
        if self.rotation_deg is not None:
            object.__setattr__(self, "rotation_deg", parse_rotation(self.rotation_deg))

    @property
    def any_rotation(self) -> bool:
        """True when the rotation may be anything."""
        return self.rotation_deg is None

    def period(self, symmetry: int) -> float:
        """The rotation period of a part of this symmetry order: 2 pi / n."""
        return 2.0 * math.pi / symmetry

    def theta_domain(self, symmetry: int) -> tuple[float, float]:
        """The rotations that represent every pose modulo the symmetry.

        ``(0, 2 pi / n)`` for any rotation, or when the range spans a whole period;
        else ``(-half, half)``.
        """
        period = self.period(symmetry)
        if self.rotation_deg is None or 2.0 * math.radians(self.rotation_deg) >= period:
            return (0.0, period)
        half = math.radians(self.rotation_deg)
        return (-half, half)

    def sample(self, rng: np.random.Generator, n: int, symmetry: int = 1) -> np.ndarray:
        """``n`` poses (x, y, theta) uniform over the prior (theta in its domain)."""
        lo, hi = self.theta_domain(symmetry)
        r = self.window * np.sqrt(rng.random(n))
        a = rng.uniform(0.0, 2.0 * math.pi, n)
        return np.column_stack([r * np.cos(a), r * np.sin(a), rng.uniform(lo, hi, n)])

    def describe(self) -> str:
        """One phrase: ``any rotation, centroid within 10 mm``."""
        rot = (
            "any rotation"
            if self.rotation_deg is None
            else f"rotation within +-{self.rotation_deg:g} deg"
        )
        return f"{rot}, centroid within {self.window:g} {self.units}"

    def to_dict(self) -> dict:
        """The plan file's ``prior`` object."""
        return {
            "rotation": "any" if self.rotation_deg is None else self.rotation_deg,
            "window": self.window,
            "units": self.units,
        }

    @classmethod
    def from_dict(cls, data: dict) -> PosePrior:
        """Read a ``prior`` object (``rotation``: ``"any"`` or degrees; ``window``)."""
        if not isinstance(data, dict):
            raise PlanError("plan: prior must be an object with rotation and window")
        try:
            return cls(parse_rotation(data["rotation"]), data["window"], str(data["units"]))
        except KeyError as exc:
            raise PlanError(f"plan: prior lacks {exc}") from None
