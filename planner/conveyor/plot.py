"""A picture of a conveyor layout (thesis Figure 3): part, belt, beams and their readings.

Drawn in the part's nominal frame with :mod:`planner.planar.plot`'s object-API figures
(no pyplot, no display): the belt direction as an arrow, each beam as its trace across
the part (the line it sweeps relative to the part), entries and exits as dots, light
grids shaded, and ignored grid beams dashed.

Examples
--------
>>> from planner.planar.part import Part
>>> from planner.conveyor.plan import plan_conveyor
>>> p = plan_conveyor(Part.builtin("star"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
>>> fig = plot_conveyor(p)
>>> len(fig.axes), len(fig.axes[0].lines) >= p.count
(1, True)
>>> import matplotlib.pyplot as plt
>>> plt.get_fignums()
[]
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planner.conveyor.beams import belt_axes
from planner.planar.plot import draw_holes, draw_part, new_axes

if TYPE_CHECKING:  # the plan's module draws with this one: no runtime import back
    from planner.conveyor.plan import ConveyorPlan

__all__ = ["plot_conveyor"]


def plot_conveyor(plan: ConveyorPlan, path: str | Path | None = None, ax=None):
    """Draw the layout; save it to ``path`` when given. Returns the figure.

    Parameters
    ----------
    plan : ConveyorPlan
    path : str or Path, optional
        Where to save (any format matplotlib writes).
    ax : matplotlib Axes, optional
        Draw there instead of on a new figure (the caller's figure is returned).

    Returns
    -------
    matplotlib.figure.Figure
        Not registered with pyplot: nothing to close, nothing shown.

    Examples
    --------
    >>> import tempfile
    >>> from planner.planar.part import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> out = Path(tempfile.mkdtemp()) / "belt.png"
    >>> fig = plot_conveyor(p, out)
    >>> out.read_bytes()[1:4], fig.axes[0].get_title()  # a PNG, and what it shows
    (b'PNG', 'rectangle: 2 beams, Gamma 0.2 mm (sigma 0.3 mm, eps 0.1 mm, belt 30 deg)')
    >>> fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()
    ('x (mm)', 'y (mm)')
    >>> len(fig.axes[0].lines)  # two beam traces, the entries and the exits
    4
    """
    if ax is None:
        fig, ax = new_axes()
    else:
        fig = ax.figure
    part = plan.part
    b, a = belt_axes(plan.direction_deg)
    draw_part(ax, part.vertices, facecolor="0.85", edgecolor="0.2")
    draw_holes(ax, part)
    along = part.vertices @ b
    lo, hi = along.min() - 0.15 * part.radius, along.max() + 0.15 * part.radius
    for beam in plan.beams:
        base = beam["offset"] * a
        ends = np.array([base + hi * b, base + lo * b])
        ax.plot(ends[:, 0], ends[:, 1], color="tab:blue", lw=1.2)
    for arr in plan.arrays:
        for o in arr.get("ignored", []):
            ends = np.array([o * a + hi * b, o * a + lo * b])
            ax.plot(ends[:, 0], ends[:, 1], color="tab:blue", lw=0.8, ls="--", alpha=0.5)
        offs = [plan.beams[i]["offset"] for i in arr["beams"]] + list(arr.get("ignored", []))
        o0, o1 = min(offs), max(offs)
        quad = np.array([o0 * a + hi * b, o1 * a + hi * b, o1 * a + lo * b, o0 * a + lo * b])
        ax.fill(quad[:, 0], quad[:, 1], color="tab:blue", alpha=0.08)
    for kind, color in (("entry", "tab:green"), ("exit", "tab:red")):
        pts = np.array(
            [p.contact for p, k in zip(plan.probes, plan.kinds, strict=True) if k == kind]
        )
        if len(pts):
            ax.plot(pts[:, 0], pts[:, 1], "o", color=color, ms=5, label=kind)
    c = part.centroid
    arrow = 0.6 * part.radius * b
    start = c + 1.15 * part.radius * a - 0.3 * part.radius * b
    ax.annotate("", xy=start + arrow, xytext=start,
                arrowprops={"arrowstyle": "->", "color": "0.3"})  # fmt: skip
    ax.text(*(start + 1.05 * arrow), "belt", color="0.3", fontsize=8)
    ax.update_datalim(np.array([start, start + 1.3 * arrow]))  # annotations do not autoscale
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    u = part.units
    ax.set_xlabel(f"x ({u})")
    ax.set_ylabel(f"y ({u})")
    ax.set_title(
        f"{part.name}: {plan.count} beams, Gamma {plan.gamma:.3g} {u} "
        f"(sigma {plan.sigma:.3g} {u}, eps {plan.eps:.3g} {u}, belt {plan.direction_deg:g} deg)",
        fontsize=9,
    )
    if path is not None:
        fig.savefig(path)
    return fig
