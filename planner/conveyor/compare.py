"""Conveyor layouts against the usual alternatives: uniform light grids, a skew layout, random.

All layouts are read the same way (every valid reading of every beam, at the plan's
sigma, eps and scan step; a beam that is not valid where it sits counts as installed
but its readings are dropped), and scored by Gamma over the pose:

``uniform``
    The fewest evenly spaced beams across the part's lateral extent (beam k at
    ``lo + (k + 1/2) width / N``) whose Gamma reaches the plan's target, and their pitch.
``uniform-same-pitch``
    A light grid across the part at the plan's pitch: its grid's, or the lattice step
    its single beams were chosen from (they could sit at any lattice offset).
``skew``
    The usual three-sensor layout: two beams near the two ends of the part's lateral
    extent (at 15% and 85%) for the leading edge and one at the middle for the other;
    each moved to the nearest valid offset of the candidate lattice.
``random``
    The plan's number of beams at random valid candidate offsets: the median Gamma over
    ``draws`` draws, and the median number of random beams needed to reach the target.

Examples
--------
>>> from planner.planar.part import Part
>>> from planner.conveyor.plan import plan_conveyor
>>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, speed=200.0, scan_rate=1000.0)
>>> rows = {r["method"]: r for r in compare_conveyor(p, draws=5)}
>>> rows["uniform"]["beams"] > rows["planner"]["beams"]
True
"""

from __future__ import annotations

import math

import numpy as np

from planner.conveyor.beams import beam_readings, belt_axes, lateral_extent, scan_step
from planner.conveyor.plan import ConveyorPlan, layout_gamma

__all__ = [
    "offsets_gamma",
    "compare_conveyor",
    "comparison_markdown",
    "uniform_offsets",
    "MAX_UNIFORM_BEAMS",
]

#: The uniform-grid search stops here (a grid that needs more is reported unreachable).
MAX_UNIFORM_BEAMS = 400


def _step(plan: ConveyorPlan) -> float:
    t = plan.timing
    if not t.get("speed") or not t.get("scan_rate"):
        return 0.0
    v = t["speed"] * (1.0 + (t.get("speed_tolerance") or 0.0))
    return scan_step(v, t["scan_rate"], t.get("jitter") or 0.0)


def offsets_gamma(plan: ConveyorPlan, offsets, readings: str = "all") -> float:
    """Gamma over the pose of beams at ``offsets``, read as the plan reads its own.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("star"), 30.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> bool(abs(offsets_gamma(p, [b["offset"] for b in p.beams]) - p.gamma) < 1e-9)
    True
    """
    step = _step(plan)
    G = []
    for o in np.asarray(offsets, float).ravel():
        bm = beam_readings(plan.part, float(o), plan.direction_deg, plan.sigma, plan.norm, step)
        if bm.valid:
            take = 1 if readings == "entry" else len(bm.probes)
            G.extend(p.gradient for p in bm.probes[:take])
    if len(G) < 3:
        return math.inf
    return layout_gamma(np.array(G), plan.eps, plan.norm)


def uniform_offsets(plan: ConveyorPlan, n: int) -> np.ndarray:
    """``n`` evenly spaced offsets across the part's lateral extent (cell centres).

    Parameters
    ----------
    plan : ConveyorPlan
        Gives the part and the belt direction.
    n : int
        Number of beams.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``lo + (k + 1/2) (hi - lo) / n``, ``(lo, hi)`` the part's lateral extent.

    Examples
    --------
    At 30 degrees the rectangle spans lateral offsets -20 to 21.65 (its corners
    (40, 0) and (0, 25)):

    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> np.round(uniform_offsets(p, 4), 4).tolist()
    [-14.7937, -4.381, 6.0316, 16.4443]
    """
    lo, hi = lateral_extent(plan.part, belt_axes(plan.direction_deg)[1])
    return lo + (np.arange(n) + 0.5) * (hi - lo) / n


def _valid_lattice(plan: ConveyorPlan) -> np.ndarray:
    lo, hi = lateral_extent(plan.part, belt_axes(plan.direction_deg)[1])
    grid = np.linspace(lo, hi, 401)[1:-1]
    step = _step(plan)
    ok = [
        beam_readings(plan.part, float(o), plan.direction_deg, plan.sigma, plan.norm, step).valid
        for o in grid
    ]
    return grid[np.array(ok, bool)]


