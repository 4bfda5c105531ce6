"""Thesis figures 4 and 6: how probe placement shapes the regions a strategy allows.

Examples
--------
>>> from planner.planar.part import Part
>>> fig = plot_edge_regions(Part.builtin("rectangle"), 0, sigma=0.3, eps=0.025)
>>> type(fig).__name__
'Figure'
"""

from __future__ import annotations

import numpy as np
import shapely
from matplotlib.patches import Polygon

from planner.core.displacement import motion_bound
from planner.planar.plot import draw_part, new_figure

__all__ = ["plot_edge_regions", "plot_translation_regions"]


def _slab_region(coeffs: np.ndarray, bound: float, box: float) -> np.ndarray:
    """Polygon {z in R^2 : |c_k . z| <= bound for all k}, clipped to a square of side 2 box."""

    region = shapely.box(-box, -box, box, box)
    for c in coeffs:
        n = float(np.hypot(*c))
        if n == 0:
            continue
        u = c / n
        far = 4 * box
        t = np.array([-u[1], u[0]]) * far
        slab = shapely.Polygon(
            [u * bound / n + t, u * bound / n - t, -u * bound / n - t, -u * bound / n + t]
        )
        region = region.intersection(slab)
    return np.asarray(region.exterior.coords)


def plot_edge_regions(part, edge: int, sigma: float, eps: float, path=None, norm: str = "2"):
    """Thesis figure 4: two probes on one edge, moved from its ends to its centre.

    For probes on the same edge only the translation along its normal, ``a``, and the
    weighted rotation ``b = R theta`` are seen: each probe bounds ``|a + c_k b| <= 2 eps``
    with ``c_k = (p_k_perp . n) / R``. Probes at the ends give the smallest region;
    moved inward it grows, and coincident at the centre it is an unbounded strip.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> fig = plot_edge_regions(Part.builtin("rectangle"), 0, 0.3, 0.025)
    >>> len(fig.axes)
    3
    """

    a, b = part.edges[edge]
    t = part.tangents[edge]
    n = part.normals[edge]
    L = part.edge_lengths[edge]
    u_end = motion_bound(sigma, norm) * (1 + 1e-6)
    fig = new_figure((11.0, 3.8))
    axes = fig.subplots(1, 3)
    titles = ["(a) probes at the ends", "(b) probes moved inward", "(c) probes at the centre"]
    fractions = [0.0, 0.6, 1.0]
    box = 4 * eps * part.radius / max(L / 2 - u_end, 1e-9) + 4 * eps
    for ax, title, f in zip(axes, titles, fractions, strict=True):
        u1 = u_end + f * (L / 2 - u_end)
        points = [a + u1 * t, b - u1 * t]
        coeffs = []
        for p in points:
            rel = p - part.centroid
            coeffs.append([1.0, (-rel[1] * n[0] + rel[0] * n[1]) / part.radius])
        poly = _slab_region(np.array(coeffs), 2 * eps, box)

        ax.add_patch(Polygon(poly, closed=True, facecolor="#9fc5e8", edgecolor="#30638e"))
        ax.set_xlim(-box, box)
        ax.set_ylim(-box, box)
        ax.set_aspect("equal")
        ax.axhline(0, color="#999", lw=0.5)
        ax.axvline(0, color="#999", lw=0.5)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("translation along the normal")
    axes[0].set_ylabel("R theta")
    fig.suptitle(f"{part.name}, edge {edge}: displacements the two probes cannot see", fontsize=10)
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig


def plot_translation_regions(part, probes, drop: int, eps: float, path=None):
    """Thesis figure 6: S without rotation, with all probes and with one removed.

    With theta = 0 each probe bounds ``|n_k . t| / |n_k . l_k| <= 2 eps``: a slab in the
    (x, y) plane; S is their intersection. Removing a probe removes a slab.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> part = Part.builtin("triangle")
    >>> cands = candidates(part, 0.3)
    >>> fig = plot_translation_regions(part, cands.probes([0, 1, 2]), 1, 0.025)
    >>> len(fig.axes)
    2
    """

    coeffs = np.array([p.normal / abs(float(p.normal @ p.direction)) for p in probes])
    box = 6 * eps
    fig = new_figure((10.0, 4.2))
    ax_part, ax_s = fig.subplots(1, 2)
    draw_part(ax_part, part.vertices)
    for i, p in enumerate(probes):
        color = "#d1495b" if i == drop else "#30638e"
        ax_part.annotate(
            "",
            xy=p.contact,
            xytext=p.start,
            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.6},
        )
        ax_part.text(*p.start, f"p{i + 1}", color=color, fontsize=9)
    ax_part.set_aspect("equal")
    ax_part.autoscale_view()
    ax_part.set_title("probes (red: removed)", fontsize=9)
    full = _slab_region(coeffs, 2 * eps, box)
    fewer = _slab_region(np.delete(coeffs, drop, axis=0), 2 * eps, box)
    ax_s.add_patch(
        Polygon(
            fewer,
            closed=True,
            facecolor="#f4cccc",
            edgecolor="#d1495b",
            label=f"without p{drop + 1}",
        )
    )
    ax_s.add_patch(
        Polygon(full, closed=True, facecolor="#9fc5e8", edgecolor="#30638e", label="all probes")
    )
    ax_s.set_xlim(-box, box)
    ax_s.set_ylim(-box, box)
    ax_s.set_aspect("equal")
    ax_s.set_xlabel("x")
    ax_s.set_ylabel("y")
    ax_s.legend(fontsize=8)
    ax_s.set_title("S in displacement space, theta = 0", fontsize=9)
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig
