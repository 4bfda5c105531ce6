"""Tiles of the prior: pose balls in which the finite-sigma certificate bounds every
consistent pair, so that the proof only has to separate far-apart poses.

The prior (modulo the symmetry) is covered by balls of weighted radius ``rho`` around
the centres of a grid over (x, y, theta), spaced so that every two poses within ``d0``
of each other lie together in one ball (``rho = d0 / 2`` plus the grid's covering
radius; theta periodic when the prior spans a whole period). In ball k each world-fixed
beam is a probe in the part's frame at the centre pose ``c_k`` (its start and direction
moved by ``c_k^-1``); a beam that misses there, or whose first hit may change feature
somewhere in the ball (:func:`planner.planar.validity.invalid_probes`), is left out
(fewer probes only loosen the bound). The rest are certified at the centre with
``sigma = rho`` by the planner's own per-probe certificate (the probes' drift,
:func:`planner.certificate.arc_drift.probe_drift`, and
:func:`planner.certificate.bound.certified_gamma`): ``Gamma_k`` bounds the distance
between any two poses of the ball whose exact readings agree within 2 eps on every beam
kept.

Derivation: docs/theory/identification.md#theory-identification-tiles

Examples
--------
>>> from planner.planar.part import Part
>>> from planner.identify.prior import PosePrior
>>> rect = Part.builtin("rectangle")
>>> t = tile_prior(PosePrior(None, 2.0), 2, rect.radius, 4.0)
>>> t.centres.shape[1], bool(t.rho > 2.0)
(3, True)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from planner.certificate.arc_drift import probe_drift
from planner.certificate.bound import certified_gamma
from planner.identify.beams import _part_frame
from planner.identify.prior import PosePrior
from planner.planar.probes import Probe, gradients
from planner.planar.validity import invalid_probes
from planner.raycast.polygon import PolygonCaster

__all__ = [
    "Tiles",
    "TileBound",
    "tile_prior",
    "tile_bound",
    "certify_tile",
    "certify_tiles",
    "add_beams_for_tiles",
]


@dataclass(frozen=True)
class Tiles:
    """Ball centres covering the prior and their radius.

    Attributes
    ----------
    centres : numpy.ndarray, shape (K, 3)
        Centre poses (x, y, theta).
    rho : float
        Ball radius (weighted 2-norm, part units).
    d0 : float
        Every two poses of the prior within ``d0`` lie together in some ball.

    Examples
    --------
    >>> t = Tiles(np.zeros((1, 3)), 1.0, 1.5)
    >>> len(t.centres), t.rho
    (1, 1.0)
    """

    centres: np.ndarray
    rho: float
    d0: float


def tile_prior(prior: PosePrior, symmetry: int, radius: float, d0: float, spacing=None) -> Tiles:
    """A grid of ball centres over the prior such that every pair of poses within ``d0``
    of each other lies in one ball of radius ``rho = d0 / 2 + r_cov``.

    The midpoint m of such a pair is within ``d0 / 2`` of both and within the covering
    radius ``r_cov`` (half the grid cell's weighted diagonal) of a centre, hence both
    poses within ``rho`` of it. Theta is gridded periodically when the prior's domain is
    a whole period (midpoints taken along the shorter arc), else over the domain.

    Parameters
    ----------
    prior : PosePrior
    symmetry : int
    radius : float
        The part radius R (weights theta).
    d0 : float
        The pair distance the tiles must settle.
    spacing : float, optional
        Weighted grid step (default ``d0 / 2``).

    Examples
    --------
    >>> t = tile_prior(PosePrior(None, 1.0), 1, 10.0, 2.0)
    >>> len(t.centres), round(t.rho, 4)
    (252, 1.8653)
    """
    s = d0 / 2.0 if spacing is None else float(spacing)
    lo, hi = prior.theta_domain(symmetry)
    periodic = math.isclose(hi - lo, prior.period(symmetry))
    span = radius * (hi - lo)
    if periodic:
        nt = max(1, math.ceil(span / s))
        st = (hi - lo) / nt
        ts = lo + (np.arange(nt) + 0.5) * st
    else:
        nt = max(1, math.ceil(span / s))
        st = (hi - lo) / nt
        ts = lo + (np.arange(nt) + 0.5) * st
    W = prior.window
    nx = max(1, math.ceil(2.0 * W / s))
    sx = 2.0 * W / nx
    xs = -W + (np.arange(nx) + 0.5) * sx
    r_cov = 0.5 * math.sqrt(2 * sx * sx + (radius * st) ** 2)
    X, Y, T = np.meshgrid(xs, xs, ts, indexing="ij")
    C = np.column_stack([X.ravel(), Y.ravel(), T.ravel()])
    # A midpoint lies in the disc; keep the cells that meet it.
    gap = np.maximum(np.abs(C[:, :2]) - sx / 2.0, 0.0)
    C = C[np.hypot(gap[:, 0], gap[:, 1]) <= W]
    return Tiles(C, d0 / 2.0 + r_cov, float(d0))


@dataclass(frozen=True, eq=False)
class _TileProbe(Probe):
    #: Index of the world beam it comes from.
    beam: int = -1


def _tile_probes(part, caster, starts, dirs, centre) -> list[Probe]:
    """The beams as probes in the part's frame at pose ``centre`` (misses left out)."""
    S, L = _part_frame(part, starts, dirs, centre[None])
    S, L = S[0], L[0]
    hits = caster.cast(S, L)
    out = []
    for i in np.flatnonzero(np.isfinite(hits.distance)):
        f = int(hits.feature[i])
        feat = part.boundary[f]
        contact = S[i] + hits.distance[i] * L[i]
        if feat.kind == "line":
            edges = np.flatnonzero(np.asarray(part.edge_feature) == f)
            # The edge of the feature the contact lies on.
            a = part.vertices[edges]
            t = part.tangents[edges]
            u = np.einsum("ij,ij->i", contact - a, t)
            e = int(edges[np.argmin(np.abs(u - np.clip(u, 0, part.edge_lengths[edges])))])
            normal = part.normals[e]
        else:
            normal = (contact - np.asarray(feat.center, float)) / feat.radius
            e = int(np.argmin(np.linalg.norm(part.vertices - contact, axis=1)))
        g = gradients(part, contact[None], L[i][None], normal[None])[0]
        out.append(_TileProbe(S[i].copy(), L[i].copy(), e, contact, normal, g, f, beam=int(i)))
    return out


def _valid_probes(part, caster, starts, dirs, centre, rho: float) -> list[Probe]:
    probes = _tile_probes(part, caster, starts, dirs, np.asarray(centre, float))
    bad = {i for i, _ in invalid_probes(part, probes, rho)}
    return [p for i, p in enumerate(probes) if i not in bad]


def _gamma(G, drift, eps: float, rho: float) -> float:
    return certified_gamma(G, drift, eps, rho, "2") if len(G) >= 3 else math.inf


def certify_tile(part, starts, dirs, centre, rho: float, eps: float, *, caster=None):
    """``Gamma_k`` of one ball: the per-probe certificate, at ``sigma = rho``, of the
    beams valid over the ball at centre pose ``centre`` (``inf`` if they bound nothing).

    Returns
    -------
    (float, int)
        The bound and how many beams it kept.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> rect = Part.builtin("rectangle")
    >>> s = [[-30.0, 3.0], [-30.0, 22.0], [5.0, -30.0]]
    >>> g, kept = certify_tile(rect, s, [[1.0, 0], [1.0, 0], [0, 1.0]], np.zeros(3), 0.5, 0.025)
    >>> kept, bool(0 < g < 0.5)
    (3, True)
    """
    caster = PolygonCaster(part) if caster is None else caster
    starts = np.asarray(starts, float).reshape(-1, 2)
    dirs = np.asarray(dirs, float).reshape(-1, 2)
    probes = _valid_probes(part, caster, starts, dirs, centre, rho)
    if len(probes) < 3:
        return math.inf, len(probes)
    G = np.array([p.gradient for p in probes])
    return _gamma(G, probe_drift(part, probes, rho, "2"), eps, rho), len(probes)


def certify_tiles(part, starts, dirs, tiles: Tiles, eps: float, progress=None) -> np.ndarray:
    """``Gamma_k`` of every ball of ``tiles`` (K,), ``inf`` where it bounds nothing.

    The same bound as :func:`certify_tile` per ball; the drift of every ball's probes is
    bounded in one vectorized call.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.identify.prior import PosePrior
    >>> rect = Part.builtin("rectangle")
    >>> s = [[-30.0, 3.0], [-30.0, 22.0], [5.0, -30.0]]
    >>> t = tile_prior(PosePrior(1.0, 0.2), 2, rect.radius, 0.4)
    >>> g = certify_tiles(rect, s, [[1.0, 0], [1.0, 0], [0, 1.0]], t, 0.025)
    >>> len(g) == len(t.centres), bool(np.isfinite(g).all())
    (True, True)
    """
    caster = PolygonCaster(part)
    starts = np.asarray(starts, float).reshape(-1, 2)
    dirs = np.asarray(dirs, float).reshape(-1, 2)
    K = len(tiles.centres)
    per = [_valid_probes(part, caster, starts, dirs, c, tiles.rho) for c in tiles.centres]
    flat = [p for ps in per for p in ps]
    out = np.full(K, math.inf)
    if not flat:
        return out
    drift = probe_drift(part, flat, tiles.rho, "2")
    G = np.array([p.gradient for p in flat])
    ends = np.cumsum([len(ps) for ps in per])
    for k in range(K):
        sel = np.arange(ends[k] - len(per[k]), ends[k])
        out[k] = _gamma(G[sel], drift.subset(sel), eps, tiles.rho)
        if progress is not None:
            progress(k + 1, K)
    return out


@dataclass(frozen=True)
class TileBound:
    """The tiles' bound on every consistent pair of poses within ``d0`` of each other.

    Attributes
    ----------
    gamma : float
        ``max_k min(Gamma_k, d0)``: two poses within ``d0`` whose readings agree within
        2 eps on every beam are within it.
    d0, rho : float
    tiles, certified : int
        Balls, and balls whose own bound is below ``d0``.
    elapsed_s : float

    Examples
    --------
    >>> TileBound(0.5, 2.0, 1.9, 10, 9, 0.1).gamma
    0.5
    """

    gamma: float
    d0: float
    rho: float
    tiles: int
    certified: int
    elapsed_s: float

    def to_dict(self) -> dict:
        """JSON-ready (the plan's ``proof["tiles"]``).

        Examples
        --------
        >>> TileBound(0.5, 2.0, 1.9, 10, 9, 0.1).to_dict()["certified"]
        9
        """
        return {
            "gamma": self.gamma,
            "d0": self.d0,
            "rho": self.rho,
            "tiles": self.tiles,
            "certified": self.certified,
            "elapsed_s": self.elapsed_s,
        }


#: Balls beyond which :func:`tile_bound` does not try (it would take minutes).
MAX_TILES = 20_000


def tile_bound(part, starts, dirs, prior: PosePrior, symmetry: int, eps: float, d0: float):
    """Tile the prior for pairs within ``d0`` and certify every ball.

    Returns
    -------
    TileBound or None
        None when the prior needs more than :data:`MAX_TILES` balls.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> rect = Part.builtin("rectangle")
    >>> s = [[-30.0, 3.0], [-30.0, 22.0], [5.0, -30.0]]
    >>> b = tile_bound(rect, s, [[1.0, 0], [1.0, 0], [0, 1.0]], PosePrior(1.0, 0.2), 2, 0.025, 0.4)
    >>> b.tiles == b.certified, bool(b.gamma < b.d0)
    (True, True)
    """
    t0 = time.perf_counter()
    tiles = tile_prior(prior, symmetry, float(part.radius), float(d0))
    if len(tiles.centres) > MAX_TILES:
        return None
    g = certify_tiles(part, starts, dirs, tiles, eps)
    capped = np.minimum(g, d0)
    return TileBound(
        float(capped.max()) if len(capped) else float(d0), float(d0), tiles.rho,
        len(g), int((g < d0).sum()), time.perf_counter() - t0,
    )  # fmt: skip


def add_beams_for_tiles(
    part,
    starts,
    dirs,
    cand_starts,
    cand_dirs,
    tiles: Tiles,
    eps: float,
    target: float,
    most: int = 12,
    per_round: int = 2,
    time_limit: float = math.inf,
):
    """Greedily add candidate beams until every ball's bound is below ``target``.

    Each round scores the candidates by how many still-failing balls they are valid
    over (a beam valid there adds a constraint the certificate can use), adds the
    ``per_round`` best, and certifies again (until ``time_limit`` seconds have passed).
    Adding beams never loosens a ball's bound.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The indices of the candidates added, and every ball's bound with them.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> rect = Part.builtin("rectangle")
    >>> s, d = [[-30.0, 3.0]], [[1.0, 0.0]]
    >>> cs = [[-30.0, 22.0], [5.0, -30.0], [35.0, -30.0]]
    >>> cd = [[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]]
    >>> t = tile_prior(PosePrior(1.0, 0.2), 2, rect.radius, 0.4)
    >>> added, g = add_beams_for_tiles(rect, s, d, cs, cd, t, 0.025, 0.4)
    >>> len(added) >= 2, bool((g < 0.4).all())
    (True, True)
    """
    caster = PolygonCaster(part)
    S = np.asarray(starts, float).reshape(-1, 2)
    L = np.asarray(dirs, float).reshape(-1, 2)
    CS = np.asarray(cand_starts, float).reshape(-1, 2)
    CL = np.asarray(cand_dirs, float).reshape(-1, 2)
    added: list[int] = []
    g = certify_tiles(part, S, L, tiles, eps)
    t0 = time.perf_counter()
    while (g >= target).any() and len(added) < most and time.perf_counter() - t0 < time_limit:
        failing = np.flatnonzero(g >= target)
        score = np.zeros(len(CS))
        for k in failing:
            probes = _tile_probes(part, caster, CS, CL, tiles.centres[k])
            ok = {i for i, _ in invalid_probes(part, probes, tiles.rho)}  # the invalid
            for j, p in enumerate(probes):
                if j not in ok:
                    score[p.beam] += 1
        score[added] = 0
        if not score.any():
            break
        best = np.argsort(-score, kind="stable")[:per_round]
        best = [int(b) for b in best if score[b] > 0]
        added += best
        S, L = np.vstack([S, CS[best]]), np.vstack([L, CL[best]])
        g = certify_tiles(part, S, L, tiles, eps)
    return np.array(added, int), g
