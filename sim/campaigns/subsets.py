"""Values that depend only on which probes a trial read, computed once per set.

A campaign's trials read every probe unless readings drop out, so a chunk holds few
distinct sets of probes read; the certified bound and Gamma of each set are computed
once per runner and looked up after (a dict keyed by the packed set).

Examples
--------
>>> import numpy as np
>>> calls = []
>>> per_set = PerSubset(lambda masks: calls.append(len(masks)) or masks.sum(axis=1) * 1.0)
>>> used = np.array([[1, 1, 0], [1, 1, 1], [1, 1, 0]], bool)
>>> per_set(used).tolist(), per_set(used[:1]).tolist(), calls
([2.0, 3.0, 2.0], [2.0], [2])
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

# One helper for the planner's locate and the campaigns' per-set bounds.
from planner.estimation.locate import distinct_sets

__all__ = ["distinct_sets", "PerSubset"]


class PerSubset:
    """``fn`` over sets of probes read, cached per set.

    Parameters
    ----------
    fn : callable
        ``fn(sets)``: an (M, k) bool array of distinct sets to an (M,) array of values.

    Notes
    -----
    ``fn`` sees each distinct set once over the object's life, however many calls and
    rows repeat it: the certified bound of a set of probes costs far more than a lookup.

    Examples
    --------
    Gamma of the probes each trial read, for a 3-probe strategy of the triangle (the
    second trial lost its third reading):

    >>> import numpy as np
    >>> from planner import Part, plan
    >>> from planner.core.displacement import gamma
    >>> strategy = plan(Part.builtin("triangle"), 0.5, 0.025, max_probes=3, method="greedy")
    >>> G = strategy.gradients
    >>> gamma_of = PerSubset(lambda sets: np.array([gamma(G[m], 0.025) for m in sets]))
    >>> used = np.array([[1, 1, 1], [1, 1, 0], [1, 1, 1]], bool)
    >>> g = gamma_of(used)
    >>> bool(g[0] == g[2]), round(float(g[0] / strategy.gamma), 6), float(g[1])
    (True, 1.0, inf)
    """

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray]) -> None:
        self.fn = fn
        self._values: dict[bytes, float] = {}

    def __call__(self, used: np.ndarray) -> np.ndarray:
        """The value of each row's set, (B,)."""
        used = np.asarray(used, bool)
        if not len(used):
            return np.zeros(0)
        sets, inverse = distinct_sets(used)
        keys = [m.tobytes() for m in sets]
        new = [j for j, key in enumerate(keys) if key not in self._values]
        if new:
            for j, v in zip(new, np.asarray(self.fn(sets[new]), float), strict=True):
                self._values[keys[j]] = float(v)
        return np.array([self._values[key] for key in keys], float)[inverse]
