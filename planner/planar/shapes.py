"""Built-in parts, sized in millimetres like real small parts.

Fixed shapes: ``triangle`` (the thesis's running example), ``rectangle``, ``l-bracket``,
``t-slot`` (a 20 mm aluminium extrusion profile with a T-slot in each face) and
``star``. Families: ``gear:N`` (N trapezoidal teeth, module 2 mm) and
``random:N:SEED[:star|:twist]``, a seeded simple polygon with N edges: star-shaped
(a radial polygon) or not (the radial polygon twisted into a spiral); without the last
field the seed picks either kind. Both families reach 10^5 edges for benchmarks.

Shapes are vertex arrays and names; :meth:`planner.planar.part.Part.builtin` makes the
part (this module sits below it).

Examples
--------
>>> from planner.planar.shapes import outline
>>> vertices, name = outline("random:200:3:twist")
>>> vertices.shape, name
((200, 2), 'random:200:3:twist')
"""

from __future__ import annotations

import math
import numbers
import re

import numpy as np

from planner.errors import PartError
from planner.planar.outline import clean_outline

__all__ = [
    "outline",
    "names",
    "gear",
    "random_polygon",
    "FIXED",
    "MAX_GEAR_TEETH",
    "MAX_RANDOM_EDGES",
    "MAX_SEED",
]

#: Most teeth ``gear:N`` builds (4 vertices each): large enough for benchmarks,
#: small enough that a typo cannot exhaust memory.
MAX_GEAR_TEETH = 100_000
#: Most edges ``random:N:SEED`` builds.
MAX_RANDOM_EDGES = 1_000_000
#: Largest seed: numpy's generators take any non-negative integer; 64 bits is plenty.
MAX_SEED = 2**64 - 1


def _t_slot() -> np.ndarray:
    """20 x 20 extrusion: slot opening 6.2, undercut 9 wide, lip 1.5, depth 5."""
    half, open_half, inner_half, lip, depth = 10.0, 3.1, 4.5, 1.5, 5.0
    # One face (the bottom, y = -half), left to right, as seen walking CCW.
    face = [
        (-half, -half),
        (-open_half, -half),
        (-open_half, -half + lip),
        (-inner_half, -half + lip),
        (-inner_half + 1.5, -half + depth),
        (inner_half - 1.5, -half + depth),
        (inner_half, -half + lip),
        (open_half, -half + lip),
        (open_half, -half),
    ]
    pts = []
    for k in range(4):
        c, s = math.cos(k * math.pi / 2), math.sin(k * math.pi / 2)
        pts += [(c * x - s * y, s * x + c * y) for x, y in face]
    return np.array(pts) + half


def _star(points: int = 5, outer: float = 25.0, inner: float = 10.0) -> np.ndarray:
    k = np.arange(2 * points)
    r = np.where(k % 2 == 0, outer, inner)
    a = math.pi / 2 + k * math.pi / points
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


FIXED: dict[str, np.ndarray] = {
    "triangle": np.array([[0.0, 0.0], [50.0, 0.0], [15.0, 35.0]]),
    "rectangle": np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 25.0], [0.0, 25.0]]),
    "l-bracket": np.array(
        [[0.0, 0.0], [40.0, 0.0], [40.0, 10.0], [10.0, 10.0], [10.0, 30.0], [0.0, 30.0]]
    ),
    "t-slot": _t_slot(),
    "star": _star(),
}


def gear(teeth: int, module: float = 2.0) -> np.ndarray:
    """Outline of a spur gear with trapezoidal teeth: four vertices per tooth.

    Parameters
    ----------
    teeth : int
        Number of teeth, at least 3.
    module : float
        Pitch diameter over teeth (mm); addendum = module, dedendum = 1.25 module.

    Raises
    ------
    PartError
        Teeth not an integer in 3..MAX_GEAR_TEETH, or module not a positive number.

    Examples
    --------
    >>> gear(3).shape
    (12, 2)
    """
    _check_int(teeth, "gear teeth", 3, MAX_GEAR_TEETH)
    _check_length(module, "gear module")
    rp = teeth * module / 2.0
    ra, rr = rp + module, rp - 1.25 * module
    pitch = 2 * math.pi / teeth
    # Angular positions within one pitch: root land, rising flank, tip land, falling flank.
    fractions = np.array([0.0, 0.25, 0.5, 0.75])
    radii = np.array([rr, ra, ra, rr])
    base = np.arange(teeth)[:, None] * pitch + fractions[None, :] * pitch
    r = np.broadcast_to(radii, base.shape)
    return np.column_stack([(r * np.cos(base)).ravel(), (r * np.sin(base)).ravel()])


def random_polygon(n: int, seed: int, kind: str | None = None, radius: float = 25.0) -> np.ndarray:
    """The vertices of a seeded simple polygon with ``n`` edges and mean radius ``radius`` (mm).

    Parameters
    ----------
    n : int
        Number of edges, at least 3.
    seed : int
        Seed of the generator; same seed, same polygon.
    kind : {"star", "twist", None}
        ``"star"``: a radial polygon, star-shaped about the origin. ``"twist"``: the
        same twisted into a spiral, which is not star-shaped. ``None``: the seed picks.
    radius : float
        Mean distance of the vertices from the origin.

    Returns
    -------
    numpy.ndarray, shape (n, 2)

    Raises
    ------
    PartError
        ``n`` or ``seed`` out of range or not integers, an unknown kind, or a radius
        that is not a positive number.

    Examples
    --------
    >>> random_polygon(12, 0, "star").shape
    (12, 2)
    """
    return _random_polygon(n, seed, kind, radius)[0]


