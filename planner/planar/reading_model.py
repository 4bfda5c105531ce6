"""The exact reading model of a set of probes: readings as a function of pose displacement.

A probe's reading is where its ray meets the target edge's line at the displaced pose
``o = (x, y, theta)`` (rotate about the centroid, then translate), with no small-angle
approximation: ``h(o) = N(o) / D(theta)`` with ``N`` affine in ``(x, y)`` for a fixed
theta. Every batched quantity is computed with elementwise formulas only (no BLAS
reductions over the batch), so a pose's readings do not depend on the batch it is in.

Examples
--------
>>> import numpy as np
>>> from planner.planar.part import Part
>>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))
>>> m = ReadingModel(square, [[-1.0, 1.0]], [[1.0, 0.0]], [3])  # left edge, from the left
>>> m.readings(np.zeros(3)).tolist()
[1.0]
>>> m.readings(np.array([[0.5, 0.0, 0.0]])).tolist()  # shift right by 0.5
[[1.5]]
"""

from __future__ import annotations

import numpy as np

from planner.planar.part import Part

__all__ = ["ReadingModel", "targets_arcs"]


def targets_arcs(strategy) -> bool:
    """True when some probe of a planar plan targets a circular arc of its part.

    A probe's ``feature`` names its target; -1 means the feature of its edge.

    Examples
    --------
    >>> from planner import Part, plan
    >>> targets_arcs(plan(Part.builtin("rectangle")))
    False
    """
    part = strategy.part
    if not part.has_arcs:
        return False
    P = strategy.probes
    feats = [p.feature if p.feature >= 0 else int(part.edge_feature[p.edge]) for p in P]
    return any(part.boundary[k].kind == "arc" for k in feats)


class ReadingModel:
    """Exact readings of a set of probes on a part, as a function of pose displacement.

    Parameters
    ----------
    part : Part
    starts, directions : (k, 2) arrays
    edges : (k,) int array
        Target edge per probe.

    Examples
    --------
    A square read from the left at the centroid's height and twice from below. Turning
    it by theta about its centroid lowers the bottom edge by 0.5 theta at x = 0.5 and
    raises it as much at x = 1.5 (to first order); the weighted gradient's last entry is
    that over R = sqrt(2):

    >>> from planner.planar.part import Part
    >>> square = Part(np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]]))  # centroid (1, 1)
    >>> m = ReadingModel(square, [[-1.0, 1], [0.5, -1], [1.5, -1]],
    ...                  [[1.0, 0], [0, 1], [0, 1]], [3, 0, 0])
    >>> len(m), m.readings(np.zeros(3)).tolist()
    (3, [1.0, 1.0, 1.0])
    >>> np.round(m.jacobian(np.zeros(3)), 6).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, -0.5], [0.0, 1.0, 0.5]]
    >>> np.round(m.weighted_jacobian(np.zeros(3))[:, 2], 6).tolist()
    [0.0, -0.353553, 0.353553]
    >>> m.subset(np.array([True, False, True])).readings(np.array([[0.0, 0.25, 0.0]])).tolist()
    [[1.0, 1.25]]
    """

    #: Pose coordinates (x, y, theta).
    dim = 3

    def __init__(self, part: Part, starts, directions, edges) -> None:
        self.part = part
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self.edges = np.asarray(edges, int).ravel()
        self.rel = part.vertices[self.edges] - part.centroid  # edge start, centroid frame
        self.normals = part.normals[self.edges]
        # n . rel is rotation invariant: the constant part of N, per probe.
        self._n_rel = self.normals[:, 0] * self.rel[:, 0] + self.normals[:, 1] * self.rel[:, 1]

    @classmethod
    def of(cls, strategy) -> ReadingModel:
        """The model of a :class:`planner.Strategy` whose probes all target lines.

        A plan with arc probes needs the exact first hit on the arc, not on its chord's
        line: :func:`planner.planar.arc_model.reading_model_of` gives the right model
        of any planar plan.

        Raises
        ------
        ValueError
            A probe targets a circular arc.

        Examples
        --------
        >>> from planner import Part, plan
        >>> s = plan(Part.builtin("rectangle"))
        >>> len(ReadingModel.of(s)) == s.count
        True
        """
        if targets_arcs(strategy):
            raise ValueError(
                "ReadingModel.of: the plan has probes on circular arcs; use "
                "planner.planar.arc_model.reading_model_of(plan)"
            )
        P = strategy.probes
        return cls(
            strategy.part,
            [p.start for p in P],
            [p.direction for p in P],
            [p.edge for p in P],
        )

    def __len__(self) -> int:
        return len(self.edges)

    def subset(self, mask: np.ndarray) -> ReadingModel:
        """The model of the probes selected by a boolean mask or index array."""
        return ReadingModel(self.part, self.starts[mask], self.dirs[mask], self.edges[mask])

    def _parts(self, o):
        """Terms of h = N / D at displacements ``o`` of shape (..., 3), each (..., k)."""
        o = np.asarray(o, float)
        x, y = o[..., 0:1], o[..., 1:2]
        # Contiguous angles: ufunc loops (SIMD or not) then do not depend on the batch.
        th = np.ascontiguousarray(o[..., 2:3])
        c, s = np.cos(th), np.sin(th)
        n = self.normals
        nx = c * n[:, 0] - s * n[:, 1]  # the rotated normal
        ny = s * n[:, 0] + c * n[:, 1]
        ux = self.part.centroid[0] + x - self.starts[:, 0]  # start -> displaced centroid
        uy = self.part.centroid[1] + y - self.starts[:, 1]
        N = self._n_rel + nx * ux + ny * uy
        D = nx * self.dirs[:, 0] + ny * self.dirs[:, 1]
        return nx, ny, ux, uy, N, D

    def readings(self, o) -> np.ndarray:
        """Exact readings at displacement(s) ``o``: shape (k,) for one pose, (B, k) for B."""
        *_, N, D = self._parts(o)
        return N / D

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, theta), analytic: (k, 3) for one pose, (B, k, 3) for B."""
        nx, ny, ux, uy, N, D = self._parts(o)
        # d(nx, ny)/d theta = (-ny, nx): the rotated normal turned a quarter.
        dN_dth = -ny * ux + nx * uy
        dD_dth = -ny * self.dirs[:, 0] + nx * self.dirs[:, 1]
        return np.stack([nx / D, ny / D, (dN_dth * D - N * dD_dth) / (D * D)], axis=-1)

    def weighted_jacobian(self, o) -> np.ndarray:
        """Jacobian in weighted coordinates (x, y, R theta): the gradients g at ``o``."""
        J = self.jacobian(o)
        J[..., 2] /= self.part.radius
        return J
