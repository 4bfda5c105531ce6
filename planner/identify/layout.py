"""Planning a layout that identifies the pose: a lazy hitting set over far-apart pose
pairs, proven by the branch and bound.

Identifying is a hitting set, the thesis's own frame: every pair of poses farther apart
than ``sigma_local`` must be hit by a beam that separates it by more than 2 eps plus a
margin. The pairs are infinitely many, so they are generated lazily as the exact cover
generates its directions: sample poses from the prior, cover the sampled pairs the
current layout fails (minimum count by MILP, HiGHS, after the cover's presolve
:func:`planner.cover.exact._reduce`), add the sampled pairs the new layout still fails,
and once none is left, prove it (:func:`planner.identify.proof.prove`); a witness pair
it returns becomes samples too, and the loop repeats.

Derivation: docs/theory/identification.md#theory-identification-layout

Examples
--------
>>> hits = np.array([[1, 0, 1], [0, 1, 1], [1, 1, 0]], bool)  # pairs x beams
>>> hitting_set(hits).tolist()
[0, 1]
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree

from planner.cover.exact import _reduce
from planner.identify.beams import BIG, BeamEnclosure, BeamModel
from planner.identify.prior import PosePrior, pose_distance
from planner.identify.proof import FIRST_SIDE, Proof, prove

__all__ = ["hitting_set", "Layout", "plan_layout", "unseparated_pairs", "MARGIN"]

#: Extra separation a sampled pair needs beyond 2 eps, in units of 2 eps (room for the
#: proof's enclosures).
MARGIN = 1.0
# Poses sampled from the prior at the start, and around each witness.
_SAMPLES = 3000
_AROUND_WITNESS = 40
# Rounds of sampled pairs before each proof.
_SAMPLE_ROUNDS = 8
# Rows (pairs) above which the hitting set stays greedy.
_MILP_ROWS = 2500


def hitting_set(
    hits: np.ndarray, max_count: int | None = None, time_limit: float = 10.0
) -> np.ndarray | None:
    """The fewest columns (beams) hitting every row (pair) of a boolean matrix.

    Greedy with redundant columns dropped, then the MILP (HiGHS, after the cover's
    presolve drops dominated rows and columns) looks for a smaller one within
    ``time_limit``. None when no column hits some row or the cover found needs more
    than ``max_count`` columns.

    Examples
    --------
    >>> hits = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], bool)
    >>> hitting_set(hits).tolist(), hitting_set(hits, max_count=2)
    ([0, 1, 2], None)
    """
    hits = np.asarray(hits, bool)
    if len(hits) == 0:
        return np.zeros(0, int)
    if not hits.any(axis=1).all():
        return None
    chosen, left = [], np.ones(len(hits), bool)  # greedy, then drop what is redundant
    while left.any():
        j = int(np.argmax(hits[left].sum(axis=0)))
        chosen.append(j)
        left &= ~hits[:, j]
    for j in sorted(chosen, key=lambda j: hits[:, j].sum()):
        rest = [k for k in chosen if k != j]
        if rest and hits[:, rest].any(axis=1).all():
            chosen = rest
    best = np.sort(np.array(chosen, int))
    # The MILP may do better within its time (its presolve is quadratic in the rows).
    if len(best) > 2 and time_limit > 0 and len(hits) <= _MILP_ROWS:
        cols, rows = _reduce(hits.T, np.ones(hits.shape[1]))
        A = csr_matrix(hits[np.ix_(rows, cols)].astype(float))
        cons = [
            LinearConstraint(A, lb=np.ones(A.shape[0]), ub=np.inf),
            LinearConstraint(np.ones((1, len(cols))), lb=0, ub=len(best) - 1),
        ]
        res = milp(
            c=np.ones(len(cols)),
            constraints=cons,
            integrality=np.ones(len(cols)),
            bounds=Bounds(0, 1),
            options={"time_limit": time_limit, "disp": False},
        )
        if res.x is not None and res.status in (0, 1):
            better = np.sort(cols[res.x > 0.5])
            if len(better) < len(best) and hits[:, better].any(axis=1).all():
                best = better
    if max_count is not None and len(best) > max_count:
        return None
    return best


def unseparated_pairs(
    H: np.ndarray, poses: np.ndarray, threshold: float, sigma_local: float, radius: float,
    symmetry: int,
) -> np.ndarray:  # fmt: skip
    """Pairs (i < j) of poses farther apart than ``sigma_local`` whose readings ``H``
    (n, m) differ by at most ``threshold`` on every beam.

    Examples
    --------
    >>> H = np.array([[1.0, 2.0], [1.01, 2.0], [5.0, 2.0]])
    >>> poses = np.array([[0.0, 0, 0], [9.0, 0, 0], [0.1, 0, 0]])
    >>> unseparated_pairs(H, poses, 0.05, 1.0, 10.0, 1).tolist()
    [[0, 1]]
    """
    if H.shape[1] == 0:
        i, j = np.triu_indices(len(poses), 1)
        P = np.column_stack([i, j])
    else:
        P = cKDTree(np.where(np.isfinite(H), H, BIG)).query_pairs(
            threshold, p=np.inf, output_type="ndarray"
        )
    if len(P) == 0:
        return np.zeros((0, 2), int)
    far = pose_distance(poses[P[:, 0]], poses[P[:, 1]], radius, symmetry) > sigma_local
    return np.sort(P[far], axis=1)


@dataclass
class Layout:
    """A planned layout: the chosen beams, the proof, and the planning's record.

    Attributes
    ----------
    chosen : numpy.ndarray of int
        Indices of the chosen candidates.
    proof : Proof or None
        The last proof run (None if the hitting set failed first).
    unhittable : numpy.ndarray or None, shape (2, 3)
        A sampled pair no candidate (or no layout within the allowed count) separates.
    separation : float
        The smallest largest-reading-difference over the far-apart pairs sampled, in
        units of 2 eps, and ``separation_witness`` the pair attaining it.
    rounds : int
    elapsed_s : float

    Examples
    --------
    >>> Layout(np.array([3, 7]), None, None, 2.5, None, 1, 0.1).chosen.tolist()
    [3, 7]
    """

    chosen: np.ndarray
    proof: Proof | None
    unhittable: np.ndarray | None
    separation: float
    separation_witness: np.ndarray | None
    rounds: int
    elapsed_s: float


def _separation(H, poses, eps, sigma_local, R, symmetry):
    """Smallest over far-apart sampled pairs of the largest reading difference, / 2 eps:
    each pose's nearest far-apart neighbours in reading space (infinity norm)."""
    Hf = np.where(np.isfinite(H), H, BIG)
    tree = cKDTree(Hf)
    k = min(len(poses), 24)
    d, j = tree.query(Hf, k=k, p=np.inf)
    i = np.repeat(np.arange(len(poses)), k)
    d, j = d.ravel(), j.ravel()
    far = pose_distance(poses[i], poses[j], R, symmetry) > sigma_local
    if not far.any():
        return math.inf, None
    best = int(np.flatnonzero(far)[np.argmin(d[far])])
    return float(d[best]) / (2 * eps), np.stack([poses[i[best]], poses[j[best]]])


