"""The exact reading model of probes on circular arcs, and of a mixed plan.

A probe on an arc reads where its ray first meets the displaced circle: with the
circle's center ``C(o) = centroid + t + Rot(theta) q`` at displacement
``o = (x, y, theta)``, ``w = C(o) - s``, ``P = w . l_perp`` (``l_perp = J l``),

    h(o) = w . l - sqrt(r^2 - P^2),

and ``dh/dt = l + tan(alpha) l_perp``, ``dh/dtheta = (J Rot(theta) q) . dh/dt`` with
``tan(alpha) = P / sqrt(r^2 - P^2)``. Validity (:mod:`planner.planar.arc_probes`) keeps the hit
on the arc over the sigma-ball, so the circle's first hit is the part's.

Beyond the ball a beam may miss the circle (``|P| >= r``), where the square root has no
value. An estimator's iterates can wander there before coming back, so past
``|P| = P_c = EXTEND r`` the model continues the circle by its tangent line (value and
slope continuous, ``tan(alpha)`` held at its value at ``P_c``): every reading is finite
everywhere, and exact wherever ``|P| <= P_c``, which validity guarantees over the
sigma-ball (:mod:`planner.planar.arc_probes` requires the slide ``h_c <= EXTEND r``).

:class:`ArcReadingModel` has the interface of :class:`planner.planar.reading_model.ReadingModel`
(``readings(o)`` and ``jacobian(o)`` for o of shape (3,) or (B, 3)); :class:`PlanModel`
combines both for a plan with line and arc probes, in the plan's probe order, and
:func:`reading_model_of` picks the model a planar plan needs.

Examples
--------
>>> import numpy as np
>>> from planner.planar.part import Part
>>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
>>> disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=1e-3)
>>> m = ArcReadingModel(disc, [[-20.0, 0.0]], [[1.0, 0.0]], [0])
>>> m.readings(np.zeros(3)).round(9).tolist()
[10.0]
>>> m.readings(np.array([[0.5, 0.0, 0.3]])).round(9).tolist()  # rotation changes nothing
[[10.5]]
"""

from __future__ import annotations

import numpy as np

from planner.planar.part import Part
from planner.planar.reading_model import ReadingModel, targets_arcs

__all__ = ["ArcReadingModel", "PlanModel", "EXTEND", "reading_model_of"]

#: Fraction of the radius beyond which a beam's offset from the center is continued by
#: the tangent (the model stays finite off the circle; exact inside).
EXTEND = 0.999


