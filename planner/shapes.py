"""Built-in parts, sized in millimetres like real small parts.

Fixed shapes: ``triangle`` (the thesis's running example), ``rectangle``, ``l-bracket``,
``t-slot`` (a 20 mm aluminium extrusion profile with a T-slot in each face) and
``star``. Families: ``gear:N`` (N trapezoidal teeth, module 2 mm) and
``random:N:SEED[:star|:twist]``, a seeded simple polygon with N edges: star-shaped
(a radial polygon) or not (the radial polygon twisted into a spiral); without the last
field the seed picks either kind. Both families reach 10^5 edges for benchmarks.

Examples
--------
>>> from planner.shapes import make
>>> make("t-slot").is_convex
False
>>> make("random:200:3:twist").n_edges
200
"""

from __future__ import annotations

import math

import numpy as np

from planner.part import Part, PartError

__all__ = ["make", "names", "gear", "random_polygon", "FIXED"]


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
    """
    if teeth < 3:
        raise PartError(f"gear:N needs N >= 3 teeth, got {teeth}")
    rp = teeth * module / 2.0
    ra, rr = rp + module, rp - 1.25 * module
    pitch = 2 * math.pi / teeth
    # Angular positions within one pitch: root land, rising flank, tip land, falling flank.
    fractions = np.array([0.0, 0.25, 0.5, 0.75])
    radii = np.array([rr, ra, ra, rr])
    base = np.arange(teeth)[:, None] * pitch + fractions[None, :] * pitch
    r = np.broadcast_to(radii, base.shape)
    return np.column_stack([(r * np.cos(base)).ravel(), (r * np.sin(base)).ravel()])


def random_polygon(n: int, seed: int, kind: str | None = None, radius: float = 25.0) -> Part:
    """A seeded simple polygon with ``n`` edges and mean radius ``radius`` (mm).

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
    """
    if n < 3:
        raise PartError(f"random:N:SEED needs N >= 3 edges, got {n}")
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
    name = f"random:{n}:{seed}:{kind}"
    if kind == "star":
        pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
        return Part(pts, name=name)
    twist = rng.uniform(1.0, 2.0)
    for _ in range(12):
        rel = (radii - radii.min()) / max(np.ptp(radii), 1e-12)
        a = angles + twist * rel
        pts = np.column_stack([radii * np.cos(a), radii * np.sin(a)])
        try:
            return Part(pts, name=name)
        except PartError:
            twist *= 0.7  # a twisted chord crossed a neighbour: twist less
    return Part(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]), name=name)


def names() -> list[str]:
    """Built-in names, with the two families as patterns."""
    return [*FIXED, "gear:N", "random:N:SEED[:star|:twist]"]


def _int_field(text: str, what: str, spec: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise PartError(f"built-in {spec!r}: {what} must be an integer, got {text!r}") from None


def make(spec: str) -> Part:
    """Build a built-in part from its name; raise PartError for an unknown name."""
    key = spec.strip().lower()
    if key in FIXED:
        return Part(FIXED[key], name=key)
    head, *rest = key.split(":")
    if head == "gear" and len(rest) == 1:
        n = _int_field(rest[0], "N", spec)
        if not 3 <= n <= 100_000:
            raise PartError(f"built-in {spec!r}: gear teeth must be in 3..100000")
        return Part(gear(n), name=f"gear:{n}")
    if head == "random" and len(rest) in (2, 3):
        n = _int_field(rest[0], "N", spec)
        if not 3 <= n <= 1_000_000:
            raise PartError(f"built-in {spec!r}: N must be in 3..1000000")
        seed = _int_field(rest[1], "SEED", spec)
        return random_polygon(n, seed, rest[2] if len(rest) == 3 else None)
    raise PartError(f"unknown part {spec!r}: not a file, and not a built-in ({', '.join(names())})")
