"""rgb_array frames of an episode: the part, its candidates, chosen probes and beams.

Planar parts are drawn in the plane (:func:`render_frame`), meshes in 3-D
(:func:`render_spatial_frame`).

matplotlib is imported only when a frame is drawn, with a helpful error if missing.
"""

from __future__ import annotations

import numpy as np

__all__ = ["render_frame", "render_spatial_frame", "FRAME_SIZE", "SPATIAL_MAX_FACES"]

#: Frame width and height in pixels.
FRAME_SIZE = (400, 400)


def render_frame(part, cands, candidate_index, chosen, title: str, readings=None) -> np.ndarray:
    """A uint8 H x W x 3 image.

    Parameters
    ----------
    part : Part
    cands : Candidates
    candidate_index : array of int
        The episode's candidates (indices into ``cands``).
    chosen : array of int
        Chosen candidates (indices into ``cands``), drawn as beams from their starts.
    title : str
    readings : sequence of float, optional
        Reading per chosen probe: the beam is drawn to where it broke.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.planar.probes import candidates
    >>> part = Part.builtin("triangle")
    >>> cands = candidates(part, 0.3)
    >>> frame = render_frame(part, cands, np.arange(len(cands)), [0], "one probe")
    >>> frame.shape, frame.dtype.name
    ((400, 400, 3), 'uint8')
    """
    try:
        # The object API draws on its own Agg canvas: no pyplot, and the user's
        # backend choice is left alone.
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("rendering needs matplotlib: pip install matplotlib") from exc
    from planner.planar.plot import draw_part

    w, h = FRAME_SIZE
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes([0.02, 0.02, 0.96, 0.9])
    draw_part(ax, part.vertices)
    pts = cands.contacts[candidate_index]
    ax.plot(pts[:, 0], pts[:, 1], ".", color="#8a94a3", ms=3)
    for k, j in enumerate(chosen):
        s, d = cands.starts[j], cands.directions[j]
        end = cands.contacts[j] if readings is None else s + d * readings[k]
        ax.plot([s[0], end[0]], [s[1], end[1]], color="#d1495b", lw=1.6)
        ax.plot(*end, "o", color="#d1495b", ms=3)
    lo = np.minimum(part.vertices.min(0), cands.starts[candidate_index].min(0))
    hi = np.maximum(part.vertices.max(0), cands.starts[candidate_index].max(0))
    pad = 0.05 * float((hi - lo).max())
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.suptitle(title, fontsize=7)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:, :, :3]
    return np.ascontiguousarray(img, dtype=np.uint8)


#: Most triangles drawn in a spatial frame (an even sample of the rest; frames stay fast).
SPATIAL_MAX_FACES = 1500


def render_spatial_frame(
    mesh, cands, candidate_index, chosen, title: str, readings=None, vertices=None
) -> np.ndarray:
    """A uint8 H x W x 3 image of a mesh part, its candidates and chosen beams in 3-D.

    Parameters
    ----------
    mesh : Mesh
    cands : SpatialCandidates
    candidate_index : array of int
        The episode's candidates (indices into ``cands``).
    chosen : array of int
        Chosen candidates (indices into ``cands``), drawn as beams from their starts.
    title : str
    readings : sequence of float, optional
        Reading per chosen probe: the beam is drawn to where it broke.
    vertices : array, shape (V, 3), optional
        The mesh's vertices at a displaced pose (default: the nominal ones).

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.probes import spatial_candidates
    >>> mesh = Mesh.builtin("tetrahedron")
    >>> cands = spatial_candidates(mesh, 0.3)
    >>> frame = render_spatial_frame(mesh, cands, np.arange(len(cands)), [0], "one probe")
    >>> frame.shape, frame.dtype.name
    ((400, 400, 3), 'uint8')
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    w, h = FRAME_SIZE
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes([0.0, 0.0, 1.0, 0.92], projection="3d")
    v = mesh.vertices if vertices is None else np.asarray(vertices, float)
    faces = mesh.faces
    if len(faces) > SPATIAL_MAX_FACES:
        faces = faces[np.linspace(0, len(faces) - 1, SPATIAL_MAX_FACES).astype(int)]
    ax.add_collection3d(
        Poly3DCollection(v[faces], facecolor="0.8", edgecolor="0.55", linewidth=0.2, alpha=0.4)
    )
    pts = cands.contacts[candidate_index]
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=2, color="#8a94a3")
    for k, j in enumerate(chosen):
        s, d = cands.starts[j], cands.directions[j]
        end = cands.contacts[j] if readings is None else s + d * readings[k]
        seg = np.stack([s, end])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="#d1495b", lw=1.4)
        ax.scatter(*end, s=6, color="#d1495b")
    lo = np.minimum(v.min(0), cands.starts[candidate_index].min(0))
    hi = np.maximum(v.max(0), cands.starts[candidate_index].max(0))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(np.maximum(hi - lo, 1e-9 * float((hi - lo).max()))))
    ax.set_axis_off()
    fig.suptitle(title, fontsize=7)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:, :, :3]
    return np.ascontiguousarray(img, dtype=np.uint8)
