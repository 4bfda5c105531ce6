"""A 3-D picture of a spatial plan: the mesh, every beam from its start to its contact
(continued dashed to 0.3 R where the approach is short), the contacts, and the target
facets' normals.

Built with matplotlib's object API (:func:`planner.planar.plot.new_figure`), so nothing
touches pyplot's state. Large meshes are drawn from an even sample of at most
``max_faces`` triangles (the facets the probes target are always drawn, highlighted).

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> from planner.spatial.strategy import plan_mesh
>>> s = plan_mesh(Mesh.builtin("l-bracket"), method="greedy")
>>> fig = plot_spatial_strategy(s)
>>> type(fig).__name__, len(fig.axes)
('Figure', 1)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from planner.planar.plot import new_figure

__all__ = ["plot_spatial_strategy", "MAX_FACES"]

#: Most triangles drawn (a sample of the rest keeps the picture readable and fast).
MAX_FACES = 6000


def plot_spatial_strategy(strategy, path: str | Path | None = None, max_faces: int = MAX_FACES):
    """Draw the part, its beams and contacts in 3-D; write a PNG when ``path`` is given.

    Parameters
    ----------
    strategy : planner.spatial.strategy.SpatialStrategy
    path : str or Path, optional
        Where to save (any format matplotlib writes).
    max_faces : int
        Most untargeted triangles drawn (an even sample); targeted facets always are.

    Returns
    -------
    matplotlib.figure.Figure
        Not registered with pyplot: nothing to close, nothing shown.

    Examples
    --------
    >>> import tempfile
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.strategy import plan_mesh
    >>> s = plan_mesh(Mesh.builtin("tetrahedron"), method="greedy")
    >>> out = Path(tempfile.mkdtemp()) / "tetrahedron.png"
    >>> fig = plot_spatial_strategy(s, out, max_faces=1)
    >>> out.read_bytes()[1:4]  # a PNG signature
    b'PNG'
    >>> title = fig.axes[0].get_title().splitlines()
    >>> title[0].startswith(f"tetrahedron: {s.count} probes, Gamma"), title[1]
    (True, 'sigma 0.5 mm, eps 0.025 mm, 2-norm, 4 facets')
    """

    mesh = strategy.part
    fig = new_figure((7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    target = {p.facet for p in strategy.probes}
    hot = np.isin(mesh.facets.face_facet, list(target))
    rest = np.flatnonzero(~hot)
    if len(rest) > max_faces:
        rest = rest[np.linspace(0, len(rest) - 1, max_faces).astype(int)]
    tri = mesh.triangles
    ax.add_collection3d(
        Poly3DCollection(tri[rest], facecolor="0.8", edgecolor="0.55", linewidth=0.2, alpha=0.35)
    )
    ax.add_collection3d(
        Poly3DCollection(
            tri[hot], facecolor="tab:orange", edgecolor="0.4", linewidth=0.3, alpha=0.6
        )
    )
    R = mesh.radius
    tails = []
    for i, p in enumerate(strategy.probes):
        # The beam from its start to the contact; drawn back to at least 0.3 R (dashed
        # beyond the start) so that short approach distances stay visible.
        seg = np.stack([p.start, p.contact])
        ax.plot(*seg.T, color="tab:blue", linewidth=1.8)
        tail = p.contact - max(0.3 * R, p.nominal_reading) * p.direction
        if p.nominal_reading < 0.3 * R:
            ax.plot(*np.stack([tail, p.start]).T, color="tab:blue", linewidth=0.9, ls="--")
        tails.append(tail)
        ax.scatter(*p.contact, color="tab:red", s=22, depthshade=False)
        tip = p.contact + 0.12 * R * p.normal
        ax.plot(*np.stack([p.contact, tip]).T, color="tab:green", linewidth=0.8)
        ax.text(*tail, str(i), fontsize=9, fontweight="bold", color="tab:blue")
    pts = np.vstack([mesh.vertices, [p.start for p in strategy.probes], *tails])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        set_lim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    u = mesh.units
    ax.set_xlabel(f"x ({u})")
    ax.set_ylabel(f"y ({u})")
    ax.set_zlabel(f"z ({u})")
    cert = strategy.gamma_certified
    cert_text = f"{cert:.3g}" if np.isfinite(cert) else "none"
    dofs = strategy.dofs
    names = ",".join(strategy.DOF_NAMES[d] for d in dofs)
    over = "" if len(dofs) == strategy.POSE.dim else f" over {names}"
    ax.set_title(
        f"{mesh.name}: {strategy.count} probes, Gamma{over} {strategy.gamma:.3g} {u} "
        f"(all {strategy.gamma_all:.3g}), certified {cert_text}\n"
        f"sigma {strategy.sigma:g} {u}, eps {strategy.eps:g} {u}, {strategy.norm}-norm, "
        f"{len(mesh.facets)} facets",
        fontsize=9,
    )
    if path is not None:
        fig.savefig(path)
    return fig
