"""Readings in, pose out: :func:`locate` for every kind of plan, local or global.

A plan is local (it knows the pose within ``sigma``) or global (a prior wider than its
certificate's ball, issue 21). Both are located the same way: the batched estimator
(:func:`planner.estimation.estimate.estimate_batch`) runs from every seed of a row,
keeps the solutions consistent with the readings (every reading read within eps of the
exact model at the estimate, in the ball of radius ``sigma_local`` about the seed, with
the estimator's own tolerance), and clusters them modulo the part's symmetry: two
solutions are one hypothesis when they lie within twice the row's certified bound of
each other (each is within the bound of the truth when the certificate applies, so two
estimates of one pose can be that far apart). A row is *identified* when it is
consistent and leaves exactly one hypothesis.

What a plan may provide (every attribute optional; a local plan has none of them):

``symmetry`` : int
    The order n of the part's rotational symmetry about its centroid (default 1): a
    pose and the pose turned by ``2 pi / n`` about the vertical axis through the
    centroid are the same pose. Poses are reported in the image nearest the nominal
    rotation.
``sigma_local`` : float
    The ball about each seed the estimator searches (default: the plan's ``sigma``).
``locate_seeds(readings)``
    ``(n, m)`` readings to a list of n ``(k_i, dim)`` arrays: candidate displacements
    per row, one per pose cluster of the plan's index. Without it every row has one
    seed, the nominal pose. Rows sharing a seed are estimated in one batch, so a plan
    whose seeds come from a finite table (an index of poses) costs one batch per seed.
``parts``
    A catalogue's parts (``part`` is None per row until catalogues say how a seed
    names its part).

The bound of a row is the finite-sigma certificate of the probes it read
(:func:`subset_bounds`, once per distinct set of probes read): the plan's
``gamma_certified`` when every probe is read, ``inf`` when the probes read do not
bound the pose or the plan has no certificate.

Examples
--------
>>> from planner import Part, plan
>>> from planner.kinds import kind_of
>>> s = plan(Part.builtin("l-bracket"), sigma=0.5, eps=0.025)
>>> model = kind_of(s).reading_model(s)
>>> truth = np.array([[0.1, -0.2, 0.004], [0.0, 0.0, 0.0]])
>>> R = model.readings(truth)
>>> R[1, 0] = np.nan  # a dropout
>>> found = locate(s, R)
>>> np.round(found.poses, 6).tolist(), found.identified.tolist(), found.hypotheses.tolist()
([[0.1, -0.2, 0.004], [0.0, 0.0, 0.0]], [True, True], [1, 1])
>>> bool(found.bound[0] == s.gamma_certified), bool(found.bound[1] > found.bound[0])
(True, True)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from planner.certificate.bound import certified_gamma, certify_probes
from planner.core.displacement import norm_values
from planner.core.pose import PoseSpace
from planner.errors import PlanError
from planner.estimation.estimate import ESTIMATORS, estimate_batch

__all__ = ["Located", "locate", "subset_bounds", "distinct_sets"]

# Up to this many probes a set of probes read packs into one int64 key.
_PACK_MAX = 62


@dataclass
class Located:
    """What :func:`locate` found, one entry per row of readings, as columns.

    Attributes
    ----------
    poses : numpy.ndarray, shape (n, dim)
        The displacement from the nominal pose in the part's units and the kind's
        coordinates (planar: ``x, y, theta``: rotate about the centroid by theta
        radians, then translate), in the symmetry image nearest the nominal rotation.
        Where no solution is consistent, the estimate that came closest.
    bound : numpy.ndarray, shape (n,)
        The certified bound on the pose error (weighted metric, modulo symmetry) of the
        probes the row read; ``inf`` where they do not bound the pose.
    consistent : numpy.ndarray of bool, shape (n,)
        Some pose explains every reading within eps.
    identified : numpy.ndarray of bool, shape (n,)
        Consistent, with exactly one hypothesis.
    hypotheses : numpy.ndarray of int, shape (n,)
        Clusters of consistent solutions (0 when none is consistent).
    part : numpy.ndarray of object, shape (n,)
        The part's name, for catalogues; None otherwise.
    coordinates : tuple of str
        The names of the pose columns.

    Examples
    --------
    >>> r = Located(np.zeros((1, 3)), np.ones(1), np.ones(1, bool), np.ones(1, bool),
    ...             np.ones(1, int), np.full(1, None, object), ("x", "y", "theta"))
    >>> len(r), r.columns()["theta"].tolist(), sorted(r.columns())[:3]
    (1, [0.0], ['bound', 'consistent', 'hypotheses'])
    """

    poses: np.ndarray
    bound: np.ndarray
    consistent: np.ndarray
    identified: np.ndarray
    hypotheses: np.ndarray
    part: np.ndarray
    coordinates: tuple[str, ...] = field(default=("x", "y", "theta"))

    def __len__(self) -> int:
        return len(self.poses)

    @classmethod
    def concatenate(cls, results: list[Located]) -> Located:
        """The rows of several results, in order (one result per chunk of readings).

        Examples
        --------
        >>> one = Located(np.zeros((1, 3)), np.ones(1), np.ones(1, bool), np.ones(1, bool),
        ...               np.ones(1, int), np.full(1, None, object))
        >>> both = Located.concatenate([one, one])
        >>> len(both), both.hypotheses.tolist()
        (2, [1, 1])
        """
        if not results:
            raise ValueError("no results to concatenate")
        fields = ("poses", "bound", "consistent", "identified", "hypotheses", "part")
        joined = {f: np.concatenate([getattr(r, f) for r in results]) for f in fields}
        return cls(**joined, coordinates=results[0].coordinates)

    def columns(self) -> dict[str, np.ndarray]:
        """The result as named columns, in the order ``probe locate`` writes them."""
        out = {name: self.poses[:, i] for i, name in enumerate(self.coordinates)}
        out.update(
            bound=self.bound,
            consistent=self.consistent,
            identified=self.identified,
            hypotheses=self.hypotheses,
            part=self.part,
        )
        return out


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles into [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def _turn_planar(poses: np.ndarray, angle: float) -> np.ndarray:
    # A turn about the vertical through the centroid adds to theta.
    out = np.array(poses, float, copy=True)
    out[..., 2] = _wrap(out[..., 2] + angle)
    return out


def _diff_planar(d: np.ndarray) -> np.ndarray:
    d = np.array(d, float, copy=True)
    d[..., 2] = _wrap(d[..., 2])
    return d


def _turn_spatial(poses: np.ndarray, angle: float) -> np.ndarray:
    out = np.array(poses, float, copy=True).reshape(-1, 6)
    if angle:
        turn = Rotation.from_rotvec([0.0, 0.0, angle])
        out[:, 3:] = (Rotation.from_rotvec(out[:, 3:]) * turn).as_rotvec()
    return out.reshape(np.shape(poses))


#: Per pose space: turn a pose about the vertical axis through the centroid by an angle
#: (the symmetry's action), and reduce a difference of poses to its nearest
#: representative (planar angles are 2 pi periodic; rotation vectors are compared as is).
_SYMMETRY: dict[str, tuple[Callable, Callable]] = {
    "planar": (_turn_planar, _diff_planar),
    "spatial": (_turn_spatial, lambda d: d),
}


@dataclass(frozen=True)
class _Folding:
    """Poses modulo the part's symmetry of order ``n`` in one pose space."""

    space: PoseSpace
    n: int
    radius: float
    norm: str

    def images(self, poses: np.ndarray) -> np.ndarray:
        """(n, P, dim): each pose turned by ``2 pi k / n``, k = 0..n-1."""
        turn, _ = _SYMMETRY[self.space.name]
        return np.stack([turn(poses, 2.0 * math.pi * k / self.n) for k in range(self.n)])

    def canonical(self, poses: np.ndarray) -> np.ndarray:
        """Each pose's image with the smallest rotation (theta in [-pi/n, pi/n) planar)."""
        imgs = self.images(poses)
        rot = norm_values(imgs[..., self.space.rotations], "2")
        best = np.argmin(rot, axis=0)
        return imgs[best, np.arange(imgs.shape[1])]

    def pairwise(self, a: np.ndarray) -> np.ndarray:
        """(C, K, K): the weighted distance between every two of each row's K poses
        (``a``: (C, K, dim)), modulo the symmetry."""
        _, diff = _SYMMETRY[self.space.name]
        w = self.space.scale(self.radius)
        imgs = self.images(a)  # (n, C, K, dim)
        d = diff(a[None, :, :, None, :] - imgs[:, :, None, :, :]) * w
        return norm_values(d, self.norm).min(axis=0)


