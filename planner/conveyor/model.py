"""The exact reading model of a layout's readings, and their finite-sigma certificate.

A conveyor reading is where its beam line crosses the boundary: on a straight edge,
the edge's line (:class:`planner.planar.reading_model.ReadingModel`); on a circular arc,
the circle, as static probes on arcs read it (:class:`planner.planar.arc_model.PlanModel`:
``h = w . l - sqrt(r^2 - P^2)``, the first root along the record's direction). That
root is the crossing on a convex arc (the part lies inside the circle, so the beam
enters the part where it enters the disc). On a concave arc the crossing is the other
root, ``w . l + sqrt(r^2 - P^2)``: it is ``L - h'`` for the record reversed
(``s' = s + L l`` travelling ``-l``), whose first root is the shared model's, so such a
reading is the shared model's of the reversed record, negated and offset. Its gradient
is the reversed record's negated, and its drift the same: the certificate's rows
``|g . w| <= 2 eps`` do not change when g changes sign, so the reversed records are
certified as they are (:func:`certify_readings`).

Derivation: docs/theory/conveyor.md#theory-conveyor-arcs

Examples
--------
>>> import numpy as np
>>> from planner.planar.part import Part
>>> from planner.conveyor.plan import plan_conveyor
>>> layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
>>> m = BeamModel.of(layout)
>>> m.readings(np.zeros(3)).round(3).tolist()
[12.359, 30.163, 3.341, 3.11]
>>> round(certify_readings(layout.part, layout.probes, 0.05, 0.3, "2"), 4)
0.1024
"""

from __future__ import annotations

import numpy as np

from planner.certificate.arc_drift import probe_drift
from planner.certificate.bound import certified_gamma
from planner.planar.arc_model import PlanModel
from planner.planar.part import Part
from planner.planar.probes import Probe, gradients

__all__ = ["BeamModel", "certify_readings", "canonical_probes", "readings_drift"]


def _far_roots(part: Part, edges, features) -> tuple[np.ndarray, np.ndarray]:
    """Each reading's feature (-1 resolved to its edge's) and whether it is a concave arc's."""
    feats = np.asarray(features, int).ravel()
    feats = np.where(feats >= 0, feats, part.edge_feature[np.asarray(edges, int).ravel()])
    far = np.array(
        [part.boundary[k].kind == "arc" and not part.boundary[k].convex for k in feats], bool
    ).reshape(-1)
    return feats, far


def _reversal(part: Part, starts, dirs, feats, far) -> np.ndarray:
    """``L`` per reading: a concave arc's record reversed starts ``L`` along it, beyond its
    circle (0 for the others)."""
    L = np.zeros(len(feats))
    for i in np.flatnonzero(far):
        arc = part.boundary[feats[i]]
        L[i] = float((np.asarray(arc.center) - starts[i]) @ dirs[i]) + 2.0 * arc.radius
    return L


class BeamModel:
    """Exact readings of conveyor records (edges' lines, arcs' circles) against the pose.

    Parameters
    ----------
    part : Part
    starts, directions : (k, 2) arrays
        The records' starts and directions (entries travel ``-b``, exits ``+b``).
    edges, features : (k,) int arrays
        Each record's polygon edge and boundary feature (-1: its edge's).

    Examples
    --------
    A concave arc: a notch of radius 5 about (20, 20) cut into the top of a 40 x 20
    plate, its bottom at (20, 15). A record travelling down the line x = 20 from above
    enters the part where it leaves the circle (the far root), 25 from its start:

    >>> t = np.linspace(2 * np.pi, np.pi, 33)  # (25, 20) down through (20, 15) to (15, 20)
    >>> notch = np.column_stack([20 + 5 * np.cos(t), 20 + 5 * np.sin(t)])
    >>> outline = np.vstack([[[0.0, 0.0], [40.0, 0.0], [40.0, 20.0]], notch, [[0.0, 20.0]]])
    >>> part = Part(outline, curves=0.01)
    >>> k = [f.kind for f in part.boundary].index("arc")
    >>> part.boundary[k].convex
    False
    >>> edge = int(np.flatnonzero(part.edge_feature == k)[0])
    >>> m = BeamModel(part, [[20.0, 40.0]], [[0.0, -1.0]], [edge], [k])
    >>> m.readings(np.zeros(3)).round(9).tolist(), m.readings([0.0, 0.5, 0.0]).round(9).tolist()
    ([25.0], [24.5])
    >>> (m.weighted_jacobian(np.zeros(3)).round(9) + 0.0).tolist()
    [[0.0, -1.0, 0.0]]
    """

    #: Pose coordinates (x, y, theta).
    dim = 3

    def __init__(self, part: Part, starts, directions, edges, features) -> None:
        self.part = part
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self.edges = np.asarray(edges, int).ravel()
        self.features, self.far = _far_roots(part, self.edges, features)
        self.offset = _reversal(part, self.starts, self.dirs, self.features, self.far)
        self.sign = np.where(self.far, -1.0, 1.0)
        canon_s = self.starts + self.offset[:, None] * self.dirs
        canon_l = self.dirs * self.sign[:, None]
        self.inner = PlanModel(part, canon_s, canon_l, self.edges, self.features)

    @classmethod
    def of(cls, layout) -> BeamModel:
        """The model of a :class:`planner.conveyor.plan.ConveyorPlan`'s readings."""
        P = layout.probes
        return cls(
            layout.part,
            [p.start for p in P],
            [p.direction for p in P],
            [p.edge for p in P],
            [p.feature for p in P],
        )

    def __len__(self) -> int:
        return len(self.edges)

    def subset(self, mask) -> BeamModel:
        """The model of the readings selected by a boolean mask or index array."""
        return BeamModel(
            self.part, self.starts[mask], self.dirs[mask], self.edges[mask], self.features[mask]
        )

    def readings(self, o) -> np.ndarray:
        """Exact readings at displacement(s) ``o``: shape (k,) or (B, k)."""
        return self.offset + self.sign * self.inner.readings(o)

    def jacobian(self, o) -> np.ndarray:
        """d readings / d (x, y, theta): (k, 3) or (B, k, 3)."""
        return self.sign[:, None] * self.inner.jacobian(o)

    def weighted_jacobian(self, o) -> np.ndarray:
        """Jacobian in weighted coordinates (x, y, R theta)."""
        return self.sign[:, None] * self.inner.weighted_jacobian(o)