def _random_polygon(
    n: int, seed: int, kind: str | None, radius: float = 25.0
) -> tuple[np.ndarray, str]:
    """The vertices and the kind (the seed's pick when ``kind`` is None)."""
    _check_int(n, "random polygon edges N", 3, MAX_RANDOM_EDGES)
    _check_int(seed, "random polygon SEED", 0, MAX_SEED)
    _check_length(radius, "random polygon radius")
    rng = np.random.default_rng(seed)
    if kind is None:
        kind = "star" if rng.random() < 0.5 else "twist"
    if kind not in ("star", "twist"):
        raise PartError(f"random polygon kind must be 'star' or 'twist', got {kind!r}")
    # Jittered angles keep every gap under pi, so the radial polygon is simple.
    angles = 2 * math.pi * (np.arange(n) + rng.uniform(0.0, 0.7, n)) / n
    harmonics = rng.normal(0, 1, (4, 2)) / np.arange(2, 6)[:, None] ** 1.5
    low = sum(
        h[0] * np.cos((k + 2) * angles) + h[1] * np.sin((k + 2) * angles)
        for k, h in enumerate(harmonics)
    )
    # Jitter shrinks like 1/n so that large polygons stay outlines, not radial zigzags.
    radii = radius * (1.0 + 0.25 * low + 0.35 * rng.uniform(-1.0, 1.0, n) * min(1.0, 20.0 / n))
    radii = np.clip(radii, 0.3 * radius, None)
    star = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    if kind == "star":
        return star, kind
    twist = rng.uniform(1.0, 2.0)
    for _ in range(12):
        rel = (radii - radii.min()) / max(np.ptp(radii), 1e-12)
        a = angles + twist * rel
        pts = np.column_stack([radii * np.cos(a), radii * np.sin(a)])
        try:
            clean_outline(pts)  # the part's own checks: is the twisted outline simple?
            return pts, kind
        except PartError:
            twist *= 0.7  # a twisted chord crossed a neighbour: twist less
    return star, kind


def names() -> list[str]:
    """Built-in names, with the two families as patterns.

    Returns
    -------
    list of str
        The fixed shapes of :data:`FIXED` in order, then ``"gear:N"`` and
        ``"random:N:SEED[:star|:twist]"``; each is a valid :func:`outline` argument once
        the pattern's fields are filled in.

    Examples
    --------
    >>> names()  # doctest: +NORMALIZE_WHITESPACE
    ['triangle', 'rectangle', 'l-bracket', 't-slot', 'star',
     'gear:N', 'random:N:SEED[:star|:twist]']
    >>> len(outline(names()[0])[0])
    3
    """
    return [*FIXED, "gear:N", "random:N:SEED[:star|:twist]"]


def _check_int(value: object, what: str, lo: int, hi: int) -> None:
    # numpy integers are fine; bools and floats (even 5.0) are not counts.
    if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
        raise PartError(f"{what} must be an integer, got {type(value).__name__}")
    if not lo <= int(value) <= hi:
        raise PartError(f"{what} must be in {lo}..{hi}, got {int(value)}")


def _check_length(value: object, what: str) -> None:
    ok = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    if not (ok and math.isfinite(float(value)) and 0 < float(value) <= 1e12):
        raise PartError(f"{what} must be a positive length up to 1e12, got {value!r:.40}")


def _short(spec: str) -> str:
    return repr(spec if len(spec) <= 40 else spec[:37] + "...")


def _int_field(text: str, what: str, spec: str) -> int:
    # A plain decimal only: int() would also take "1_0" and fail slowly on 5000 digits.
    digits = text.strip()
    if not re.fullmatch(r"[+-]?[0-9]+", digits):
        raise PartError(
            f"built-in {_short(spec)}: {what} must be a decimal integer, got {text[:25]!r}"
        )
    if len(digits) > 25:
        raise PartError(f"built-in {_short(spec)}: {what} has {len(digits)} digits, too large")
    return int(digits)


def outline(spec: str) -> tuple[np.ndarray, str]:
    """The vertices and name of a built-in part.

    Parameters
    ----------
    spec : str
        A fixed name, ``gear:N`` or ``random:N:SEED[:star|:twist]`` (case-insensitive).

    Returns
    -------
    vertices : numpy.ndarray, shape (N, 2)
    name : str
        The canonical name (lower case; a random polygon's kind filled in).

    Raises
    ------
    PartError
        An unknown name, or a family with missing, non-integer or out-of-range fields.

    Examples
    --------
    >>> vertices, name = outline("Gear:12")
    >>> vertices.shape, name
    ((48, 2), 'gear:12')
    >>> outline("random:5")
    Traceback (most recent call last):
    ...
    planner.errors.PartError: built-in 'random:5': expected random:N:SEED[:star|:twist]
    """
    if not isinstance(spec, str):
        raise PartError(f"a built-in part name must be a string, got {type(spec).__name__}")
    key = spec.strip().lower()
    if key in FIXED:
        return FIXED[key], key
    head, *rest = key.split(":")
    try:
        if head == "gear":
            if len(rest) != 1:
                raise PartError("expected gear:N")
            n = _int_field(rest[0], "N", spec)
            return gear(n), f"gear:{n}"
        if head == "random":
            if len(rest) not in (2, 3):
                raise PartError("expected random:N:SEED[:star|:twist]")
            n = _int_field(rest[0], "N", spec)
            seed = _int_field(rest[1], "SEED", spec)
            pts, kind = _random_polygon(n, seed, rest[2] if len(rest) == 3 else None)
            return pts, f"random:{n}:{seed}:{kind}"
    except PartError as exc:
        msg = str(exc)
        raise PartError(
            msg if msg.startswith("built-in") else f"built-in {_short(spec)}: {msg}"
        ) from None
    raise PartError(
        f"unknown part {_short(spec)}: not a file, and not a built-in ({', '.join(names())})"
    )
