"""rgb_array frames of an episode: the part, its candidates, chosen probes and beams.

matplotlib is imported only when a frame is drawn, with a helpful error if missing.
"""

from __future__ import annotations

import numpy as np

__all__ = ["render_frame", "FRAME_SIZE"]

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
    >>> from planner.part import Part
    >>> from planner.probes import candidates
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
    from planner.plotting import draw_part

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
