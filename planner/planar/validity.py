"""Whether stored probes are still valid: the candidates' rules, applied to a plan read back.

A plan file carries its own ``sigma``; the probes in it were valid for the sigma they
were planned at. Read back, each probe is put to the rules of :mod:`planner.planar.probes`
(line probes) and :mod:`planner.planar.arc_probes` (radial arc probes) again, at the file's
sigma and norm and with its stored start, so that a file whose sigma was raised by hand
is refused instead of certified (found by review: the l-bracket's plan with its sigma
edited from 0.5 to 5 read "certified 0.0839 mm", and 300 trials in pybullet then gave
152 violations, 104 times that bound).

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025)
>>> invalid_probes(s.part, s.probes, 0.5, s.norm)
[]
>>> invalid_probes(s.part, s.probes, 5.0, s.norm)[0]
(0, 'its contact is less than 7.07 mm from an end of its edge, as far as the sigma-ball ...')
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planner.core.displacement import motion_bound, parse_norm
from planner.planar.arc_probes import _valid as _arc_valid
from planner.planar.arc_probes import arc_margin
from planner.planar.part import Part
from planner.planar.probes import Probe, _validity

__all__ = ["invalid_probes"]


def invalid_probes(
    part: Part, probes: Sequence[Probe], sigma: float, norm: str = "2"
) -> list[tuple[int, str]]:
    """The probes not valid over the sigma-ball, each with the rule it breaks.

    Parameters
    ----------
    part : Part
    probes : sequence of Probe
        With their contacts re-derived from the part (as a plan file's are on reading).
    sigma : float
        The ball's radius, part units.
    norm : {"1", "2", "inf"}

    Returns
    -------
    list of (int, str)
        Index and reason of every invalid probe, in order; empty when all are valid.

    Examples
    --------
    The rectangle's probes sit just past the sigma-ball's motion from their edges'
    ends, so a tenfold sigma breaks them all:

    >>> from planner import Part, plan
    >>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)
    >>> invalid_probes(s.part, s.probes, 0.5), len(invalid_probes(s.part, s.probes, 5.0))
    ([], 4)
    """
    norm = parse_norm(norm)
    R = part.radius
    # The same ball as the candidates' (planner.planar.probes.candidates), margins included.
    h = motion_bound(sigma, norm) * (1.0 + 1e-9) + 1e-12 * R
    theta_max = sigma / R
    if not theta_max < math.pi / 2:
        why = "sigma allows rotations of a quarter turn or more"
        return [(i, why) for i in range(len(probes))]
    sin_th = math.sin(theta_max)
    return [
        (i, why)
        for i, p in enumerate(probes)
        if (why := _reason(part, p, h, theta_max, sin_th)) is not None
    ]


def _reason(part: Part, p: Probe, h: float, theta_max: float, sin_th: float) -> str | None:
    feature = part.boundary[p.feature] if p.feature >= 0 else None
    if feature is not None and feature.kind == "arc":
        return _arc_reason(part, p, feature, h, theta_max, sin_th)
    e = p.edge
    c = -float(part.normals[e] @ p.direction)
    if not c > sin_th:
        return "its edge can turn away from the beam over the sigma-ball"
    u = float((p.contact - part.vertices[e]) @ part.tangents[e])
    slide = h / c * (1.0 - 1e-9)  # the candidates sit at h (1 + 1e-6) / c
    if not (u >= slide and part.edge_lengths[e] - u >= slide):
        return (
            f"its contact is less than {h / c:.3g} {part.units} from an end of its edge, "
            "as far as the sigma-ball can slide it: the beam can slip off the edge"
        )
    ok = _validity(
        part, p.contact[None], p.direction[None], np.array([e]), h, sin_th, p.start[None]
    )
    if not ok[0]:
        return "its start or approach comes within the sigma-ball motion of the part"
    return None


def _arc_reason(part: Part, p: Probe, arc, h: float, theta_max: float, sin_th: float):
    m = arc_margin(arc.radius, h, theta_max)
    if not math.isfinite(m):
        return f"its arc (radius {arc.radius:.3g} {part.units}) curves too much for the ball"
    out = (p.contact - np.asarray(arc.center, float)) / arc.radius
    if not np.linalg.norm(p.direction + out) <= 1e-6:
        return "it does not travel toward its arc's center"
    phi = math.atan2(out[1], out[0])
    if not bool(arc.contains_angle(phi, m * (1.0 - 1e-9))):
        return "its contact lies within the sigma-ball's slide of its arc's end"
    feats, radii = np.array([p.feature]), np.array([arc.radius])
    ok = _arc_valid(
        part, p.contact[None], p.direction[None], feats, radii, h, sin_th, p.start[None]
    )
    if not ok[0]:
        return "its start or approach comes within the sigma-ball motion of the part"
    return None
