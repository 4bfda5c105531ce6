"""The ray-casting interface every backend answers: rays in, :class:`RayHits` out.

A ray is an origin and a unit direction; casting it gives the distance travelled to the
first thing it meets (``inf`` for a miss) and which feature, facet or body that was.
The backends differ only in what they cast against: the exact segments and arcs of a
planar part (:class:`planner.raycast.polygon.PolygonCaster`), the exact triangles of a
mesh (:class:`planner.raycast.triangles.TriangleCaster`), or a pybullet scene
(``sim.physics.raycast.BulletCaster``, in the simulation layer), the way trimesh puts
embree and its own intersector behind one ``RayMeshIntersector``.

Examples
--------
>>> import numpy as np
>>> hits = RayHits(np.array([3.0, np.inf]), np.array([2, -1]))
>>> hits.hit.tolist(), hits.readings.tolist(), len(hits)
([True, False], [3.0, nan], 2)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["RayHits", "RayCaster", "as_rays"]


@dataclass(frozen=True)
class RayHits:
    """First hits of a batch of rays.

    Attributes
    ----------
    distance : numpy.ndarray, shape (n,)
        Distance along each ray to its first hit, ``inf`` for a miss.
    feature : numpy.ndarray of int, shape (n,)
        What each ray hit, -1 for a miss: the boundary feature of a planar part, the
        triangle of a mesh, or (pybullet reports no triangle) the body.

    Examples
    --------
    >>> hits = RayHits(np.array([1.5, 4.0, np.inf]), np.array([0, 3, -1]))
    >>> hits.within(2.0).feature.tolist(), hits.within([5.0, 5.0, 1.0]).distance.tolist()
    ([0, -1, -1], [1.5, 4.0, inf])
    """

    distance: np.ndarray
    feature: np.ndarray

    def __len__(self) -> int:
        return len(self.distance)

    @classmethod
    def nearest(cls, T: np.ndarray) -> RayHits:
        """The nearest of candidate distances ``T`` (n, m): a row's smallest, and its
        column as the feature (the lowest column winning a tie, -1 where all are inf).

        Examples
        --------
        >>> h = RayHits.nearest(np.array([[4.0, 2.0, 2.0], [np.inf, np.inf, np.inf]]))
        >>> h.distance.tolist(), h.feature.tolist()
        ([2.0, inf], [1, -1])
        """
        j = np.argmin(T, axis=1)
        t = T[np.arange(len(T)), j]
        return cls(t, np.where(np.isfinite(t), j, -1))

    @property
    def hit(self) -> np.ndarray:
        """Whether each ray hit something (a finite distance)."""
        return np.isfinite(self.distance)

    @property
    def readings(self) -> np.ndarray:
        """The distances as a sensor reports them: NaN for a miss, never a number."""
        return np.where(self.hit, self.distance, np.nan)

    def within(self, reach) -> RayHits:
        """These hits with those farther than ``reach`` (a float or one per ray) missed.

        ``None`` keeps every hit.
        """
        if reach is None:
            return self
        far = self.distance > np.broadcast_to(np.asarray(reach, float), self.distance.shape)
        return RayHits(np.where(far, np.inf, self.distance), np.where(far, -1, self.feature))


@runtime_checkable
class RayCaster(Protocol):
    """What a ray-casting backend does: ``cast(origins, directions, reach) -> RayHits``.

    ``origins`` and ``directions`` are (n, d) arrays (unit directions); ``reach`` bounds
    how far the rays go (a float or one per ray; ``None`` for the backend's default,
    unbounded for the exact backends), hits beyond it being misses.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.raycast.polygon import PolygonCaster
    >>> caster = PolygonCaster(Part([[0.0, 0], [2, 0], [2, 2], [0, 2]]))
    >>> isinstance(caster, RayCaster), caster.cast([[1.0, 5.0]], [[0.0, -1.0]]).distance
    (True, array([3.]))
    """

    def cast(self, origins, directions, reach=None) -> RayHits: ...


def as_rays(origins, directions) -> tuple[np.ndarray, np.ndarray]:
    """Origins and directions as float (n, d) arrays of one shape.

    Raises
    ------
    ValueError
        Arrays of different shapes.

    Examples
    --------
    >>> o, d = as_rays([1.0, 5.0], [[0.0, -1.0]])
    >>> o.shape, d.shape
    ((1, 2), (1, 2))
    """
    o = np.atleast_2d(np.asarray(origins, float))
    d = np.atleast_2d(np.asarray(directions, float))
    if o.shape != d.shape or o.ndim != 2:
        raise ValueError(f"ray origins {o.shape} and directions {d.shape} differ in shape")
    return o, d
