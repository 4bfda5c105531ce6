"""Pictures of strategies: part, candidates, chosen probes with their sigma strips.

matplotlib is imported lazily with the Agg backend, so plotting works headless.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_strategy", "new_axes", "draw_part"]


def new_axes(figsize=(7.0, 6.0)):
    """A figure and axes on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=figsize, dpi=110)
    return fig, ax


def draw_part(ax, vertices: np.ndarray, **kw) -> None:
    """Fill the outline of a part."""
    from matplotlib.patches import Polygon

    style = {"facecolor": "#d9dee6", "edgecolor": "#33404f", "linewidth": 1.2, "zorder": 1}
    style.update(kw)
    ax.add_patch(Polygon(vertices, closed=True, **style))


def plot_strategy(strategy, path: str | Path | None = None, ax=None):
    """Draw ``strategy`` (see :meth:`planner.Strategy.plot`)."""
    from matplotlib.patches import Polygon

    if ax is None:
        fig, ax = new_axes()
    else:
        fig = ax.figure
    part = strategy.part
    draw_part(ax, part.vertices)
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
        ax.text(
            *(p.start - 0.08 * delta), str(i), color=color, fontsize=8, ha="center", va="center"
        )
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
    ax.set_title(
        f"{part.name}: {strategy.count} of {strategy.n_candidates} probes ({strategy.method}{lb})\n"
        f"Gamma = {strategy.gamma:.4g} {part.units}  (all candidates: {strategy.gamma_all:.4g}); "
        f"sigma = {strategy.sigma:g}, eps = {strategy.eps:g}",
        fontsize=9,
    )
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig
