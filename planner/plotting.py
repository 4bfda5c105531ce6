"""Pictures of strategies: part, candidates, chosen probes with their sigma strips.

Figures are built with matplotlib's object API (``Figure`` on a ``FigureCanvasAgg``),
never through pyplot: nothing is registered in pyplot's figure manager, so nothing
leaks however many figures a campaign draws, and no display is needed. A figure lives
as long as its caller holds it. When a caller passes ``ax``, the drawing goes there
and the caller's figure is returned as it is (never closed). matplotlib is imported
lazily, so the planner does not need it until it draws.

Examples
--------
>>> from planner.part import Part
>>> from planner.strategy import plan
>>> s = plan(Part.builtin("triangle"), 0.3, method="greedy")
>>> fig = plot_strategy(s)
>>> type(fig).__name__, len(fig.axes)
('Figure', 1)
>>> import matplotlib.pyplot as plt
>>> plt.get_fignums()  # nothing registered with pyplot
[]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = [
    "plot_strategy",
    "plot_candidates",
    "plot_edge_regions",
    "plot_translation_regions",
    "plot_polytope",
    "plot_errors_in_polytope",
    "new_figure",
    "new_axes",
    "draw_part",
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
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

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
    from matplotlib.patches import Polygon

    style = {"facecolor": "#d9dee6", "edgecolor": "#33404f", "linewidth": 1.2, "zorder": 1}
    style.update(kw)
    ax.add_patch(Polygon(vertices, closed=True, **style))


def plot_strategy(strategy, path: str | Path | None = None, ax=None):
    """Draw ``strategy``: part, candidates, chosen probes and strips (see ``Strategy.plot``).

    Returns
    -------
    matplotlib.figure.Figure
        A new figure, or ``ax``'s figure when ``ax`` is given (drawn on, not closed).

    Examples
    --------
    >>> from planner.part import Part
    >>> from planner.strategy import plan
    >>> s = plan(Part.builtin("triangle"), 0.3, method="greedy")
    >>> fig, ax = new_axes()
    >>> plot_strategy(s, ax=ax) is fig
    True
    """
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


def plot_candidates(candidates, path: str | Path | None = None, ax=None):
    """All candidate probes as arrows on the part (thesis figure 2).

    Returns
    -------
    matplotlib.figure.Figure
        A new figure, or ``ax``'s figure when ``ax`` is given.

    Examples
    --------
    >>> from planner.part import Part
    >>> from planner.probes import candidates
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
    ax.set_title(
        f"{part.name}: {len(candidates)} candidate probes near the edge ends "
        f"(sigma = {candidates.sigma:g})",
        fontsize=9,
    )
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig


def _slab_region(coeffs: np.ndarray, bound: float, box: float) -> np.ndarray:
    """Polygon {z in R^2 : |c_k . z| <= bound for all k}, clipped to a square of side 2 box."""
    import shapely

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
    >>> from planner.part import Part
    >>> fig = plot_edge_regions(Part.builtin("rectangle"), 0, 0.3, 0.025)
    >>> len(fig.axes)
    3
    """
    from planner.displacement import motion_bound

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
        from matplotlib.patches import Polygon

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
    >>> from planner.part import Part
    >>> from planner.probes import candidates
    >>> part = Part.builtin("triangle")
    >>> cands = candidates(part, 0.3)
    >>> fig = plot_translation_regions(part, cands.probes([0, 1, 2]), 1, 0.025)
    >>> len(fig.axes)
    2
    """
    from matplotlib.patches import Polygon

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


def plot_polytope(strategy, path=None):
    """S in weighted displacement space and its dual conv(+-g) with the inscribed sphere.

    Examples
    --------
    >>> from planner.part import Part
    >>> from planner.strategy import plan
    >>> fig = plot_polytope(plan(Part.builtin("triangle"), 0.3, method="greedy"))
    >>> [ax.name for ax in fig.axes]
    ['3d', '3d']
    """
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3d projection)
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from scipy.spatial import ConvexHull

    from planner.displacement import vertices

    G = strategy.gradients
    V = vertices(G, strategy.eps)
    fig = new_figure((11.0, 5.0))
    ax1 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    if V is not None:
        hull = ConvexHull(V)
        ax1.add_collection3d(
            Poly3DCollection(
                V[hull.simplices], alpha=0.35, facecolor="#9fc5e8", edgecolor="#30638e", lw=0.3
            )
        )
        w = strategy.witness().weighted
        ax1.scatter(*w, color="#d1495b", s=30, label=f"Gamma = {strategy.gamma:.4g}")
        lim = float(np.abs(V).max()) * 1.1
        for setter in (ax1.set_xlim, ax1.set_ylim, ax1.set_zlim):
            setter(-lim, lim)
        ax1.legend(fontsize=8)
    ax1.set_title("S = {w : |G w| <= 2 eps}", fontsize=9)
    ax1.set_xlabel("x")
    ax1.set_ylabel("y")
    ax1.set_zlabel("R theta")
    P = np.vstack([G, -G])
    hull = ConvexHull(P)
    ax2.add_collection3d(
        Poly3DCollection(
            P[hull.simplices], alpha=0.25, facecolor="#f4cccc", edgecolor="#d1495b", lw=0.3
        )
    )
    r = 2 * strategy.eps / strategy.gamma if np.isfinite(strategy.gamma) else 0.0
    uu, vv = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
    ax2.plot_wireframe(
        r * np.cos(uu) * np.sin(vv),
        r * np.sin(uu) * np.sin(vv),
        r * np.cos(vv),
        color="#30638e",
        lw=0.4,
    )
    lim = float(np.abs(P).max()) * 1.1
    for setter in (ax2.set_xlim, ax2.set_ylim, ax2.set_zlim):
        setter(-lim, lim)
    ax2.set_title(f"dual: conv(+-g), inradius r = 2 eps / Gamma = {r:.4g}", fontsize=9)
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig


