"""Pose coordinates and the pose metric: rotations weighted by the part radius R.

What differs between kinds of part in their poses is said once, by a :class:`PoseSpace`:
the coordinate names and which of them are rotations. A displacement rotates the part
about its centroid, then translates it; the metric weights each rotation coordinate by
R, so every weighted coordinate is a length (thesis section 4.1).

Examples
--------
>>> PLANAR_POSE.coordinates, SPATIAL_POSE.rotation_names
(('x', 'y', 'theta'), ('rx', 'ry', 'rz'))
>>> weighted(np.array([1.0, 2.0, 0.5]), 4.0).tolist()
[1.0, 2.0, 2.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "PoseSpace",
    "PLANAR_POSE",
    "SPATIAL_POSE",
    "pose_space",
    "rotation_axes",
    "pose_scale",
    "weighted",
    "unweighted",
]


@dataclass(frozen=True)
class PoseSpace:
    """The coordinates of one kind of part's pose displacement.

    Parameters
    ----------
    name : str
        The kind of pose (``"planar"``, ``"spatial"``).
    coordinates : tuple of str
        Names of the coordinates, in order (the CSV columns and JSON keys use them).
    rotation_names : tuple of str
        The coordinates that are rotations (radians, weighted by R in the metric); a
        contiguous run of ``coordinates``.

    Examples
    --------
    >>> s = PoseSpace("planar", ("x", "y", "theta"), ("theta",))
    >>> s.dim, s.rotations, s.scale(2.0).tolist()
    (3, slice(2, 3, None), [1.0, 1.0, 2.0])
    >>> PoseSpace("bad", ("x", "a", "y", "b"), ("a", "b"))
    Traceback (most recent call last):
    ...
    ValueError: rotations ('a', 'b') must be a contiguous run of ('x', 'a', 'y', 'b')
    """

    name: str
    coordinates: tuple[str, ...]
    rotation_names: tuple[str, ...]

    def __post_init__(self) -> None:
        idx = [self.coordinates.index(n) for n in self.rotation_names]
        if idx and idx != list(range(idx[0], idx[0] + len(idx))):
            raise ValueError(
                f"rotations {self.rotation_names} must be a contiguous run of {self.coordinates}"
            )

    @property
    def dim(self) -> int:
        """How many coordinates a pose has."""
        return len(self.coordinates)

    @property
    def rotations(self) -> slice:
        """The rotation coordinates as a slice of a pose vector."""
        if not self.rotation_names:
            return slice(self.dim, self.dim)
        first = self.coordinates.index(self.rotation_names[0])
        return slice(first, first + len(self.rotation_names))

    def scale(self, radius: float) -> np.ndarray:
        """Per-coordinate weights of the pose metric: 1 for translations, R for rotations."""
        out = np.ones(self.dim)
        out[self.rotations] = radius
        return out

    def subspace(self, dofs) -> PoseSpace:
        """The pose space of the coordinates ``dofs`` alone (a plan of fewer degrees of
        freedom): their names, in order, and which of them are rotations.

        Examples
        --------
        >>> sub = SPATIAL_POSE.subspace((0, 1, 2, 3, 5))
        >>> sub.name, sub.coordinates, sub.rotations
        ('spatial[x,y,z,rx,rz]', ('x', 'y', 'z', 'rx', 'rz'), slice(3, 5, None))
        >>> PLANAR_POSE.subspace((0, 1, 2)) is PLANAR_POSE
        True
        """
        dofs = tuple(int(d) for d in dofs)
        if dofs == tuple(range(self.dim)):
            return self
        names = tuple(self.coordinates[d] for d in dofs)
        rotations = tuple(n for n in names if n in self.rotation_names)
        return PoseSpace(f"{self.name}[{','.join(names)}]", names, rotations)

    def embed(self, sub: np.ndarray, dofs) -> np.ndarray:
        """Poses (..., len(dofs)) of the coordinates ``dofs`` as poses of this space,
        the other coordinates at nominal (0).

        Examples
        --------
        >>> PLANAR_POSE.embed(np.array([[1.0, 2.0]]), (0, 1)).tolist()
        [[1.0, 2.0, 0.0]]
        """
        sub = np.asarray(sub, float)
        out = np.zeros(sub.shape[:-1] + (self.dim,))
        out[..., list(dofs)] = sub
        return out


#: Planar parts: translate in the plane, turn about the area centroid.
PLANAR_POSE = PoseSpace("planar", ("x", "y", "theta"), ("theta",))
#: Spatial parts: translate, and turn by a rotation vector about the volume centroid.
SPATIAL_POSE = PoseSpace("spatial", ("x", "y", "z", "rx", "ry", "rz"), ("rx", "ry", "rz"))
# A pose vector's length names its space: the one fact arrays carry about their kind.
_BY_DIM = {s.dim: s for s in (PLANAR_POSE, SPATIAL_POSE)}


def pose_space(dim: int) -> PoseSpace:
    """The pose space whose poses have ``dim`` coordinates.

    Examples
    --------
    >>> pose_space(6).name
    'spatial'
    >>> pose_space(4)
    Traceback (most recent call last):
    ...
    ValueError: poses have 3 (planar) or 6 (spatial) coordinates, got 4
    """
    try:
        return _BY_DIM[int(dim)]
    except KeyError:
        known = " or ".join(f"{s.dim} ({s.name})" for s in _BY_DIM.values())
        raise ValueError(f"poses have {known} coordinates, got {dim}") from None


def rotation_axes(dim: int) -> slice:
    """The rotation coordinates of a pose of ``dim`` coordinates: theta of (x, y, theta),
    (rx, ry, rz) of (x, y, z, rx, ry, rz).

    Examples
    --------
    >>> rotation_axes(3), rotation_axes(6)
    (slice(2, 3, None), slice(3, 6, None))
    """
    return pose_space(dim).rotations


def pose_scale(dim: int, radius: float) -> np.ndarray:
    """Per-coordinate weights of the pose metric: 1 for translations, R for rotations.

    Examples
    --------
    >>> pose_scale(6, 2.0).tolist()
    [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    """
    return pose_space(dim).scale(radius)


def weighted(o: np.ndarray, radius: float) -> np.ndarray:
    """Weighted displacements ``(x, y, R theta)`` of poses ``(..., 3)``, or
    ``(x, y, z, R rx, R ry, R rz)`` of spatial poses ``(..., 6)``.

    Examples
    --------
    >>> weighted(np.array([1.0, 2.0, 0.5]), 4.0).tolist()
    [1.0, 2.0, 2.0]
    >>> weighted(np.array([1.0, 2.0, 3.0, 0.5, 0.25, 0.0]), 4.0).tolist()
    [1.0, 2.0, 3.0, 2.0, 1.0, 0.0]
    """
    w = np.array(o, float, copy=True)
    w[..., rotation_axes(w.shape[-1])] *= radius
    return w


def unweighted(w: np.ndarray, radius: float) -> np.ndarray:
    """Poses of weighted displacements: the inverse of :func:`weighted`.

    Examples
    --------
    >>> unweighted(np.array([1.0, 2.0, 2.0]), 4.0).tolist()
    [1.0, 2.0, 0.5]
    >>> w = np.array([[1.0, 2.0, 3.0, 0.5, 0.25, -1.0]])
    >>> bool((weighted(unweighted(w, 3.0), 3.0) == w).all())
    True
    """
    o = np.array(w, float, copy=True)
    o[..., rotation_axes(o.shape[-1])] /= radius
    return o