class ArcReadingModel:
    """Exact readings of probes on circular arcs, as a function of pose displacement.

    Parameters
    ----------
    part : Part
    starts, directions : (k, 2) arrays
    features : (k,) int array
        Target arc per probe (indices into ``part.boundary``).

    Raises
    ------
    ValueError
        A target feature that is not an arc.

    Examples
    --------
    A beam straight down onto the top of a half disc's arc (radius 10 about the origin):

    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> m = ArcReadingModel(half_disc, [[0.0, 20.0]], [[0.0, -1.0]], [0])
    >>> m.readings(np.zeros(3)).round(6).tolist(), m.readings([0.0, 0.3, 0.0]).round(6).tolist()
    ([10.0], [9.7])
    >>> (np.round(m.weighted_jacobian(np.zeros(3)), 4) + 0.0).tolist()
    [[0.0, -1.0, 0.0]]
    >>> ArcReadingModel(half_disc, [[0.0, -20.0]], [[0.0, 1.0]], [1])  # the flat side
    Traceback (most recent call last):
    ...
    ValueError: ArcReadingModel: every target feature must be an arc
    """

    #: Pose coordinates (x, y, theta), as :class:`planner.planar.reading_model.ReadingModel`.
    dim = 3

    def __init__(self, part: Part, starts, directions, features) -> None:
        self.part = part
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self.features = np.asarray(features, int).ravel()
        arcs = [part.boundary[k] for k in self.features]
        if any(a.kind != "arc" for a in arcs):
            raise ValueError("ArcReadingModel: every target feature must be an arc")
        self.q = np.array([a.center for a in arcs], float).reshape(-1, 2) - part.centroid
        self.r = np.array([a.radius for a in arcs], float)
        self.perp = np.stack([-self.dirs[:, 1], self.dirs[:, 0]], axis=1)

    def __len__(self) -> int:
        return len(self.features)

    def subset(self, mask) -> ArcReadingModel:
        """The model of the probes selected by a boolean mask or index array."""
        return ArcReadingModel(self.part, self.starts[mask], self.dirs[mask], self.features[mask])

    def _parts(self, o):
        o = np.asarray(o, float)
        x, y = o[..., 0:1], o[..., 1:2]
        th = np.ascontiguousarray(o[..., 2:3])
        c, s = np.cos(th), np.sin(th)
        qx = c * self.q[:, 0] - s * self.q[:, 1]  # Rot(theta) q
        qy = s * self.q[:, 0] + c * self.q[:, 1]
        wx = self.part.centroid[0] + x + qx - self.starts[:, 0]
        wy = self.part.centroid[1] + y + qy - self.starts[:, 1]
        along = wx * self.dirs[:, 0] + wy * self.dirs[:, 1]
        P = wx * self.perp[:, 0] + wy * self.perp[:, 1]
        # Past |P| = P_c the circle is continued by its tangent (module docstring).
        pc = EXTEND * self.r
        Pin = np.clip(P, -pc, pc)
        root = np.sqrt(self.r * self.r - Pin * Pin)
        tan = Pin / root
        depth = root - tan * (P - Pin)  # sqrt(r^2 - P^2) inside, its tangent outside
        return qx, qy, along, tan, depth

    def readings(self, o) -> np.ndarray:
        """Exact readings at displacement(s) ``o``: shape (k,) for one pose, (B, k) for B."""
        _, _, along, _, depth = self._parts(o)
        return along - depth

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, theta): (k, 3) for one pose, (B, k, 3) for B."""
        qx, qy, _, tan, _ = self._parts(o)
        gx = self.dirs[:, 0] + tan * self.perp[:, 0]
        gy = self.dirs[:, 1] + tan * self.perp[:, 1]
        gth = -qy * gx + qx * gy  # (J Rot(theta) q) . (gx, gy)
        return np.stack([gx, gy, gth], axis=-1)

    def weighted_jacobian(self, o) -> np.ndarray:
        """Jacobian in weighted coordinates (x, y, R theta): the gradients g at ``o``."""
        J = self.jacobian(o)
        J[..., 2] /= self.part.radius
        return J


class PlanModel:
    """The exact reading model of a plan whose probes target lines and arcs.

    Line probes go to :class:`planner.planar.reading_model.ReadingModel`, arc probes to
    :class:`ArcReadingModel`; results come back in the plan's probe order.

    Parameters
    ----------
    part : Part
    starts, directions : (k, 2) arrays
    edges, features : (k,) int arrays
        Each probe's polygon edge and boundary feature (-1: the edge's feature).

    Examples
    --------
    A half disc's plan: two line probes on its flat side, one arc probe; at the nominal
    pose the model reads the plan's nominal readings and its gradients:

    >>> from planner import plan
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> s = plan(half_disc, 0.5, 0.025)
    >>> m = PlanModel.of(s)
    >>> len(m), m.line_idx.tolist(), m.arc_idx.tolist()
    (3, [0, 1], [2])
    >>> bool(np.allclose(m.readings(np.zeros(3)), s.nominal_readings()))
    True
    >>> bool(np.allclose(m.weighted_jacobian(np.zeros(3)), s.gradients))
    True
    >>> len(m.subset([0, 2])), m.readings(np.zeros((4, 3))).shape
    (2, (4, 3))
    """

    #: Pose coordinates (x, y, theta), as :class:`planner.planar.reading_model.ReadingModel`.
    dim = 3

    def __init__(self, part: Part, starts, directions, edges, features) -> None:
        self.part = part
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self.edges = np.asarray(edges, int).ravel()
        feats = np.asarray(features, int).ravel()
        self.features = np.where(feats >= 0, feats, part.edge_feature[self.edges])
        is_arc = np.array([part.boundary[k].kind == "arc" for k in self.features], bool)
        self.arc_idx = np.flatnonzero(is_arc)
        self.line_idx = np.flatnonzero(~is_arc)
        self.lines = ReadingModel(
            part, self.starts[self.line_idx], self.dirs[self.line_idx], self.edges[self.line_idx]
        )
        self.arcs = ArcReadingModel(
            part, self.starts[self.arc_idx], self.dirs[self.arc_idx], self.features[self.arc_idx]
        )

    @classmethod
    def of(cls, strategy) -> PlanModel:
        """The model of a :class:`planner.Strategy`'s probes."""
        P = strategy.probes
        return cls(
            strategy.part,
            [p.start for p in P],
            [p.direction for p in P],
            [p.edge for p in P],
            [p.feature for p in P],
        )

    def __len__(self) -> int:
        return len(self.edges)

    def subset(self, mask) -> PlanModel:
        """The model of the probes selected by a boolean mask or index array."""
        return PlanModel(
            self.part, self.starts[mask], self.dirs[mask], self.edges[mask], self.features[mask]
        )

    def _merge(self, line_part: np.ndarray, arc_part: np.ndarray, axis: int) -> np.ndarray:
        shape = list(line_part.shape)
        shape[axis] = len(self)
        out = np.empty(shape)
        index = [slice(None)] * len(shape)
        index[axis] = self.line_idx
        out[tuple(index)] = line_part
        index[axis] = self.arc_idx
        out[tuple(index)] = arc_part
        return out

    def readings(self, o) -> np.ndarray:
        """Exact readings at displacement(s) ``o``: shape (k,) or (B, k)."""
        return self._merge(self.lines.readings(o), self.arcs.readings(o), axis=-1)

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, theta): (k, 3) or (B, k, 3)."""
        return self._merge(self.lines.jacobian(o), self.arcs.jacobian(o), axis=-2)

    def weighted_jacobian(self, o) -> np.ndarray:
        """Jacobian in weighted coordinates (x, y, R theta)."""
        J = self.jacobian(o)
        J[..., 2] /= self.part.radius
        return J


def reading_model_of(strategy) -> ReadingModel | PlanModel:
    """The exact reading model of a planar plan's probes, in the plan's probe order.

    A :class:`PlanModel` when some probe targets a circular arc (the first hit on the
    arc, not on its chord's line), else the line model
    :class:`planner.planar.reading_model.ReadingModel`; both have one interface.

    Parameters
    ----------
    strategy : planner.Strategy

    Examples
    --------
    >>> from planner import plan
    >>> type(reading_model_of(plan(Part.builtin("rectangle")))).__name__
    'ReadingModel'
    >>> t = np.linspace(0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
    >>> type(reading_model_of(plan(half_disc, 0.5, 0.025))).__name__
    'PlanModel'
    """
    return PlanModel.of(strategy) if targets_arcs(strategy) else ReadingModel.of(strategy)