class _Shifted:
    """A reading model about a seed: ``readings(o) = model.readings(seed + o)``, so the
    estimator's ball about its nominal pose is the ball about the seed."""

    def __init__(self, model, seed: np.ndarray, space: PoseSpace) -> None:
        self.model = model
        self.seed = np.asarray(seed, float)
        self.part = model.part
        self.dim = space.dim
        # The reach screen bounds |p - s| about the centroid: move the starts by minus
        # the seed's translation (the translations are the coordinates before the turns).
        n_t = space.rotations.start
        self.starts = np.asarray(model.starts, float) - self.seed[:n_t]

    def __len__(self) -> int:
        return len(self.model)

    def readings(self, o) -> np.ndarray:
        return self.model.readings(np.asarray(o, float) + self.seed)

    def weighted_jacobian(self, o) -> np.ndarray:
        return self.model.weighted_jacobian(np.asarray(o, float) + self.seed)


def distinct_sets(used: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of a (B, k) bool array and each row's index among them.

    Examples
    --------
    >>> sets, inverse = distinct_sets(np.array([[1, 0], [1, 1], [1, 0]], bool))
    >>> sets.astype(int).tolist(), inverse.tolist()
    ([[1, 0], [1, 1]], [0, 1, 0])
    """
    used = np.asarray(used, bool)
    B, k = used.shape
    if B and used.all():  # the common case: every probe read
        return used[:1].copy(), np.zeros(B, np.intp)
    if k > _PACK_MAX:
        sets, inverse = np.unique(used, axis=0, return_inverse=True)
        return sets, inverse.reshape(-1)
    keys = used.astype(np.int64) @ (np.int64(1) << np.arange(k, dtype=np.int64))
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return used[first], inverse.reshape(-1)


def subset_bounds(plan, sets: np.ndarray, dim: int, sigma: float | None = None) -> np.ndarray:
    """The finite-sigma certificate of each set of a plan's probes read.

    The full set has the plan's ``gamma_certified``; a strict subset the per-probe bound
    of its probes (:func:`planner.certificate.bound.certified_gamma` on the plan's
    gradients and the drift of the probes read, as
    :func:`planner.certificate.bound.certified_for_subsets`; for plans whose
    certificate keeps no drift, conveyor layouts, the certificate of the probes read,
    :func:`planner.certificate.bound.certify_probes`).

    Parameters
    ----------
    plan : Plan
    sets : (M, k) bool array
    dim : int
        Pose coordinates: fewer probes read bound nothing.
    sigma : float, optional
        The ball the certificate holds in (default: the plan's ``sigma``; a plan with a
        prior gives its ``sigma_local``).

    Returns
    -------
    (M,) array
        ``inf`` where the set does not bound the pose or the plan has no certificate.

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> sets = np.ones((3, s.count), bool)
    >>> sets[1, 0] = False
    >>> sets[2, 2:] = False  # two probes read
    >>> b = subset_bounds(s, sets, 3)
    >>> bool(b[0] == s.gamma_certified), bool(b[1] >= b[0]), float(b[2])
    (True, True, inf)
    """
    sets = np.asarray(sets, bool).reshape(-1, len(plan.probes))
    sigma = plan.sigma if sigma is None else float(sigma)
    out = np.full(len(sets), math.inf)
    full = plan.gamma_certified if plan.certified else None
    drift = getattr(getattr(plan, "certificate", None), "drift", None)
    G = None
    # A global plan's proof holds for every beam read, a miss included, and only then.
    whole = bool(getattr(plan, "needs_every_beam", False))
    for j, mask in enumerate(sets):
        if full is None or mask.sum() < dim and not (whole and mask.all()):
            continue
        if mask.all():
            out[j] = full
        elif whole:
            continue
        elif drift is not None:
            if G is None:  # the planned coordinates' gradients, as the certificate's
                G = getattr(plan, "dof_gradients", None)
                G = plan.gradients if G is None else G
            out[j] = certified_gamma(G[mask], drift.subset(mask), plan.eps, sigma, plan.norm)
        else:
            P = [p for p, m in zip(plan.probes, mask, strict=True) if m]
            out[j] = certify_probes(
                plan.part, [p.start for p in P], [p.direction for p in P],
                [p.edge for p in P], plan.eps, sigma, plan.norm,
            )  # fmt: skip
    return out


def _seeds(plan, R: np.ndarray, dim: int) -> list[np.ndarray] | None:
    """The plan's seeds per row, checked (None: one seed per row, the nominal pose)."""
    fn = getattr(plan, "locate_seeds", None)
    if fn is None:
        return None
    seeds = fn(R)
    if len(seeds) != len(R):
        raise PlanError(f"locate_seeds gave {len(seeds)} seed sets for {len(R)} rows")
    out = []
    for i, s in enumerate(seeds):
        s = np.asarray(s, float).reshape(-1, dim)
        if not np.isfinite(s).all():
            raise PlanError(f"locate_seeds: row {i + 1} has a seed that is not finite")
        out.append(s)
    return out


def _solve(model, R, eps, norm, method, sigma, seeds, space):
    """Every (row, seed) solution: rows (P,), poses (P, dim), consistent (P,), worst (P,)."""
    counts = np.array([len(s) for s in seeds], np.intp)
    rows = np.repeat(np.arange(len(R)), counts)
    P = int(counts.sum())
    poses = np.zeros((P, space.dim))
    ok = np.zeros(P, bool)
    worst = np.full(P, np.inf)
    if P == 0:
        return rows, poses, ok, worst
    flat = np.concatenate(seeds)
    unique, inverse = np.unique(flat, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable")
    bounds = np.searchsorted(inverse[order], np.arange(len(unique) + 1))
    for j, seed in enumerate(unique):
        sel = order[bounds[j] : bounds[j + 1]]
        m = _Shifted(model, seed, space) if seed.any() else model
        est = estimate_batch(m, R[rows[sel]], eps, norm, method, sigma=sigma, gamma=False)
        poses[sel] = est.poses + seed
        ok[sel] = est.consistent
        worst[sel] = np.where(np.isnan(est.max_residual), np.inf, est.max_residual)
    return rows, poses, ok, worst


# Rows of solutions clustered at once: at most this many pose pairs per block.
_PAIRS_PER_BLOCK = 1 << 20


def _hypotheses(rows, sols, ok, worst, B: int, radius: np.ndarray, folding: _Folding):
    """Per row: the pose reported, whether any solution is consistent, and how many
    clusters the consistent ones form (single linkage within ``radius`` of the row,
    modulo the symmetry), vectorized over rows padded to the most seeds of a row."""
    dim = sols.shape[1]
    starts = np.searchsorted(rows, np.arange(B + 1))
    K = int(np.diff(starts).max(initial=0))
    poses = np.zeros((B, dim))
    consistent = np.zeros(B, bool)
    hypotheses = np.zeros(B, np.int64)
    if K == 0:
        return poses, consistent, hypotheses
    slot = np.arange(len(rows)) - starts[rows]
    pad = np.zeros((B, K, dim))
    good = np.zeros((B, K), bool)
    score = np.full((B, K), np.inf)
    pad[rows, slot] = sols
    good[rows, slot] = ok
    # Consistent solutions first, then the closest fit: the pose a row reports.
    score[rows, slot] = np.where(ok, worst, np.inf)
    fallback = np.full((B, K), np.inf)
    fallback[rows, slot] = np.where(np.isnan(worst), np.inf, worst)
    best = np.where(good.any(axis=1), np.argmin(score, axis=1), np.argmin(fallback, axis=1))
    poses = pad[np.arange(B), best]  # a row without seeds keeps the zero pose
    consistent = good.any(axis=1)
    step = max(1, _PAIRS_PER_BLOCK // (K * K * folding.n))
    for lo in range(0, B, step):
        hi = min(B, lo + step)
        g = good[lo:hi]
        near = folding.pairwise(pad[lo:hi]) <= radius[lo:hi, None, None]
        near &= g[:, :, None] & g[:, None, :]
        label = np.where(g, np.arange(K)[None, :], K)
        for _ in range(K):  # the smallest label spreads along links until stable
            new = np.where(near, label[:, None, :], K).min(axis=2)
            new = np.where(g, np.minimum(new, label), K)
            if (new == label).all():
                break
            label = new
        roots = g & (label == np.arange(K)[None, :])
        hypotheses[lo:hi] = roots.sum(axis=1)
    return poses, consistent, hypotheses


def locate(plan, readings, method: str = "consistent") -> Located:
    """Poses from rows of readings, for a plan of any kind, with their certified bounds.

    Parameters
    ----------
    plan : Plan
        A planar strategy (lines and arcs), a spatial one, a conveyor layout, or any plan
        with the optional ``symmetry``, ``sigma_local``, ``locate_seeds`` and ``parts``
        (module docstring).
    readings : array_like, shape (n, k)
        One column per probe of the plan, in its order. NaN: missing (the bound is that
        of the probes read). ``+inf``: the beam saw nothing, inconsistent unless the
        model's ray misses the part at the estimate too.
    method : str
        The estimator (:data:`planner.estimation.estimate.ESTIMATORS`).

    Returns
    -------
    Located
        Poses, bounds, ``consistent``, ``identified``, ``hypotheses`` and ``part`` per
        row.

    Raises
    ------
    PlanError
        Readings of the wrong width, an unknown method, a bad ``symmetry`` or
        ``sigma_local``, or seeds that do not match the rows.

    Examples
    --------
    A rectangle's plan; the second row's first beam saw nothing (inconsistent), the
    third lost two readings (too few left to bound the pose):

    >>> from planner import Part, plan
    >>> from planner.kinds import kind_of
    >>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)
    >>> R = kind_of(s).reading_model(s).readings(np.array([[0.2, 0.1, 0.003]] * 3))
    >>> R[1, 0] = np.inf
    >>> R[2, :2] = np.nan
    >>> found = locate(s, R)
    >>> np.round(found.poses[0], 9).tolist(), found.consistent.tolist()
    ([0.2, 0.1, 0.003], [True, False, False])
    >>> found.identified.tolist(), found.hypotheses.tolist(), float(found.bound[2]), found.part[0]
    ([True, False, False], [1, 0, 0], inf, None)
    """
    from planner.kinds import kind_of  # the kinds import every kind's planner

    if method not in ESTIMATORS:
        raise PlanError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {method!r}")
    kind = kind_of(plan)
    space = kind.pose
    model = kind.reading_model(plan)
    R = np.asarray(readings, float)
    if R.ndim == 1:
        R = R[None, :]
    if R.ndim != 2 or R.shape[1] != len(model):
        raise PlanError(f"{R.shape[-1]} readings per row for {len(model)} probes")
    symmetry = getattr(plan, "symmetry", 1)
    symmetry = 1 if symmetry is None else symmetry
    if isinstance(symmetry, bool) or not isinstance(symmetry, int | np.integer) or symmetry < 1:
        raise PlanError(f"symmetry must be a positive integer, got {symmetry!r}")
    sigma = getattr(plan, "sigma_local", None)
    sigma = plan.sigma if sigma is None else float(sigma)
    if not (math.isfinite(sigma) and sigma > 0):
        raise PlanError(f"sigma_local must be positive and finite, got {sigma}")
    B = len(R)
    radius = float(plan.part.radius)
    folding = _Folding(space, int(symmetry), radius, plan.norm)

    # Once per distinct set of probes read (the common case: one set, every probe).
    # A beam that saw nothing (inf) was read when the plan's proof counts misses.
    read = ~np.isnan(R) if getattr(plan, "needs_every_beam", False) else np.isfinite(R)
    sets, inverse = distinct_sets(read)
    bound = subset_bounds(plan, sets, space.dim, sigma)[inverse] if B else np.zeros(0)
    names = np.full(B, None, object)

    seeds = _seeds(plan, R, space.dim)
    if seeds is None:  # a local plan: one solution per row, from the nominal pose
        est = estimate_batch(model, R, plan.eps, plan.norm, method, sigma=sigma, gamma=False)
        poses = folding.canonical(est.poses) if symmetry > 1 else est.poses
        ok = est.consistent
        return Located(poses, bound, ok, ok.copy(), ok.astype(np.int64), names, space.coordinates)

    rows, sols, ok, worst = _solve(model, R, plan.eps, plan.norm, method, sigma, seeds, space)
    sols = folding.canonical(sols)
    # Two estimates of one pose lie within twice its bound of each other
    # (docs/theory/certificate.md#theory-locate-clusters).
    radius = 2.0 * np.where(np.isfinite(bound), bound, sigma)
    poses, consistent, hypotheses = _hypotheses(rows, sols, ok, worst, B, radius, folding)
    identified = consistent & (hypotheses == 1)
    return Located(poses, bound, consistent, identified, hypotheses, names, space.coordinates)
