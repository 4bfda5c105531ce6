"""What every kind's candidate probes share: one candidate-set type.

Planar parts (:class:`planner.planar.probes.Candidates`), meshes
(:class:`planner.spatial.probes.SpatialCandidates`) and conveyor layouts
(:class:`planner.conveyor.layout.LayoutCandidates`) all hand the cover a set of line
probes as parallel arrays: where each beam starts, where it travels, where and on which
normal it meets the part at the nominal pose, and its weighted reading gradient. Each
kind adds only what is its own (edges, facets, beams) and names its pose coordinates by
a :class:`planner.core.pose.PoseSpace`.

Examples
--------
>>> from planner.planar.part import Part
>>> from planner.planar.probes import candidates
>>> c = candidates(Part.builtin("rectangle"), sigma=0.5)
>>> isinstance(c, CandidateSet), len(c), c.pose.name, c.gradients.shape
(True, 8, 'planar', (8, 3))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from planner.core.pose import PoseSpace

__all__ = ["CandidateSet"]


@dataclass(frozen=True, eq=False)
class CandidateSet:
    """Candidate line probes of one part, as parallel arrays (one row per probe reading).

    Subclasses set :attr:`pose` and add the fields of their kind.

    Attributes
    ----------
    part : Part or Mesh
        The part the probes read.
    sigma : float
        Radius of the ball of weighted pose displacements the candidates are valid over.
    norm : str
        The pose metric's norm, ``"1"``, ``"2"`` or ``"inf"``.
    starts, directions, contacts, normals : numpy.ndarray, shape (k, d)
        Beam starts, unit travel directions, nominal contact points and the outward unit
        normals met there, in the part's frame (d = 2 in the plane, 3 in space).
    gradients : numpy.ndarray, shape (k, pose.dim)
        Weighted reading gradients: row i is the first-order change of reading i per
        weighted displacement (rotations times the part's radius).
    pose : PoseSpace
        The kind's pose coordinates (a class attribute).

    Examples
    --------
    >>> from planner.spatial.mesh import Mesh
    >>> from planner.spatial.probes import spatial_candidates
    >>> c = spatial_candidates(Mesh.builtin("tetrahedron"), sigma=0.5)
    >>> isinstance(c, CandidateSet), c.part is c.mesh, c.pose.coordinates[3:]
    (True, True, ('rx', 'ry', 'rz'))
    >>> c.gradients.shape == (len(c), c.pose.dim), round(float(c.nominal_readings[0]), 6)
    (True, 2.829072)
    """

    pose: ClassVar[PoseSpace]

    part: object
    sigma: float
    norm: str
    starts: np.ndarray
    directions: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    gradients: np.ndarray

    def __post_init__(self) -> None:
        # The arrays are parallel: a mismatch would pair one probe's gradient with
        # another's geometry, silently.
        k = len(self.gradients)
        names = ("starts", "directions", "contacts", "normals")
        shapes = [np.shape(getattr(self, n)) for n in names]
        if np.shape(self.gradients) != (k, self.pose.dim) or any(s[0] != k for s in shapes):
            raise ValueError(
                f"candidate arrays must have one row per probe and gradients {self.pose.dim} "
                f"columns, got gradients {np.shape(self.gradients)} and {shapes}"
            )

    def __len__(self) -> int:
        return len(self.gradients)

    def __getitem__(self, i: int):
        """Probe ``i`` as the kind's probe object."""
        raise NotImplementedError

    @property
    def nominal_readings(self) -> np.ndarray:
        """Distance from each start to its contact: the readings at the nominal pose."""
        return np.linalg.norm(self.contacts - self.starts, axis=1)
