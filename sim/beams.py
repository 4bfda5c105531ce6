"""Break-beam sensors in the pybullet scene, and the reading noise injected on them.

A break-beam is a vertical light line (emitter above the part, receiver below its top
face) that moves along the probe's travel direction from its start; its reading is the
distance at which it first breaks. Two fidelities:

``swept``
    The equivalent horizontal ray along the travel direction at mid-thickness: all
    probes of a trial in one ``rayTestBatch``. Exact to pybullet's double precision.
``binary``
    The beam's on/off state sampled along the sweep by vertical ray tests every
    ``step``, then bisection between the last clear and first broken sample down to
    ``resolution``: what a real binary sensor with finite sampling reports.

A beam that never breaks gives a missing reading (NaN), never a number.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.scene import Scene

__all__ = ["Beams", "NoiseModel", "NOISE_KINDS", "MODES"]

NOISE_KINDS = ("uniform", "gaussian", "none")
MODES = ("swept", "binary")


@dataclass(frozen=True)
class NoiseModel:
    """Reading errors.

    Attributes
    ----------
    eps : float
        Error bound: uniform noise is drawn from [-eps, eps] (the thesis's model);
        Gaussian noise has standard deviation eps / 2, truncated at +-eps.
    kind : {"uniform", "gaussian", "none"}
    bias : float
        A constant offset added to every reading (it can push errors past eps).
    dropout : float
        Probability that a reading is lost (NaN).
    """

    eps: float
    kind: str = "uniform"
    bias: float = 0.0
    dropout: float = 0.0

    def __post_init__(self):
        if self.kind not in NOISE_KINDS:
            raise ValueError(f"noise must be one of {', '.join(NOISE_KINDS)}, got {self.kind!r}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")

    def apply(self, readings: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Noisy copy of ``readings`` (NaN stays NaN)."""
        r = np.array(readings, float)
        k = len(r)
        if self.kind == "uniform":
            noise = rng.uniform(-self.eps, self.eps, k)
        elif self.kind == "gaussian":
            noise = rng.normal(0.0, self.eps / 2.0, k)
            bad = np.abs(noise) > self.eps
            while bad.any():  # rejection keeps the truncated normal exact
                noise[bad] = rng.normal(0.0, self.eps / 2.0, int(bad.sum()))
                bad = np.abs(noise) > self.eps
        else:
            noise = np.zeros(k)
        r = r + noise + self.bias
        if self.dropout:
            r[rng.random(k) < self.dropout] = np.nan
        return r


class Beams:
    """The break-beams of a strategy, read in a :class:`Scene`.

    Parameters
    ----------
    starts, directions : (k, 2) arrays
    travel : (k,) array
        How far each beam sweeps before it gives up (a miss).
    """

    def __init__(self, starts, directions, travel) -> None:
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self.travel = np.broadcast_to(np.asarray(travel, float), (len(self.starts),)).copy()

    @classmethod
    def of(cls, strategy) -> Beams:
        """Beams for a strategy's probes, each sweeping its standoff plus the part's width."""
        P = strategy.probes
        nominal = np.array([p.nominal_reading for p in P])
        return cls(
            [p.start for p in P], [p.direction for p in P], nominal + 2.0 * strategy.part.radius
        )

    def __len__(self) -> int:
        return len(self.starts)

    def read(
        self,
        scene: Scene,
        mode: str = "swept",
        step: float | None = None,
        resolution: float | None = None,
    ):
        """Noise-free readings in ``scene``: distance to the first break, NaN on a miss."""
        if mode == "swept":
            return self.read_swept(scene)
        if mode == "binary":
            step = step if step is not None else 0.01 * scene.part.radius
            resolution = resolution if resolution is not None else 1e-6 * scene.part.radius
            return self.read_binary(scene, step, resolution)
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")

    def read_swept(self, scene: Scene) -> np.ndarray:
        z = np.full((len(self), 1), scene.thickness / 2.0)
        froms = np.hstack([self.starts, z])
        tos = np.hstack([self.starts + self.dirs * self.travel[:, None], z])
        frac, ids = scene.ray_test(froms, tos)
        frac[ids != scene.part_id] = np.nan
        return frac * self.travel

    def read_crossings(self, scene: Scene, max_changes: int = 256) -> list[np.ndarray]:
        """Every state change along each beam's whole travel: a scanning array's readings.

        Entries and exits alternate, starting with an entry. pybullet reports only a
        ray's first hit, and a ray that starts inside the part reports the wall it
        leaves through; so each beam is cast again from just past its last change
        until it runs out of travel (all beams of a round in one batch).

        Returns
        -------
        list of numpy.ndarray
            Per beam, the distances of its state changes from the start, ascending.
        """
        z = scene.thickness / 2.0
        step = 1e-7 * scene.part.radius  # past the wall just hit, far below any eps
        out: list[list[float]] = [[] for _ in range(len(self))]
        offset = np.zeros(len(self))
        live = np.arange(len(self))
        for _ in range(max_changes):
            if not live.size:
                break
            left = self.travel[live] - offset[live]
            froms = np.column_stack(
                [self.starts[live] + self.dirs[live] * offset[live, None], np.full(live.size, z)]
            )
            tos = np.column_stack(
                [
                    self.starts[live] + self.dirs[live] * self.travel[live, None],
                    np.full(live.size, z),
                ]
            )
            frac, ids = scene.ray_test(froms, tos)
            hit = (ids == scene.part_id) & (left > 0)
            for j in np.flatnonzero(hit):
                out[live[j]].append(offset[live[j]] + frac[j] * left[j])
            offset[live[hit]] += frac[hit] * left[hit] + step
            live = live[hit]
        return [np.array(v) for v in out]

    def _broken(self, scene: Scene, pts: np.ndarray) -> np.ndarray:
        """Whether vertical beams at 2-D points ``pts`` are broken by the part."""
        top = scene.thickness * 1.5
        low = scene.thickness * 0.5
        froms = np.column_stack([pts, np.full(len(pts), top)])
        tos = np.column_stack([pts, np.full(len(pts), low)])
        _, ids = scene.ray_test(froms, tos)
        return ids == scene.part_id

    def read_binary(self, scene: Scene, step: float, resolution: float) -> np.ndarray:
        k = len(self)
        n_samples = int(np.ceil(self.travel.max() / step)) + 1
        t = np.arange(n_samples) * step
        pts = self.starts[:, None, :] + self.dirs[:, None, :] * t[None, :, None]
        broken = self._broken(scene, pts.reshape(-1, 2)).reshape(k, n_samples)
        broken &= t[None, :] <= self.travel[:, None]
        hit = broken.any(axis=1)
        first = np.argmax(broken, axis=1)
        out = np.full(k, np.nan)
        if not hit.any():
            return out
        idx = np.flatnonzero(hit)
        hi = t[first[idx]]
        lo = np.maximum(hi - step, 0.0)
        # A beam already broken at its start is a sensor fault, not a reading.
        started_broken = first[idx] == 0
        while (hi - lo).max() > resolution:
            mid = 0.5 * (lo + hi)
            b = self._broken(scene, self.starts[idx] + self.dirs[idx] * mid[:, None])
            hi = np.where(b, mid, hi)
            lo = np.where(b, lo, mid)
        vals = 0.5 * (lo + hi)
        vals[started_broken] = np.nan
        out[idx] = vals
        return out