def plan_layout(
    part,
    prior: PosePrior,
    starts: np.ndarray,
    dirs: np.ndarray,
    symmetry: int,
    eps: float,
    sigma_local: float,
    *,
    deviation: float = 0.0,
    max_beams: int | None = None,
    seed: int = 0,
    rounds: int = 12,
    time_limit: float = 60.0,
    progress=None,
) -> Layout:
    """Choose candidate beams that identify the pose over the prior, lazily.

    Parameters
    ----------
    part : Part
    prior : PosePrior
    starts, dirs : numpy.ndarray, shape (C, 2)
        The candidate beams (:func:`planner.identify.beams.beam_candidates`).
    symmetry : int
    eps, sigma_local : float
    deviation : float
        The symmetry's deviation (widens the proof's enclosures).
    max_beams : int, optional
        The most beams allowed.
    seed : int
        All sampling comes from one RNG seeded here.
    rounds : int
        Proof rounds at most.
    time_limit : float
        Seconds for the whole search (each proof gets what is left).
    progress : callable, optional
        Called with one line per round.

    Returns
    -------
    Layout

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.identify.beams import beam_candidates
    >>> part = Part.builtin("l-bracket")
    >>> s, d = beam_candidates(part, 1.0, 12, 7)
    >>> lay = plan_layout(part, PosePrior(20.0, 1.0), s, d, 1, 0.025, 6.0)
    >>> lay.proof.identifies, len(lay.chosen) <= 6
    (True, True)
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    R = float(part.radius)
    model = BeamModel(part, starts, dirs)
    poses = prior.sample(rng, _SAMPLES, symmetry)
    H = model.readings(poses)
    # A sampled pair must differ by more than 2 eps plus what the proof's first boxes
    # blur a reading by (twice their rho), so the proof can close near its first level.
    side = FIRST_SIDE * sigma_local
    rho0 = BeamEnclosure(part, starts[:1], dirs[:1], deviation).rho(
        np.array([side / 2, side / 2, side / (2 * R)])
    )
    need = 2.0 * eps * (1.0 + MARGIN) + 2.0 * rho0
    # Elements: far-apart sampled pairs, first a random set of them.
    a, b = rng.integers(0, len(poses), (2, 4000))
    E = np.sort(np.column_stack([a, b]), axis=1)
    E = E[pose_distance(poses[E[:, 0]], poses[E[:, 1]], R, symmetry) > sigma_local]
    chosen = np.zeros(0, int)
    proof = None
    sampled = 0
    for rnd in range(1, 200):
        with np.errstate(invalid="ignore"):
            hits = np.abs(H[E[:, 0]] - H[E[:, 1]]) > need
        hits &= ~(np.isinf(H[E[:, 0]]) & np.isinf(H[E[:, 1]]))
        dead = ~hits.any(axis=1)
        if dead.any():
            k = int(np.flatnonzero(dead)[0])
            return Layout(chosen, proof, poses[E[k]], 0.0, poses[E[k]],
                          rnd, time.perf_counter() - t0)  # fmt: skip
        chosen = hitting_set(hits, max_beams, time_limit=2.0)
        if chosen is None:
            # The closest pair no allowed layout separates: the least separable sampled.
            k = int(np.argmin(hits.sum(axis=1)))
            return Layout(np.zeros(0, int), proof, poses[E[k]], math.nan, poses[E[k]],
                          rnd, time.perf_counter() - t0)  # fmt: skip
        new = unseparated_pairs(H[:, chosen], poses, need, sigma_local, R, symmetry)
        sampled += 1
        spent = time.perf_counter() - t0 > 0.5 * time_limit  # leave the proof its half
        if len(new) and sampled < _SAMPLE_ROUNDS and not spent:
            E = np.unique(np.vstack([E, new]), axis=0)
            continue
        sampled = 0
        left = time_limit - (time.perf_counter() - t0)
        proof = prove(part, starts[chosen], dirs[chosen], prior, symmetry, eps, sigma_local,
                      deviation=deviation, time_limit=max(left, 1.0))  # fmt: skip
        if progress is not None:
            progress(f"round {rnd}: {len(chosen)} beams; {proof.note}")
        if proof.identifies or proof.witness is None or rnd >= rounds or left <= 0:
            break
        # The witness (or closest unresolved pair) and poses around it become samples.
        around = np.vstack([proof.witness, *[
            w + rng.normal(0, 1, (_AROUND_WITNESS, 3)) * [sigma_local / 4, sigma_local / 4,
                                                          sigma_local / (4 * R)]
            for w in proof.witness]])  # fmt: skip
        base = len(poses)
        poses = np.vstack([poses, around])
        H = np.vstack([H, model.readings(around)])
        new = unseparated_pairs(H[:, chosen], poses, need, sigma_local, R, symmetry)
        new = new[new.max(axis=1) >= base]
        E = np.unique(np.vstack([E, new, [[base, base + 1]]]), axis=0)
    sep, sep_w = _separation(H[:, chosen], poses, eps, sigma_local, R, symmetry)
    return Layout(chosen, proof, None, sep, sep_w, rnd, time.perf_counter() - t0)
