"""Break-beam sensors in the pybullet scene, and the reading noise injected on them.

A break-beam is a vertical light line (emitter above the part, receiver below its top
face) that moves along the probe's travel direction from its start; its reading is the
distance at which it first breaks. Two fidelities:

``swept``
    The equivalent horizontal ray along the travel direction at mid-thickness: all
    probes of a trial in one ``rayTestBatch``. Exact to pybullet's double precision
    for rays that start outside the part and meet a wall away from its ends (every
    planned probe: its validity keeps it off corners over the whole sigma-ball).
``binary``
    The beam's on/off state sampled along the sweep by vertical ray tests every
    ``step``, then bisection between the last clear and first broken sample down to
    ``resolution``: what a real binary sensor with finite sampling reports.

A beam that never breaks gives a missing reading (NaN), never a number.

Many poses at once (:meth:`Beams.read_many`): instead of moving the part to each pose,
each pose's beams are moved by the inverse pose into the frame of the part at its
nominal pose, and every beam of every pose is cast in one batch. A rigid motion keeps
the fraction of a ray at which it first hits, so the readings are the same.

Examples
--------
>>> from planner import Part
>>> b = Beams([[-30.0, 10.0]], [[1.0, 0.0]], 60.0)
>>> with Scene(Part.builtin("rectangle")) as scene:
...     b.read_many(scene, [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]]).round(9).tolist()
[[30.0], [30.5]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.defaults import beam_travel
from sim.errors import SimError
from sim.physics.raycast import BulletCaster
from sim.physics.scene import MAX_RAYS_PER_BATCH, Scene

__all__ = ["Beams", "NoiseModel", "NOISE_KINDS", "MODES"]

NOISE_KINDS = ("uniform", "gaussian", "none", "adversarial")
MODES = ("swept", "binary")


@dataclass(frozen=True)
class NoiseModel:
    """Reading errors.

    Attributes
    ----------
    eps : float
        Error bound: uniform noise is drawn from [-eps, eps] (the thesis's model);
        Gaussian noise has standard deviation eps / 2, truncated at +-eps.
    kind : {"uniform", "gaussian", "none", "adversarial"}
        ``adversarial`` adds nothing here: the trial runner chooses the readings
        together with the estimate (:func:`planner.estimation.adversary.adversary`).
    bias : float
        A constant offset added to every reading (it can push errors past eps).
    dropout : float
        Probability that a reading is lost (NaN).

    Raises
    ------
    SimError
        An unknown kind, a negative or non-finite eps or bias, a dropout outside
        [0, 1), or a bias or dropout with adversarial noise.

    Examples
    --------
    >>> import numpy as np
    >>> noise = NoiseModel(0.025)
    >>> noisy = noise.apply(np.array([1.0, 2.0, np.nan]), np.random.default_rng(0))
    >>> bool(np.all(np.abs(noisy[:2] - [1.0, 2.0]) <= 0.025)), bool(np.isnan(noisy[2]))
    (True, True)
    >>> NoiseModel(0.025, bias=0.01, kind="none").apply(np.ones(2), None).tolist()
    [1.01, 1.01]
    >>> NoiseModel(0.025, kind="pink")
    Traceback (most recent call last):
    ...
    sim.errors.SimError: noise must be one of uniform, gaussian, none, adversarial, got 'pink'
    """

    eps: float
    kind: str = "uniform"
    bias: float = 0.0
    dropout: float = 0.0

    def __post_init__(self):
        if self.kind not in NOISE_KINDS:
            raise SimError(f"noise must be one of {', '.join(NOISE_KINDS)}, got {self.kind!r}")
        if not (math.isfinite(self.eps) and self.eps >= 0.0):
            raise SimError(f"noise eps must be a finite non-negative length, got {self.eps}")
        if not math.isfinite(self.bias):
            raise SimError(f"bias must be finite, got {self.bias}")
        if not 0.0 <= self.dropout < 1.0:
            raise SimError(f"dropout must be in [0, 1), got {self.dropout}")
        if self.kind == "adversarial" and (self.bias or self.dropout):
            raise SimError("adversarial noise takes no --bias or --dropout: it is the worst case")

    def settings(self) -> dict:
        """The settings as a JSON-ready dict (what a resumed campaign must match)."""
        return {"eps": self.eps, "kind": self.kind, "bias": self.bias, "dropout": self.dropout}

    def draw(self, rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray | None]:
        """The offsets (bias included) and the lost-reading mask for ``k`` readings.

        The noise is drawn first, then the dropout, so a trial's stream does not depend
        on the readings it perturbs.

        Returns
        -------
        noise : numpy.ndarray, shape (k,)
            Within [-eps, eps] (``uniform``, ``gaussian``); zeros otherwise.
        lost : numpy.ndarray of bool or None
            Which readings drop out; None without dropout.

        Examples
        --------
        >>> import numpy as np
        >>> noise, lost = NoiseModel(0.025, dropout=0.5).draw(np.random.default_rng(0), 4)
        >>> noise.shape, bool(np.all(np.abs(noise) <= 0.025)), lost.dtype.name
        ((4,), True, 'bool')
        >>> NoiseModel(0.025, "none").draw(np.random.default_rng(0), 2)
        (array([0., 0.]), None)
        """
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
        lost = rng.random(k) < self.dropout if self.dropout else None
        return noise, lost

    def apply(self, readings: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Noisy copy of ``readings`` (NaN stays NaN)."""
        r = np.array(readings, float)
        return self.apply_many(r[None, :], [rng])[0]

    def apply_many(self, readings: np.ndarray, rngs) -> np.ndarray:
        """Noisy copy of readings (B, k), row b drawn from ``rngs[b]``.

        Each row gets exactly what :meth:`apply` would give it.
        """
        R = np.array(readings, float).reshape(len(rngs), -1)
        k = R.shape[1]
        draws = [self.draw(rng, k) for rng in rngs]
        if not draws:
            return R
        R = R + np.array([d[0] for d in draws]) + self.bias
        if self.dropout:
            R[np.array([d[1] for d in draws])] = np.nan
        return R


class Beams:
    """The break-beams of a strategy, read in a :class:`Scene`.

    Parameters
    ----------
    starts, directions : (k, 2) arrays
    travel : (k,) array
        How far each beam sweeps before it gives up (a miss).

    Notes
    -----
    ``binary`` readings can come short by up to about 1e-4 of a triangle's size:
    Bullet accepts vertical ray hits slightly past a triangle's edges
    (``tests/test_sim_scene.py``). ``swept`` readings are exact to double precision
    except in two cases that planned probes never meet: a ray that grazes a corner
    within that tolerance can be taken by the neighbouring wall's triangle (found by
    review: 20.36 for an exact 25.20 mm on the t-slot, the hit 2.1e-4 mm outside the
    outline), and a ray that starts inside the part reports the wall it leaves
    through, not a miss. Rays of your own near corners or from inside: use the exact
    model (:class:`planner.estimation.estimate.ReadingModel`) to check them.

    Examples
    --------
    The beams of a plan for the rectangle, read at the nominal pose, agree with the
    planner's nominal readings:

    >>> import numpy as np
    >>> from planner import Part, plan
    >>> strategy = plan(Part.builtin("rectangle"), method="greedy")
    >>> beams = Beams.of(strategy)
    >>> with Scene(strategy.part) as scene:
    ...     swept = beams.read(scene)
    ...     binary = beams.read(scene, "binary")
    >>> len(beams), bool(np.allclose(swept, strategy.nominal_readings(), atol=1e-9))
    (4, True)
    >>> bool(np.all(np.abs(binary - swept) <= 1e-4 * strategy.part.radius))
    True
    """

    def __init__(self, starts, directions, travel) -> None:
        self.starts = np.asarray(starts, float).reshape(-1, 2)
        self.dirs = np.asarray(directions, float).reshape(-1, 2)
        self.travel = np.broadcast_to(np.asarray(travel, float), (len(self.starts),)).copy()

    @classmethod
    def of(cls, strategy) -> Beams:
        """Beams for a strategy's probes, each sweeping its standoff plus the part's width.

        Parameters
        ----------
        strategy : Strategy

        Returns
        -------
        Beams
            One beam per probe: its start, its direction, and
            :func:`sim.defaults.beam_travel` of its nominal reading.
        """
        P = strategy.probes
        nominal = np.array([p.nominal_reading for p in P])
        radius = strategy.part.radius
        return cls(
            [p.start for p in P],
            [p.direction for p in P],
            [beam_travel(n, radius) for n in nominal],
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
        """Noise-free readings in ``scene``: distance to the first break, NaN on a miss.

        Parameters
        ----------
        scene : Scene
            The part as it stands in the scene.
        mode : {"swept", "binary"}
        step, resolution : float, optional
            ``binary`` sampling step and bisection resolution; default 0.01 R and 1e-6 R.

        Raises
        ------
        SimError
            An unknown mode.
        """
        if mode == "swept":
            return self.read_swept(scene)
        if mode == "binary":
            step = step if step is not None else 0.01 * scene.part.radius
            resolution = resolution if resolution is not None else 1e-6 * scene.part.radius
            return self.read_binary(scene, step, resolution)
        raise SimError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")

    def in_part_frame(self, part, poses) -> Beams:
        """These beams for each pose, moved into the frame of ``part`` at its nominal pose.

        The part at displacement (x, y, theta) maps a nominal point ``q`` to
        ``c + t + rot(theta) (q - c)``; the inverse maps each beam start ``p`` to
        ``c + rot(-theta) (p - c - t)`` and turns its direction by ``-theta``.

        Returns
        -------
        Beams
            ``len(poses) * len(self)`` beams, pose-major.

        Examples
        --------
        The rectangle (centroid (20, 12.5)) turned a quarter turn: a beam from the left
        becomes, in the part's frame, a beam from above going down:

        >>> import math
        >>> from planner import Part
        >>> beams = Beams([[-30.0, 12.5]], [[1.0, 0.0]], 60.0)
        >>> moved = beams.in_part_frame(Part.builtin("rectangle"), [[0.0, 0.0, math.pi / 2]])
        >>> np.round(moved.starts, 9).tolist(), np.round(moved.dirs, 9).tolist()
        ([[20.0, 62.5]], [[0.0, -1.0]])
        """
        o = np.asarray(poses, float).reshape(-1, 3)
        c = np.asarray(part.centroid, float)
        cos, sin = np.cos(o[:, 2])[:, None], np.sin(o[:, 2])[:, None]
        rel = self.starts[None, :, :] - c - o[:, None, :2]
        starts = np.stack(
            [
                c[0] + cos * rel[..., 0] + sin * rel[..., 1],
                c[1] - sin * rel[..., 0] + cos * rel[..., 1],
            ],
            axis=-1,
        )
        d = self.dirs[None, :, :]
        dirs = np.stack(
            [cos * d[..., 0] + sin * d[..., 1], -sin * d[..., 0] + cos * d[..., 1]], axis=-1
        )
        travel = np.broadcast_to(self.travel, (len(o), len(self)))
        return Beams(starts.reshape(-1, 2), dirs.reshape(-1, 2), travel.reshape(-1))

    def read_many(
        self,
        scene: Scene,
        poses,
        mode: str = "swept",
        step: float | None = None,
        resolution: float | None = None,
    ) -> np.ndarray:
        """Noise-free readings (B, k) with the part at each of B poses, in few ray batches.

        The scene's part is left at its nominal pose. ``binary`` beams are sampled in
        groups of poses whose samples fit one ray batch.

        Parameters
        ----------
        scene : Scene
        poses : (B, 3) array_like
            Displacements (x, y, theta) from nominal.
        mode, step, resolution
            As for :meth:`read`.
        """
        o = np.asarray(poses, float).reshape(-1, 3)
        k = len(self)
        scene.set_pose((0.0, 0.0, 0.0))
        if mode == "swept" or not len(o):
            per_call = len(o)
        else:
            step = step if step is not None else 0.01 * scene.part.radius
            samples = int(np.ceil(self.travel.max() / step)) + 1 if k else 1
            per_call = max(1, MAX_RAYS_PER_BATCH // max(1, k * samples))
        out = np.empty((len(o), k))
        for lo in range(0, len(o), max(1, per_call)):
            moved = self.in_part_frame(scene.part, o[lo : lo + per_call])
            out[lo : lo + per_call] = moved.read(scene, mode, step, resolution).reshape(-1, k)
        return out

    def read_swept(self, scene: Scene) -> np.ndarray:
        """``swept`` readings: one horizontal ray per beam at mid-thickness, one batch.

        A ray that meets another body than the part (or nothing) within its travel is
        a miss (NaN).

        Examples
        --------
        >>> from planner import Part
        >>> beams = Beams([[-30.0, 12.5], [20.0, -10.0], [-30.0, 40.0]],
        ...               [[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]], 60.0)
        >>> with Scene(Part.builtin("rectangle")) as scene:
        ...     np.round(beams.read_swept(scene), 9).tolist()
        [30.0, 10.0, nan]
        """
        z = np.full((len(self), 1), scene.thickness / 2.0)
        flat = np.zeros((len(self), 1))
        origins, dirs = np.hstack([self.starts, z]), np.hstack([self.dirs, flat])
        return BulletCaster(scene).cast(origins, dirs, self.travel).readings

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

        Examples
        --------
        Up through the rectangle (y from 0 to 25) from 10 below it; across from the
        left, with travel ending inside the part (no exit seen):

        >>> from planner import Part
        >>> beams = Beams([[20.0, -10.0], [-30.0, 12.5]], [[0.0, 1.0], [1.0, 0.0]], 60.0)
        >>> with Scene(Part.builtin("rectangle")) as scene:
        ...     [np.round(c, 9).tolist() for c in beams.read_crossings(scene)]
        [[10.0, 35.0], [30.0]]
        """
        # The beams run in the plane at the prism's mid-height.
        z = np.full(len(self), scene.thickness / 2.0)
        starts = np.column_stack([self.starts, z])
        dirs = np.column_stack([self.dirs, np.zeros(len(self))])
        step = 1e-7 * scene.part.radius  # past the wall just hit, far below any eps
        return BulletCaster(scene).crossings(starts, dirs, self.travel, step, max_changes)

    def _broken(self, scene: Scene, pts: np.ndarray) -> np.ndarray:
        """Whether vertical beams at 2-D points ``pts`` are broken by the part."""
        top = scene.thickness * 1.5
        low = scene.thickness * 0.5
        froms = np.column_stack([pts, np.full(len(pts), top)])
        tos = np.column_stack([pts, np.full(len(pts), low)])
        return BulletCaster(scene).cast_segments(froms, tos).hit

    def read_binary(self, scene: Scene, step: float, resolution: float) -> np.ndarray:
        """``binary`` readings: vertical beams sampled every ``step``, then bisected.

        The first broken sample and the clear one before it bracket the break; the
        bracket is halved until it is at most ``resolution``. A beam already broken at
        its start is a sensor fault, reported as NaN, as is a beam never broken.

        Parameters
        ----------
        scene : Scene
        step : float
            Sampling step along the travel (part units).
        resolution : float
            Width of the final bracket.

        Examples
        --------
        Bullet accepts vertical hits slightly past a triangle's edge (up to about
        1e-4 of its size), so binary readings can come short by that much:

        >>> from planner import Part
        >>> beams = Beams([[-30.0, 12.5], [20.0, 10.0]], [[1.0, 0.0], [0.0, 1.0]], 60.0)
        >>> with Scene(Part.builtin("rectangle")) as scene:
        ...     r = beams.read_binary(scene, step=0.5, resolution=1e-6)
        >>> bool(abs(r[0] - 30.0) <= 1e-4 * 40.0), bool(np.isnan(r[1]))  # 2nd starts inside
        (True, True)
        """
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