def canonical_probes(part: Part, probes) -> list[Probe]:
    """The records as the shared arc code reads them: a concave arc's reversed.

    Examples
    --------
    >>> from planner.conveyor.plan import plan_conveyor
    >>> layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    >>> canonical_probes(layout.part, layout.probes) == list(layout.probes)  # no arcs
    True
    """
    P = list(probes)
    if not P:
        return P
    starts = np.array([p.start for p in P], float)
    dirs = np.array([p.direction for p in P], float)
    feats, far = _far_roots(part, [p.edge for p in P], [p.feature for p in P])
    L = _reversal(part, starts, dirs, feats, far)
    out = []
    for i, p in enumerate(P):
        if not far[i]:
            out.append(p)
            continue
        out.append(
            Probe(starts[i] + L[i] * dirs[i], -dirs[i], p.edge, p.contact, p.normal,
                  -p.gradient, int(feats[i]))
        )  # fmt: skip
    return out


def readings_drift(part: Part, probes, sigma: float, norm: str):
    """How far each reading's weighted gradient moves over the sigma-ball: the shared
    drift by feature kind (:func:`planner.certificate.arc_drift.probe_drift`: edges'
    lines, arcs' circles) of the records as it reads them (:func:`canonical_probes`).

    Examples
    --------
    >>> from planner.conveyor.plan import plan_conveyor
    >>> layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    >>> np.round(readings_drift(layout.part, layout.probes, 0.3, "2").norm, 4).tolist()
    [0.0215, 0.0755, 0.0306, 0.1146]
    """
    return probe_drift(part, canonical_probes(part, probes), sigma, norm)


def certify_readings(part: Part, probes, eps: float, sigma: float, norm: str) -> float:
    """The per-probe ``gamma_certified`` of a layout's readings (``inf`` if it does not close).

    Each reading's drift follows its feature's kind
    (:func:`planner.certificate.arc_drift.probe_drift`: edges' lines, arcs' circles);
    its row is its exact gradient at the nominal pose (the normal at its crossing: of
    the circle on an arc).

    Parameters
    ----------
    part : Part
    probes : sequence of Probe
        The readings (:attr:`planner.conveyor.plan.ConveyorPlan.probes`).
    eps, sigma : float
    norm : {"1", "2", "inf"}

    Examples
    --------
    >>> from planner.conveyor.plan import plan_conveyor
    >>> layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    >>> bool(certify_readings(layout.part, layout.probes, 0.05, 0.3, "2") == layout.gamma_certified)
    True
    """
    canon = canonical_probes(part, probes)
    if not canon:
        return float("inf")
    starts = np.array([p.start for p in canon], float)
    dirs = np.array([p.direction for p in canon], float)
    contacts = np.array([p.contact for p in canon], float)
    normals = np.array([p.normal for p in canon], float)
    # On an edge, its contact on the edge's line (as planner.certificate.bound.certify_probes).
    for i, p in enumerate(canon):
        if (
            part.boundary[int(part.edge_feature[p.edge]) if p.feature < 0 else p.feature].kind
            == "line"
        ):
            n, a = part.normals[p.edge], part.vertices[p.edge]
            lam = float(n @ (a - starts[i])) / float(n @ dirs[i])
            contacts[i], normals[i] = starts[i] + lam * dirs[i], n
    G = gradients(part, contacts, dirs, normals)
    drift = probe_drift(part, canon, sigma, norm)
    return certified_gamma(G, drift, eps, sigma, norm)