def compare_conveyor(
    plan: ConveyorPlan, draws: int = 51, seed: int = 0, readings: str = "all"
) -> list[dict]:
    """Rows ``{"method", "beams", "cost", "gamma", "reaches", "pitch"}`` for each layout.

    ``cost`` is beams times the plan's cheapest beam cost (grids: per beam); ``reaches``
    says whether Gamma meets the plan's target.

    Parameters
    ----------
    plan : ConveyorPlan
    draws : int
        Random layouts drawn (the ``random`` row reports medians).
    seed : int
        Seed of the random layouts.
    readings : {"all", "entry"}
        How every layout is read (as the plan was).

    Returns
    -------
    list of dict
        Rows ``planner``, ``uniform``, ``uniform-same-pitch``, ``skew`` and ``random``
        (module docstring); the last also has ``beams_to_target``.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> rows = compare_conveyor(p, draws=1)
    >>> [(r["method"], r["beams"], r["reaches"]) for r in rows]  # doctest: +NORMALIZE_WHITESPACE
    [('planner', 2, True), ('uniform', 5, True), ('uniform-same-pitch', 42, True),
     ('skew', 3, False), ('random', 2, False)]
    >>> round(rows[1]["gamma"], 4), round(rows[1]["pitch"], 4)
    (0.2153, 8.3301)
    """
    target = plan.target_gamma * (1.0 + 1e-9)
    unit = plan.cost / max(plan.count, 1)
    rows = [_row("planner", plan.count, plan.cost, plan.gamma, target, None)]
    found = None
    for n in range(1, MAX_UNIFORM_BEAMS + 1):
        g = offsets_gamma(plan, uniform_offsets(plan, n), readings)
        if g <= target:
            found = (n, g)
            break
    lo, hi = lateral_extent(plan.part, belt_axes(plan.direction_deg)[1])
    if found:
        n, g = found
        rows.append(_row("uniform", n, n * unit, g, target, (hi - lo) / n))
    else:
        rows.append(_row("uniform", MAX_UNIFORM_BEAMS, math.inf, math.inf, target, None))
    pitch = plan.arrays[0]["pitch"] if plan.arrays else plan.resolution
    n = max(1, int(math.floor((hi - lo) / pitch)) + 1)
    start = 0.5 * (lo + hi) - 0.5 * (n - 1) * pitch
    same = start + pitch * np.arange(n)
    rows.append(_row("uniform-same-pitch", n, n * unit, offsets_gamma(plan, same, readings),
                     target, pitch))  # fmt: skip
    valid = _valid_lattice(plan)
    skew = [valid[np.argmin(np.abs(valid - (lo + f * (hi - lo))))] for f in (0.15, 0.5, 0.85)]
    rows.append(_row("skew", 3, 3 * unit, offsets_gamma(plan, skew, readings), target, None))
    rng = np.random.default_rng(seed)
    gammas, needed = [], []
    k = max(plan.count, 1)
    for _ in range(draws):
        perm = rng.permutation(valid)
        gammas.append(offsets_gamma(plan, perm[:k], readings))
        reached = next(
            (m for m in range(1, min(len(perm), 60) + 1)
             if offsets_gamma(plan, perm[:m], readings) <= target),
            math.inf,
        )  # fmt: skip
        needed.append(reached)
    rows.append(_row("random", k, k * unit, float(np.median(gammas)), target, None))
    rows[-1]["beams_to_target"] = float(np.median(needed))
    return rows


def comparison_markdown(rows: list[dict], units: str = "") -> str:
    """The rows of :func:`compare_conveyor` as a markdown table (lengths in ``units``).

    Examples
    --------
    >>> row = {"method": "planner", "beams": 2, "cost": 2.0, "gamma": 0.21, "reaches": True,
    ...        "pitch": None}
    >>> print(comparison_markdown([row], "mm"))
    | layout | beams | cost | Gamma (mm) | reaches target | pitch (mm) |
    |---|---|---|---|---|---|
    | planner | 2 | 2 | 0.21 | yes | - |
    """
    u = units or "part units"
    lines = [
        f"| layout | beams | cost | Gamma ({u}) | reaches target | pitch ({u}) |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        pitch = "-" if r.get("pitch") is None else f"{r['pitch']:.4g}"
        lines.append(
            f"| {r['method']} | {r['beams']} | {r['cost']:.4g} | {r['gamma']:.4g} | "
            f"{'yes' if r['reaches'] else 'no'} | {pitch} |"
        )
    return "\n".join(lines)


def _row(method, beams, cost, gamma, target, pitch) -> dict:
    return {
        "method": method,
        "beams": int(beams),
        "cost": float(cost),
        "gamma": float(gamma),
        "reaches": bool(gamma <= target),
        "pitch": pitch,
    }
