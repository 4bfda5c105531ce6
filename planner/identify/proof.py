"""The proof that a layout of world-fixed beams identifies the pose, or a witness that
it does not: a branch and bound over pairs of boxes of poses.

The prior (modulo the part's symmetry) is tiled into boxes over (x, y, theta); each
box gets an interval per beam holding its reading over the box
(:class:`planner.identify.beams.BeamEnclosure`). A pair of boxes is *settled* when
every pose of one is within ``sigma_local`` of every pose of the other (weighted
2-norm, theta modulo 2 pi / n), or some beam's intervals are more than 2 eps apart (no
pose of one can read within 2 eps of a pose of the other there). Unsettled pairs are
split into their children's pairs, level by level. Boxes are never compared all
against all: they are indexed by their intervals' centres in a k-d tree (infinity
norm, radius from the intervals' half-widths), so a box meets only the boxes whose
intervals come near its own. The proof ends when every pair is settled
(``identifies``), when two box centres far apart read within 2 eps on every beam
exactly (a witness: the layout cannot tell them apart), or at the resolution limit
(not proven; the closest unresolved pair is reported).

Derivation: docs/theory/identification.md#theory-identification-proof

Examples
--------
One beam across a rectangle cannot tell its poses apart:

>>> from planner.planar.part import Part
>>> from planner.identify.prior import PosePrior
>>> rect = Part.builtin("rectangle")
>>> proof = prove(rect, [[-60.0, 12.5]], [[1.0, 0.0]], PosePrior(None, 1.0), 2, 0.025, 5.0)
>>> proof.identifies, proof.witness is not None
(False, True)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from planner.identify.beams import BIG, BeamEnclosure, BeamModel
from planner.identify.prior import PosePrior, pose_distance, wrap_angle

__all__ = ["Proof", "prove"]

#: Box side at the first level, as a fraction of sigma_local (weighted units): small
#: enough that neighbouring boxes are settled by distance at once.
FIRST_SIDE = 0.25
#: Levels of halving after the first.
MAX_LEVELS = 6
#: Candidate pairs beyond which the proof stops at the resolution limit.
MAX_PAIRS = 2_000_000
# Unrecorded pairs are more than this many 2 eps apart on some beam (query radius).
_QUERY_MARGIN = 2.0
# Boxes up to which candidate pairs are found by comparing every pair directly.
_DIRECT = 6000


@dataclass
class Proof:
    """What the branch and bound found.

    Attributes
    ----------
    identifies : bool
        Every pair of poses of the prior reading within 2 eps on every beam is within
        ``sigma_local`` (modulo the symmetry): proven.
    witness : numpy.ndarray or None, shape (2, 3)
        Two poses farther apart than ``sigma_local`` whose exact readings agree within
        2 eps on every beam (the layout cannot tell them apart), or at the resolution
        limit the closest unresolved pair (then ``exact_witness`` is False).
    exact_witness : bool
        The witness's readings were checked exactly to agree within 2 eps.
    witness_gap : float
        The witness's largest reading difference, in units of 2 eps.
    separation_lower : float
        A proven lower bound, in units of 2 eps, on the largest reading difference of
        every pair of poses farther apart than ``sigma_local`` (meaningful when
        ``identifies``).
    boxes, pairs, levels : int
        Boxes enclosed, pairs examined, levels refined.
    elapsed_s : float
    note : str
        One line: what was proven, or why not.

    Examples
    --------
    >>> p = Proof(True, None, False, math.nan, 2.0, 8, 3, 0, 0.1, "proven")
    >>> p.identifies, p.to_dict()["separation_lower"]
    (True, 2.0)
    """

    identifies: bool
    witness: np.ndarray | None
    exact_witness: bool
    witness_gap: float
    separation_lower: float
    boxes: int
    pairs: int
    levels: int
    elapsed_s: float
    note: str
    stats: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """A JSON-ready summary (the plan's ``proof`` object).

        Examples
        --------
        >>> Proof(True, None, False, math.nan, 2.0, 8, 3, 0, 0.1, "proven").to_dict()["boxes"]
        8
        """
        return {
            "identifies": self.identifies,
            "boxes": self.boxes,
            "pairs": self.pairs,
            "levels": self.levels,
            "separation_lower": self.separation_lower
            if math.isfinite(self.separation_lower)
            else None,
            "elapsed_s": self.elapsed_s,
            "note": self.note,
        }


def _initial_boxes(prior: PosePrior, symmetry: int, radius: float, side: float):
    lo, hi = prior.theta_domain(symmetry)
    W = prior.window
    nt = max(1, math.ceil(radius * (hi - lo) / side))
    nx = max(1, math.ceil(2.0 * W / side))
    h = np.array([W / nx, W / nx, (hi - lo) / (2 * nt)])
    xs = -W + (2 * np.arange(nx) + 1) * h[0]
    ts = lo + (2 * np.arange(nt) + 1) * h[2]
    X, Y, T = np.meshgrid(xs, xs, ts, indexing="ij")
    C = np.column_stack([X.ravel(), Y.ravel(), T.ravel()])
    return _in_window(C, h, W), h


def _in_window(C: np.ndarray, h: np.ndarray, W: float) -> np.ndarray:
    """The boxes that meet the disc of radius W (their nearest xy point within it)."""
    gap = np.maximum(np.abs(C[:, :2]) - h[:2], 0.0)
    return C[np.hypot(gap[:, 0], gap[:, 1]) <= W]


def _finite(a: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(a), a, BIG)


def _candidate_pairs(
    lo: np.ndarray, hi: np.ndarray, eps: float, most: int, rng: np.random.Generator
) -> tuple[np.ndarray, bool]:
    """Index pairs (i < j) of boxes whose intervals might be within 2 eps on every beam,
    and possibly more (every pair that is not returned is more than
    ``2 eps (1 + _QUERY_MARGIN)`` apart on some beam). Beyond ``most`` candidates, a
    random ``most`` of them and True (the proof cannot go on, but may find a witness).

    Only the beams whose intervals are finite in nearly every box are indexed (a pair
    left out is separated on one of them, which is enough); the few boxes with an
    unbounded interval there are compared with every box directly, on every beam."""
    K = len(lo)
    if K < 2:
        return np.zeros((0, 2), int), False
    finite = np.isfinite(lo) & np.isfinite(hi)
    dims = np.flatnonzero(finite.mean(axis=0) >= 0.95)
    if len(dims) == 0:
        dims = np.arange(lo.shape[1])
    flo, fhi = _finite(lo), _finite(hi)
    mid, half = (flo + fhi) / 2.0, (fhi - flo) / 2.0
    reach = 2.0 * eps * (1.0 + _QUERY_MARGIN)
    wmax = half[:, dims].max(axis=1)
    bounded = finite[:, dims].all(axis=1)
    cap = float(np.quantile(wmax[bounded], 0.9)) if bounded.any() else 0.0
    narrow = np.flatnonzero(bounded & (wmax <= cap))
    if K <= _DIRECT:  # few boxes: every pair on every beam, exactly (no tree radius)
        narrow = np.zeros(0, int)
    wide = np.setdiff1d(np.arange(K), narrow)
    out = []
    total, overflow = 0, False
    if len(narrow):
        tree = cKDTree(mid[narrow][:, dims])
        # The narrow ones against each other, each query with its own radius.
        for start in range(0, len(narrow), 20000):
            idx = narrow[start : start + 20000]
            found = tree.query_ball_point(
                mid[idx][:, dims], r=wmax[idx] + cap + reach, p=np.inf, return_sorted=False
            )
            lens = np.fromiter((len(f) for f in found), int, len(found))
            total += int(lens.sum())
            if lens.sum() == 0:
                continue
            if total > 4 * most:  # too many to settle: keep a sample for a witness
                overflow = True
                break
            a = np.repeat(idx, lens)
            b = narrow[np.concatenate([np.asarray(f, int) for f in found if len(f)])]
            out.append(np.column_stack([a, b]))
    # The wide ones (or all) against every box, directly on every beam.
    for start in range(0, len(wide) if not overflow else 0, 64):
        w = wide[start : start + 64]
        with np.errstate(invalid="ignore"):
            g = np.maximum(lo[None] - hi[w][:, None], lo[w][:, None] - hi[None])
        close = ~(np.where(np.isnan(g), -np.inf, g) > reach).any(axis=2)
        a, b = np.nonzero(close)
        total += len(a)
        if total > 4 * most:
            overflow = True
            break
        out.append(np.column_stack([w[a], b]))
    if not out:
        return np.zeros((0, 2), int), overflow
    P = np.vstack(out)
    P = np.sort(P, axis=1)
    P = P[P[:, 0] != P[:, 1]]
    if len(P) > most:
        overflow = True
        P = P[rng.choice(len(P), most, replace=False)]
    return np.unique(P, axis=0), overflow


def _sup_distance(Ca, Cb, h, radius, period):
    """Largest weighted distance between a pose of box a and one of box b (same h)."""
    dx = np.abs(Ca[:, 0] - Cb[:, 0]) + 2 * h[0]
    dy = np.abs(Ca[:, 1] - Cb[:, 1]) + 2 * h[1]
    dt = np.minimum(np.abs(wrap_angle(Ca[:, 2] - Cb[:, 2], period)) + 2 * h[2], period / 2)
    return np.sqrt(dx * dx + dy * dy + (radius * dt) ** 2)


def _gaps(lo, hi, P):
    """Per pair, the largest gap between the two boxes' intervals over the beams."""
    a, b = P[:, 0], P[:, 1]
    with np.errstate(invalid="ignore"):
        g = np.maximum(lo[a] - hi[b], lo[b] - hi[a])
    return np.where(np.isnan(g), -np.inf, g).max(axis=1)


def _children(C: np.ndarray, h: np.ndarray):
    signs = np.array([[sx, sy, st] for sx in (-1, 1) for sy in (-1, 1) for st in (-1, 1)])
    h2 = h / 2.0
    kids = (C[:, None, :] + signs[None] * h2).reshape(-1, 3)
    parent = np.repeat(np.arange(len(C)), 8)
    return kids, parent, h2


def prove(
    part,
    starts,
    directions,
    prior: PosePrior,
    symmetry: int,
    eps: float,
    sigma_local: float,
    *,
    deviation: float = 0.0,
    near: float | None = None,
    max_levels: int = MAX_LEVELS,
    max_pairs: int = MAX_PAIRS,
    time_limit: float = 120.0,
) -> Proof:
    """Prove that the beams identify the pose over the prior, or find why not.

    Parameters
    ----------
    part : Part
    starts, directions : array_like, shape (m, 2)
        The beams, fixed in the world.
    prior : PosePrior
    symmetry : int
        The part's rotational symmetry order n (poses compared modulo 2 pi / n).
    eps : float
        Reading error bound.
    sigma_local : float
        Poses within this weighted distance count as the same pose.
    deviation : float
        The symmetry's deviation (:func:`planner.identify.symmetry.symmetry_order`):
        every enclosure is widened by it.
    near : float, optional
        Pairs of poses within this distance are settled without separating them
        (default ``sigma_local``). A smaller ``near`` is sound only when something else
        bounds the pairs within it: the tiles of :mod:`planner.identify.tiles`, whose
        ``d0`` it is. Boxes start at ``near / 4``.
    max_levels, max_pairs, time_limit
        The resolution limit.

    Returns
    -------
    Proof

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> p = prove(Part.builtin("rectangle"), [[-60.0, 12.5], [20.0, -60.0]],
    ...           [[1.0, 0.0], [0.0, 1.0]], PosePrior(None, 1.0), 2, 0.025, 5.0)
    >>> p.identifies, p.exact_witness, p.witness_gap <= 1.0
    (False, True, True)
    """
    t0 = time.perf_counter()
    near = float(sigma_local if near is None else near)
    starts = np.asarray(starts, float).reshape(-1, 2)
    dirs = np.asarray(directions, float).reshape(-1, 2)
    R = float(part.radius)
    period = 2.0 * math.pi / symmetry
    enc = BeamEnclosure(part, starts, dirs, extra=deviation)
    model = BeamModel(part, starts, dirs)
    C, h = _initial_boxes(prior, symmetry, R, FIRST_SIDE * near)
    lo, hi = enc.enclose(C, h)
    n_boxes, n_pairs, level = len(C), 0, 0
    sep_lower = math.inf
    best_gap, best_pair = math.inf, None
    rng = np.random.default_rng(0)
    while True:
        P, overflow = _candidate_pairs(lo, hi, eps, max_pairs, rng)
        n_pairs += len(P)
        if len(P):
            close = _sup_distance(C[P[:, 0]], C[P[:, 1]], h, R, period) <= near
            gaps = _gaps(lo, hi, P)
            separated = gaps > 2.0 * eps
            far_sep = separated & ~close
            if far_sep.any():
                sep_lower = min(sep_lower, float(gaps[far_sep].min()) / (2.0 * eps))
            P = P[~close & ~separated]
        if len(P) == 0 and not overflow:
            elapsed = time.perf_counter() - t0
            lower = min(sep_lower, 1.0 + _QUERY_MARGIN)
            return Proof(
                True, None, False, math.nan, lower, n_boxes, n_pairs, level, elapsed,
                f"proven: every pair of poses farther apart than {near:g} "
                f"{part.units} differs by more than 2 eps on some beam "
                f"({n_boxes} boxes, {level} levels, {elapsed:.1f} s)",
            )  # fmt: skip
        # Exact readings at the unsettled pairs' centres: a witness ends the proof.
        used = np.unique(P)
        exact = np.full((len(C), len(starts)), np.nan)
        exact[used] = model.readings(C[used])
        with np.errstate(invalid="ignore"):
            diff = np.abs(exact[P[:, 0]] - exact[P[:, 1]])
        diff = np.where(np.isnan(diff), 0.0, diff).max(axis=1) / (2.0 * eps)  # inf - inf: 0
        dist = pose_distance(C[P[:, 0]], C[P[:, 1]], R, symmetry)
        far = dist > near
        if far.any():
            k = int(np.flatnonzero(far)[np.argmin(diff[far])])
            if diff[k] < best_gap:
                best_gap, best_pair = float(diff[k]), C[P[k]].copy()
            if diff[k] <= 1.0:
                elapsed = time.perf_counter() - t0
                return Proof(
                    False, C[P[k]].copy(), True, float(diff[k]), math.nan, n_boxes, n_pairs,
                    level, elapsed,
                    f"not identified: poses {_pose_text(C[P[k, 0]])} and "
                    f"{_pose_text(C[P[k, 1]])} read within 2 eps on every beam",
                )  # fmt: skip
        over_time = time.perf_counter() - t0 > time_limit
        if level >= max_levels or overflow or over_time:
            elapsed = time.perf_counter() - t0
            why = "time limit" if over_time else "resolution limit"
            return Proof(
                False, best_pair, False, best_gap, math.nan, n_boxes, n_pairs, level, elapsed,
                f"not proven ({why}: {len(P)} pairs of boxes unresolved after {level} "
                f"levels); closest pair found {best_gap:.3g} x 2 eps apart",
            )  # fmt: skip
        # Split the boxes of unsettled pairs; children keep their parents' bounds too.
        kids, parent, h = _children(C[used], h)
        gap = np.maximum(np.abs(kids[:, :2]) - h[:2], 0.0)
        inside = np.hypot(gap[:, 0], gap[:, 1]) <= prior.window
        kids, parent = kids[inside], parent[inside]
        klo, khi = enc.enclose(kids, h)
        plo, phi = lo[used][parent], hi[used][parent]
        C, lo, hi = kids, np.maximum(klo, plo), np.minimum(khi, phi)
        n_boxes += len(C)
        level += 1


def _pose_text(p) -> str:
    return f"(x {p[0]:.3f}, y {p[1]:.3f}, theta {math.degrees(p[2]):.2f} deg)"
