"""Candidate probes on circular-arc features, and the exact first hit of a ray on an arc.

A probe on a convex arc travels radially toward the center; its weighted gradient is
the line formula with the normal at the contact. Candidates sit near both ends of each
arc (stepped inward when blocked), valid over the sigma-ball by rules 1-4.

Validity (rules 1-4) and placement: docs/theory/arcs.md#theory-arc-probes

Examples
--------
>>> import numpy as np
>>> from planner.planar.part import Part
>>> t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
>>> disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.02)
>>> c = arc_candidates(disc, h=0.5, theta_max=0.05, allowed=None)
>>> len(c["features"]) > 0, bool(np.allclose(np.hypot(*c["contacts"].T), 10))
(True, True)
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from planner.planar.arc_model import EXTEND
from planner.planar.part import Part

__all__ = ["arc_candidates", "arc_margin", "ray_arc_hit", "ARC_POSITIONS"]

#: Contact positions tried per arc end, stepping inward when the approach is blocked.
ARC_POSITIONS = 6
#: Contacts placed evenly around a whole circle.
_AROUND = 8


def arc_margin(radius: float, h: float, theta_max: float) -> float:
    """Angle the contact can slide over the sigma-ball (rule 1); ``inf`` if rule 1 fails.

    Examples
    --------
    >>> round(arc_margin(10.0, 5.0, 0.01), 6), arc_margin(10.0, 10.0, 0.0)
    (0.533599, inf)
    """
    if not h < radius:
        return math.inf
    m = math.asin(h / radius) + theta_max
    # Rule 1 (docs/theory/arcs.md#theory-arc-probes): the reading model is exact there.
    return m if m < math.pi / 2 and math.sin(m) <= EXTEND else math.inf


def ray_arc_hit(start, direction, center, radius: float):
    """Distance along a ray to its first hit on a circle from outside (nan if it misses).

    Examples
    --------
    >>> float(ray_arc_hit([0.0, -5.0], [0.0, 1.0], [0.0, 0.0], 2.0))
    3.0
    """
    s = np.asarray(start, float)
    ell = np.asarray(direction, float)
    w = np.asarray(center, float) - s
    along = (w * ell).sum(-1)
    perp2 = (w * w).sum(-1) - along * along
    disc = radius * radius - perp2
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0, along - np.sqrt(np.maximum(disc, 0.0)), np.nan)


def _approach(contacts, dirs, radii, h: float, slack: float):
    # The deepest hit beyond the contact (rule 4): h + r - sqrt(r^2 - h^2).
    reach = h + radii - np.sqrt(np.maximum(radii * radii - h * h, 0.0))
    t0 = 2.0 * (reach + h + slack)
    starts = contacts - t0[:, None] * dirs
    # The corridor's end a relative 1e-6 beyond: a margin against rounding.
    ends = contacts + (reach * (1.0 + 1e-6))[:, None] * dirs
    return starts, ends


def _valid(
    part: Part, contacts, dirs, feats, radii, h: float, sin_th: float, starts=None
) -> np.ndarray:
    """Rules 3 and 4 of docs/theory/arcs.md#theory-arc-probes (``starts``: candidates' own)."""
    slack = part.boundary_slack
    # Rules 3-4: h, plus how far the polygon can lie from the arcs.
    clear = h + slack
    standard, ends = _approach(contacts, dirs, radii, h, slack)
    starts = standard if starts is None else starts
    # Rule 3: the start is outside the part and clear of every edge.
    ok = ~shapely.contains_xy(part.polygon, starts[:, 0], starts[:, 1])
    tree = part.edge_tree
    pi, _ = tree.query(shapely.points(starts), predicate="dwithin", distance=clear)
    ok[pi] = False
    corridors = shapely.linestrings(np.stack([starts, ends], axis=1))
    ci, cj = tree.query(corridors, predicate="dwithin", distance=clear)
    other = part.edge_feature[cj] != feats[ci]
    # Rule 4: edges that could face the beam once turned by theta_max (1e-12: rounding).
    facing = np.einsum("ij,ij->i", part.normals[cj], dirs[ci]) < sin_th + 1e-12
    ok[ci[other & facing]] = False
    return ok


