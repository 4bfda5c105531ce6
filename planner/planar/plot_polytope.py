"""Pictures of the displacement polytope S: S with its dual, and trial errors inside S."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3d projection)
import numpy as np
from matplotlib.patches import Polygon
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from scipy.spatial import ConvexHull, QhullError

from planner.core.displacement import vertices
from planner.errors import PlanError
from planner.planar.plot import new_figure

__all__ = ["plot_polytope", "plot_errors_in_polytope"]


def plot_polytope(strategy, path=None):
    """S in weighted displacement space and its dual conv(+-g) with the inscribed sphere.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.planar.strategy import plan
    >>> fig = plot_polytope(plan(Part.builtin("triangle"), 0.3, method="greedy"))
    >>> [ax.name for ax in fig.axes]
    ['3d', '3d']
    """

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
        Weighted displacements, estimate minus truth: (x, y, R theta) for planar poses
        (of the planned coordinates only, for a ``--dofs`` plan).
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
    >>> from planner.planar.part import Part
    >>> from planner.planar.strategy import plan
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

    G = np.asarray(strategy.gradients, float)
    # A plan of fewer coordinates (--dofs): S and the errors are over those.
    dofs = list(getattr(strategy, "dofs", range(G.shape[1])))
    full_names = _AXIS_NAMES.get(G.shape[1], tuple(f"w{i}" for i in range(G.shape[1])))
    G = G[:, dofs]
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
    names = tuple(full_names[j] for j in dofs)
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
        ax.scatter(E[:, i], E[:, j], s=6, alpha=0.5, color="#00798c", lw=0, label="errors")
        # Hollow markers: adversarial errors sit on the witness and must stay visible.
        ax.plot(
            [w[i], -w[i]],
            [w[j], -w[j]],
            "o",
            mfc="none",
            mec="#d1495b",
            ms=11,
            mew=1.5,
            label="witness (+-)",
        )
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
