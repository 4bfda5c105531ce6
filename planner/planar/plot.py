"""Pictures of strategies: part, candidates, chosen probes with their sigma strips.

Figures are built with matplotlib's object API (``Figure`` on a ``FigureCanvasAgg``),
never through pyplot: nothing is registered in pyplot's figure manager, so nothing
leaks however many figures a campaign draws, and no display is needed. A figure lives
as long as its caller holds it. When a caller passes ``ax``, the drawing goes there
and the caller's figure is returned as it is (never closed). matplotlib is imported
lazily, so the planner does not need it until it draws.

Examples
--------
>>> from planner.planar.part import Part
>>> from planner.planar.strategy import plan
>>> s = plan(Part.builtin("triangle"), 0.3, method="greedy")
>>> fig = plot_strategy(s)
>>> type(fig).__name__, len(fig.axes)
('Figure', 1)
>>> import matplotlib.pyplot as plt
>>> plt.get_fignums()  # nothing registered with pyplot
[]
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

__all__ = [
    "plot_strategy",
    "plot_candidates",
    "new_figure",
    "new_axes",
    "draw_part",
    "outline_taken",
    "draw_holes",
    "DPI",
]

#: Resolution of every figure drawn here (dots per inch).
DPI = 110


def new_figure(figsize: tuple[float, float] = (7.0, 6.0)):
    """An empty ``matplotlib.figure.Figure`` on its own Agg canvas (no pyplot).

    Examples
    --------
    >>> fig = new_figure((4.0, 3.0))
    >>> fig.get_size_inches().tolist(), type(fig.canvas).__name__
    ([4.0, 3.0], 'FigureCanvasAgg')
    """

    fig = Figure(figsize=figsize, dpi=DPI)
    FigureCanvasAgg(fig)  # attaches itself as fig.canvas: savefig works headless
    return fig


def new_axes(figsize: tuple[float, float] = (7.0, 6.0)):
    """A figure (see :func:`new_figure`) and one axes on it.

    Examples
    --------
    >>> fig, ax = new_axes()
    >>> ax.figure is fig
    True
    """
    fig = new_figure(figsize)
    return fig, fig.add_subplot()


def draw_part(ax, vertices: np.ndarray, **kw) -> None:
    """Fill the outline of a part on ``ax`` (keyword arguments style the patch).

    Examples
    --------
    >>> fig, ax = new_axes()
    >>> draw_part(ax, np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    >>> len(ax.patches)
    1
    """

    style = {"facecolor": "#d9dee6", "edgecolor": "#33404f", "linewidth": 1.2, "zorder": 1}
    style.update(kw)
    ax.add_patch(Polygon(vertices, closed=True, **style))


def draw_holes(ax, part) -> None:
    """Draw a part's holes (read from its drawing) as white, dashed loops on ``ax``.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> fig, ax = new_axes()
    >>> square = [[0, 0], [10, 0], [10, 10], [0, 10]]
    >>> draw_holes(ax, Part(square, holes=[[[4, 4], [6, 4], [6, 6]]]))
    >>> len(ax.patches)
    1
    """
    for hole in getattr(part, "holes", ()):
        draw_part(ax, hole, facecolor="white", linestyle="--", zorder=1.5)


def outline_taken(notes) -> str:
    """Which of a drawing's outlines the part is, from its reader's notes ('' if only one).

    Examples
    --------
    >>> outline_taken(["2 outlines tied for the largest area (600 mm^2): loop 1 at (0, 0), "
    ...                "loop 2 at (50, 0); loop 2 taken (loop=N picks another)"])
    'outline: loop 2 taken (2 outlines tied for the largest area)'
    >>> outline_taken(["read by hand"])
    ''
    """
    for note in notes:
        found = re.search(r"loop (\d+)( of \d+)? taken", str(note))
        if found:
            tied = re.match(r"(\d+ outlines tied for the largest area)", str(note))
            why = f" ({tied.group(1)})" if tied else ""
            return f"outline: {found.group(0)}{why}"
    return ""


def plot_strategy(strategy, path: str | Path | None = None, ax=None):
    """Draw ``strategy``: part, candidates, chosen probes and strips (see ``Strategy.plot``).

    Returns
    -------
    matplotlib.figure.Figure
        A new figure, or ``ax``'s figure when ``ax`` is given (drawn on, not closed).

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.planar.strategy import plan
    >>> s = plan(Part.builtin("triangle"), 0.3, method="greedy")
    >>> fig, ax = new_axes()
    >>> plot_strategy(s, ax=ax) is fig
    True
    """

    if ax is None:
        fig, ax = new_axes()
    else:
        fig = ax.figure
    part = strategy.part
    draw_part(ax, part.vertices)
    draw_holes(ax, part)
    h = strategy.strip_half_width
    cands = strategy.candidates
    if cands is not None and len(cands):
        ax.plot(*cands.contacts.T, ".", color="#8a94a3", ms=3, zorder=2, label="candidates")
    colors = ["#d1495b", "#00798c", "#edae49", "#30638e", "#66a182", "#8d5a97"]
    for i, p in enumerate(strategy.probes):
        color = colors[i % len(colors)]
        d = p.direction
        side = np.array([-d[1], d[0]]) * h
        strip = np.array([p.start + side, p.contact + side, p.contact - side, p.start - side])
        ax.add_patch(Polygon(strip, closed=True, facecolor=color, alpha=0.15, lw=0, zorder=2))
        delta = p.contact - p.start
        ax.annotate(
            "",
            xy=p.contact,
            xytext=p.start,
            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.6},
            zorder=3,
        )
        # The number beside the beam's start, on a white ground: legible at full size
        # over the strips and the outline.
        ax.text(
            *(p.start - 0.08 * delta), str(i), color=color, fontsize=10, fontweight="bold",
            ha="center", va="center", zorder=4,
            bbox={"boxstyle": "circle,pad=0.15", "fc": "white", "ec": color, "lw": 0.8},
        )  # fmt: skip
    ax.plot(*part.centroid, "+", color="#33404f", ms=8, zorder=3)
    ax.set_aspect("equal")
    ax.autoscale_view()
    lo = np.min([part.vertices.min(0)] + [p.start for p in strategy.probes], axis=0)
    hi = np.max([part.vertices.max(0)] + [p.start for p in strategy.probes], axis=0)
    pad = 0.06 * float((hi - lo).max())
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_xlabel(f"x ({part.units})")
    ax.set_ylabel(f"y ({part.units})")
    lb = "" if strategy.lower_bound is None else f", optimum >= {strategy.lower_bound}"
    taken = outline_taken(part.notes)
    # auto keeps the best of bg, greedy and exact and records the winner's name.
    ran_auto = any(str(n).startswith("auto: ") for n in strategy.notes)
    method = f"auto ({strategy.method})" if ran_auto else strategy.method
    ax.set_title(
        f"{part.name}: {strategy.count} of {strategy.n_candidates} probes ({method}{lb})\n"
        f"Gamma = {strategy.gamma:.4g} {part.units}  (all candidates: {strategy.gamma_all:.4g}); "
        f"sigma = {strategy.sigma:g} {part.units}, eps = {strategy.eps:g} {part.units}"
        + (f"\n{taken}" if taken else ""),
        fontsize=9,
    )
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig


def plot_candidates(candidates, path: str | Path | None = None, ax=None):
    """All candidate probes as arrows on the part (thesis figure 2).

    Returns
    -------
    matplotlib.figure.Figure
        A new figure, or ``ax``'s figure when ``ax`` is given.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> fig = plot_candidates(candidates(Part.builtin("triangle"), 0.3))
    >>> len(fig.axes)
    1
    """
    if ax is None:
        fig, ax = new_axes()
    else:
        fig = ax.figure
    part = candidates.part
    draw_part(ax, part.vertices)
    for s, c in zip(candidates.starts, candidates.contacts, strict=True):
        ax.annotate(
            "", xy=c, xytext=s, arrowprops={"arrowstyle": "-|>", "color": "#30638e", "lw": 1}
        )
    ax.set_aspect("equal")
    lo = np.minimum(part.vertices.min(0), candidates.starts.min(0))
    hi = np.maximum(part.vertices.max(0), candidates.starts.max(0))
    pad = 0.05 * float((hi - lo).max())
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_xlabel(f"x ({part.units})")
    ax.set_ylabel(f"y ({part.units})")
    ax.set_title(
        f"{part.name}: {len(candidates)} candidate probes near the edge ends "
        f"(sigma = {candidates.sigma:g} {part.units})",
        fontsize=9,
    )
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig
