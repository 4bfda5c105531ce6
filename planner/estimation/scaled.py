"""A reading model whose probes have their own reading bounds, as one with a common eps.

A probe certified with its own bound ``eps_i`` (a fitted curve's deviation added,
:mod:`planner.planar.fit_error`) is consistent with a reading when
``|h_i(o) - r_i| <= eps_i``, which is ``|s_i (h_i(o) - r_i)| <= eps`` with
``s_i = eps / eps_i``: the estimators, written for one eps, take the readings and the
model scaled by ``s_i`` about the nominal readings (which keeps their size, as the
screens expect) and need no per-probe case.

Examples
--------
>>> import numpy as np
>>> from planner import Part, plan
>>> from planner.planar.arc_model import reading_model_of
>>> s = plan(Part.builtin("rectangle"))
>>> m = ScaledReadings(reading_model_of(s), [1.0, 0.5, 1.0, 1.0])
>>> r0 = m.readings(np.zeros(3))
>>> bool(np.allclose(m.scale_readings(r0 + 0.01) - r0, [0.01, 0.005, 0.01, 0.01]))
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["ScaledReadings"]


class ScaledReadings:
    """``model`` with reading ``i`` scaled by ``scale[i]`` about its nominal value.

    Parameters
    ----------
    model : a reading model
        ``readings``, ``weighted_jacobian``, ``subset``, ``part``, ``starts``, ``dim``.
    scale : array_like, shape (k,)
        ``eps / eps_i`` per probe.

    Examples
    --------
    >>> import numpy as np
    >>> from planner import Part, plan
    >>> from planner.planar.arc_model import reading_model_of
    >>> s = plan(Part.builtin("rectangle"))
    >>> m = ScaledReadings(reading_model_of(s), [1.0, 0.5, 1.0, 1.0])
    >>> J, J0 = m.weighted_jacobian(np.zeros(3)), reading_model_of(s).weighted_jacobian(np.zeros(3))
    >>> bool(np.allclose(J[1], 0.5 * J0[1]) and np.allclose(J[0], J0[0]))
    True
    >>> len(m.subset([True, True, False, False])), m.part.name
    (2, 'rectangle')
    """

    def __init__(self, model, scale) -> None:
        self.model = model
        self.scale = np.asarray(scale, float).ravel()
        self.origin = np.asarray(model.readings(np.zeros(self.dim)), float)

    def __getattr__(self, name: str):
        if name in ("model", "scale", "origin"):
            raise AttributeError(name)
        return getattr(self.model, name)

    @property
    def dim(self) -> int:
        return int(getattr(self.model, "dim", 3))

    def __len__(self) -> int:
        return len(self.model)

    def scale_readings(self, r) -> np.ndarray:
        """Readings of the probes (any batch shape, last axis k) in the scaled model."""
        return self.origin + self.scale * (np.asarray(r, float) - self.origin)

    def readings(self, o) -> np.ndarray:
        return self.scale_readings(self.model.readings(o))

    def jacobian(self, o) -> np.ndarray:
        return self.model.jacobian(o) * self.scale[:, None]

    def weighted_jacobian(self, o) -> np.ndarray:
        return self.model.weighted_jacobian(o) * self.scale[:, None]

    def subset(self, mask) -> ScaledReadings:
        return ScaledReadings(self.model.subset(mask), self.scale[np.asarray(mask)])