#: Coordinate names of the displacement spaces whose layout is fixed (weighted rotations).
_AXIS_NAMES = {
    3: ("x", "y", "R theta"),
    6: ("x", "y", "z", "R theta_x", "R theta_y", "R theta_z"),
}
#: Most panels drawn for a high-dimensional S.
_MAX_PANELS = 6


def _coordinate_pairs(d: int) -> list[tuple[int, int]]:
    """Pairs of coordinates to project on: all pairs up to d = 4, else within blocks of 3.

    In 6-D the blocks are the translations and the weighted rotations, so the panels
    show the pairs that share units and meaning rather than 15 mixed ones.
    """
    from itertools import combinations

    if d <= 4:
        return list(combinations(range(d), 2))
    pairs = [p for b in range(0, d - 1, 3) for p in combinations(range(b, min(b + 3, d)), 2)]
    return pairs[:_MAX_PANELS]


def plot_errors_in_polytope(strategy, errors, path: str | Path | None = None, witness=None):
    """Trial pose errors inside the strategy's polytope S, in 2-D projections.

    Each panel projects S (the convex hull of its vertices' projections), the errors
    and the witness (the vertex of S attaining Gamma, and its mirror: S is symmetric)
    on a pair of coordinates: x-y, x-R theta and y-R theta for planar poses. An error
    of a consistent estimate lies in S up to the exact model's few percent, so a
    point far outside a projection is a broken bound.

    Parameters
    ----------
    strategy : Strategy
    errors : array_like, shape (n, d)
        Weighted displacements, estimate minus truth: (x, y, R theta) for planar poses.
        Rows with NaN (trials without an estimate) are left out and counted.
    path : str or Path, optional
        Write a PNG there.
    witness : Witness or array_like of shape (d,), optional
        The point to mark; ``strategy.witness()`` by default.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    PlanError
        ``errors`` or ``witness`` of the wrong shape.

    Examples
    --------
    >>> from planner.part import Part
    >>> from planner.strategy import plan
    >>> s = plan(Part.builtin("triangle"), 0.3, method="greedy")
    >>> errors = np.random.default_rng(0).uniform(-0.5, 0.5, (50, 3)) * s.gamma
    >>> fig = plot_errors_in_polytope(s, errors)
    >>> [ax.get_xlabel() + " / " + ax.get_ylabel() for ax in fig.axes]
    ['x / y', 'x / R theta', 'y / R theta']
    >>> plot_errors_in_polytope(s, errors[:, :2])
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: errors must have shape (n, 3) (weighted displacements), got (50, 2)
    """
    from matplotlib.patches import Polygon
    from scipy.spatial import ConvexHull, QhullError

    from planner.displacement import vertices
    from planner.errors import PlanError

    G = np.asarray(strategy.gradients, float)
    d = G.shape[1]
    E = np.asarray(errors, float)
    if E.ndim != 2 or E.shape[1] != d:
        raise PlanError(f"errors must have shape (n, {d}) (weighted displacements), got {E.shape}")
    finite = np.isfinite(E).all(axis=1)
    E = E[finite]
    w = strategy.witness().weighted if witness is None else getattr(witness, "weighted", witness)
    w = np.asarray(w, float).ravel()
    if w.shape != (d,):
        raise PlanError(f"witness must have shape ({d},), got {w.shape}")
    V = vertices(G, strategy.eps)
    names = _AXIS_NAMES.get(d, tuple(f"w{i}" for i in range(d)))
    pairs = _coordinate_pairs(d)
    cols = min(len(pairs), 3)
    rows = -(-len(pairs) // cols)
    fig = new_figure((4.2 * cols, 4.0 * rows))
    fig.set_layout_engine("constrained")  # keeps each panel's labels off its neighbour
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax, (i, j) in zip(axes, pairs, strict=False):
        if V is not None:
            P = V[:, [i, j]]
            try:
                ring = P[ConvexHull(P).vertices]
            except QhullError:  # S flat in this projection (a segment): draw its span
                ring = P[[int(P[:, 0].argmin()), int(P[:, 0].argmax())]]
            ax.add_patch(
                Polygon(ring, closed=True, facecolor="#9fc5e8", edgecolor="#30638e", lw=1.0)
            )
        ax.scatter(E[:, i], E[:, j], s=5, alpha=0.5, color="#00798c", lw=0, label="errors")
        ax.plot([w[i], -w[i]], [w[j], -w[j]], "*", color="#d1495b", ms=9, label="witness (+-)")
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
    for ax in axes[len(pairs) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7, loc="upper right")
    dropped = int((~finite).sum())
    note = f", {dropped} without an estimate" if dropped else ""
    bounded = "" if V is not None else " (S unbounded: not drawn)"
    fig.suptitle(
        f"{strategy.part.name}: {len(E)} trial errors and S{bounded}{note}; "
        f"Gamma = {strategy.gamma:.4g}",
        fontsize=9,
    )
    if path is not None:
        fig.savefig(path, bbox_inches="tight")
    return fig
