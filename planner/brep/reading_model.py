"""Exact readings of probes on a STEP solid: ray-plane and ray-cylinder, vectorized.

:class:`BrepReadingModel` finds each displaced beam's first hit on the tessellation
(:class:`~planner.spatial.reading_model.MeshReadingModel`, exact on triangles), takes the
face that triangle lies on, and replaces the triangle's reading and normal by the face's
exact surface (a plane or a cylinder; of a cylinder's two crossings the one nearest the
tessellation's). A face of another kind keeps the tessellation's reading. Gradients come
from the exact normal at the exact hit.

Derivation: docs/theory/brep.md#theory-brep-surfaces

Examples
--------
>>> BrepReadingModel.__mro__[1].__name__
'MeshReadingModel'
"""

from __future__ import annotations

import numpy as np

from planner.spatial.reading_model import MeshReadingModel
from planner.spatial.so3 import _apply, _cross, _dot, left_jacobians

__all__ = ["BrepReadingModel"]


class BrepReadingModel(MeshReadingModel):
    """Readings of spatial probes on a :class:`~planner.brep.part.BrepPart`, exact on its
    planes and cylinders (parameters as :class:`MeshReadingModel`).

    Examples
    --------
    A beam along x at the pin (radius 4, axis z): it reads 6 where the tessellation's
    chord would read a little more; moving the pin by 0.1 along y bends the reading
    by ``4 - sqrt(16 - 0.01)``:

    >>> import tempfile, pathlib
    >>> from planner.brep.part import BrepPart
    >>> from planner.brep.samples import write_sample
    >>> pin = BrepPart.from_file(write_sample(pathlib.Path(tempfile.mkdtemp()) / "p.step", "pin"))
    >>> m = BrepReadingModel(pin, [[-10.0, 0.0, 15.0]], [[1.0, 0, 0]])
    >>> h = m.readings(np.array([[0, 0, 0, 0, 0, 0], [0, 0.1, 0, 0, 0, 0.0]]))[:, 0]
    >>> round(float(h[0]), 12), round(float(h[1] - h[0]), 12), round(4 - (16 - 0.01) ** 0.5, 12)
    (6.0, 0.00125, 0.00125)
    """

    def _first_hits(self, o: np.ndarray):
        h, face, Q = super()._first_hits(o)
        s, ld, _ = self._moved_rays(o)  # in the part's frame
        B, k = h.shape
        surf = np.where(face >= 0, self.part.triangle_surface[np.maximum(face, 0)], -1)
        S = self.part.surfaces
        exact = (surf >= 0) & (S.is_plane | S.is_cylinder)[np.maximum(surf, 0)]
        if exact.any():
            t = S.ray_parameters(s[exact], ld[exact], surf[exact], h[exact])
            h = h.copy()
            # A ray that grazes its cylinder within the tessellation's chord keeps the
            # tessellation's reading (NaN: no exact crossing).
            h[exact] = np.where(np.isfinite(t), t, h[exact])
        self._last = (s, ld, surf, h)
        return h, face, Q

    def _both(self, o) -> tuple[np.ndarray, np.ndarray]:
        o2, single = self._poses(o)
        h, face, Q = self._first_hits(o2)
        s, ld, surf, _ = self._last
        S = self.part.surfaces
        n_part = self._normals[np.maximum(face, 0)].copy()
        exact = (surf >= 0) & (S.is_plane | S.is_cylinder)[np.maximum(surf, 0)]
        if exact.any():
            x = s[exact] + h[exact][:, None] * ld[exact]
            n_part[exact] = S.normals_at(x, surf[exact])
        n = _apply(Q, n_part)
        D = _dot(n, self.dirs)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(face >= 0, 1.0 / np.where(D != 0, D, np.nan), np.nan)
        arm = self.starts + h[..., None] * self.dirs - (self.part.centroid + o2[:, None, :3])
        m = _cross(arm, n) * inv[..., None]
        JL = left_jacobians(o2[:, 3:])
        dr = sum(JL[:, None, j, :] * m[..., j, None] for j in range(3))
        J = np.concatenate([n * inv[..., None], dr], axis=-1)
        return (h[0], J[0]) if single else (h, J)