def arc_candidates(
    part: Part,
    h: float,
    theta_max: float,
    allowed: np.ndarray | None,
    interior: int = 0,
) -> dict[str, np.ndarray]:
    """Valid radial probes on the part's convex arcs, near both ends of each arc.

    Parameters
    ----------
    part : Part
    h : float
        Largest motion of a part point over the sigma-ball.
    theta_max : float
        Largest rotation over the sigma-ball (radians).
    allowed : (d, 2) array or None
        Allowed travel directions; None: any radial direction.
    interior : int
        Extra evenly spaced contacts per arc between the two end ones.

    Returns
    -------
    dict of arrays
        ``starts, directions, contacts, normals`` (k, 2), ``features, edges`` (k,) and
        ``interior`` (k,) bool; ``arcs_long_enough`` (0-d) counts arcs wide enough.

    Examples
    --------
    A half disc of radius 10 at sigma 0.5 (2-norm): one radial probe near each end of
    its arc, stepped in from the corners by the margin the contact can slide:

    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> h, theta_max = 0.5 * math.sqrt(2), 0.5 / half_disc.radius
    >>> c = arc_candidates(half_disc, h, theta_max, allowed=None)
    >>> int(c["arcs_long_enough"]), c["features"].tolist(), np.round(c["contacts"], 3).tolist()
    (1, [0, 0], [[9.932, 1.165], [-9.932, 1.165]])
    >>> bool(np.allclose(c["directions"], -c["normals"]))  # radial, toward the center
    True
    >>> c = arc_candidates(half_disc, h, theta_max, allowed=None, interior=1)
    >>> c["interior"].tolist()
    [False, False, True]
    """
    sin_th = math.sin(theta_max)
    rows: list[tuple[int, float, int]] = []  # (feature, contact angle, 0/1 end or 2 interior)
    wide = 0
    for k, f in enumerate(part.boundary):
        if f.kind != "arc" or not f.convex:
            continue
        # m widened: contacts placed exactly m from an end keep rule 2 despite rounding.
        m = arc_margin(f.radius, h, theta_max) * (1.0 + 1e-6) + 1e-12
        # Rule 2 at both ends needs the arc to span more than 2 m.
        if not f.span > 2.0 * m:
            continue
        wide += 1
        if allowed is None and f.span >= 2 * math.pi - 1e-9:
            # A whole circle has no ends: contacts evenly around it.
            rows += [(k, f.start_angle + j * 2 * math.pi / _AROUND, 2) for j in range(_AROUND)]
        elif allowed is None:
            lo, hi = f.start_angle + m, f.end_angle - m
            # From each end inward: the first clear position is kept (as for lines).
            half = (hi - lo) / 2.0
            rows += [(k, lo + j / ARC_POSITIONS * half, 0) for j in range(ARC_POSITIONS)]
            rows += [(k, hi - j / ARC_POSITIONS * half, 1) for j in range(ARC_POSITIONS)]
            rows += [(k, lo + (j + 1) / (interior + 1) * (hi - lo), 2) for j in range(interior)]
        else:
            for ell in allowed:
                phi = math.atan2(-ell[1], -ell[0])
                if f.contains_angle(phi, m):
                    rows.append((k, float(phi), 2))
    empty = {key: np.zeros((0, 2)) for key in ("starts", "directions", "contacts", "normals")} | {
        "features": np.zeros(0, int),
        "edges": np.zeros(0, int),
        "interior": np.zeros(0, bool),
        "arcs_long_enough": np.array(wide),
    }
    if not rows:
        return empty
    feats = np.array([r[0] for r in rows], int)
    phi = np.array([r[1] for r in rows])
    where = np.array([r[2] for r in rows], int)
    inner = (where == 2) & (allowed is None)
    centers = np.array([part.boundary[k].center for k in feats], float)
    radii = np.array([part.boundary[k].radius for k in feats], float)
    normals = np.column_stack([np.cos(phi), np.sin(phi)])
    contacts = centers + radii[:, None] * normals
    dirs = -normals
    ok = _valid(part, contacts, dirs, feats, radii, h, sin_th)
    # Per arc end keep the first valid position (the one nearest the end), as for lines.
    keep = ok & (where == 2)
    seen: set[tuple[int, int]] = set()
    for i in np.flatnonzero(ok & (where < 2)):
        end = (int(feats[i]), int(where[i]))
        if end not in seen:
            seen.add(end)
            keep[i] = True
    idx = np.flatnonzero(keep)
    if not idx.size:
        return empty
    contacts, dirs, normals, feats, inner = (
        contacts[idx],
        dirs[idx],
        normals[idx],
        feats[idx],
        inner[idx],
    )
    starts = _approach(contacts, dirs, radii[idx], h, part.boundary_slack)[0]
    return {
        "starts": starts,
        "directions": dirs,
        "contacts": contacts,
        "normals": normals,
        "features": feats,
        "edges": _edge_at(part, feats, contacts),
        "interior": inner,
        "arcs_long_enough": np.array(wide),
    }


def _edge_at(part: Part, feats: np.ndarray, contacts: np.ndarray) -> np.ndarray:
    """The polygon edge of each arc nearest its contact (the chord it replaces)."""
    mid = (part.vertices + np.roll(part.vertices, -1, axis=0)) / 2.0
    out = np.empty(len(feats), int)
    for i, (k, p) in enumerate(zip(feats, contacts, strict=True)):
        own = np.flatnonzero(part.edge_feature == k)
        out[i] = own[np.argmin(np.hypot(*(mid[own] - p).T))]
    return out
