"""A global plan: world-fixed beams that identify the pose over a prior, its proof, its
``probe-plan/3`` JSON, and the index that turns readings into starting poses.

``probe-plan/3`` is a planar plan with a prior: besides the part, ``eps`` and the beams
(``probes``: each a world start and direction), it carries ``prior``, ``symmetry``
(with its ``symmetry_deviation``), ``identifies``, ``separation`` (with its
``separation_witness``), ``sigma_local`` and ``gamma_certified``. Older schemas are
read by their own classes, unchanged (:mod:`planner.kinds`).

The bound. ``identifies`` proves that any two poses of the prior whose readings agree
within 2 eps on every beam lie within ``sigma_local`` of each other (weighted 2-norm,
modulo the symmetry). An estimate consistent with the readings (each of its readings
within eps of the measured one) therefore lies within ``sigma_local`` of the true pose,
wherever in the prior it is: ``gamma_certified = sigma_local`` when the plan identifies,
``inf`` otherwise. With tiles (``plan_global(..., d0=...)``, :mod:`planner.identify.tiles`)
pairs within ``d0`` are bounded by the balls' certificates and the proof separates only
pairs farther apart: ``gamma_certified`` is then the tiles' ``max_k min(Gamma_k, d0)``
(``gamma_tiles``) when it is below ``sigma_local``.

Derivation: docs/theory/identification.md#theory-identification-bound

Examples
--------
>>> from planner.planar.part import Part
>>> plan = plan_global(Part.builtin("l-bracket"), PosePrior(20.0, 1.0), sigma_local=6.0,
...                    directions=12, offsets=7)
>>> plan.identifies, plan.symmetry, plan.gamma_certified == plan.sigma_local
(True, 1, True)
>>> back = GlobalPlan.from_json(plan.to_json())
>>> back.count == plan.count and back.to_dict()["schema"]
'probe-plan/3'
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from planner.defaults import DEFAULT_EPS
from planner.errors import PlanError
from planner.identify.beams import BIG, BeamModel, beam_candidates
from planner.identify.layout import plan_layout
from planner.identify.prior import PosePrior, pose_distance
from planner.identify.proof import prove
from planner.identify.symmetry import symmetry_order
from planner.identify.tiles import MAX_TILES, TileBound, add_beams_for_tiles, tile_prior
from planner.planar.features import feature_from_dict
from planner.planar.part import Part
from planner.plans.base import Plan
from planner.plans.schema import json_float, malformed_fields, parse_plan_text

__all__ = ["Beam", "GlobalPlan", "plan_global", "SCHEMA", "DEFAULT_SIGMA_LOCAL"]

SCHEMA = "probe-plan/3"
#: sigma_local as a fraction of the part radius R, when not given.
DEFAULT_SIGMA_LOCAL = 0.25


@dataclass(frozen=True)
class Beam:
    """A beam fixed in the world: a start and a unit direction, with its reading and
    weighted gradient at the nominal pose (gradient zero when it misses there).

    Examples
    --------
    >>> b = Beam(np.array([-5.0, 0.5]), np.array([1.0, 0.0]), 5.0, np.array([1.0, 0, 0]))
    >>> b.to_dict()
    {'start': [-5.0, 0.5], 'direction': [1.0, 0.0]}
    """

    start: np.ndarray
    direction: np.ndarray
    nominal_reading: float
    gradient: np.ndarray

    def to_dict(self) -> dict:
        """The plan file's probe object."""
        return {"start": self.start.tolist(), "direction": self.direction.tolist()}


def _beams(part, starts, dirs) -> list[Beam]:
    model = BeamModel(part, starts, dirs)
    h = model.readings(np.zeros(3))
    g = np.nan_to_num(model.weighted_jacobian(np.zeros(3)), nan=0.0)
    return [Beam(starts[i].copy(), dirs[i].copy(), float(h[i]), g[i]) for i in range(len(h))]


@dataclass
class GlobalPlan(Plan):
    """Beams fixed in the world that identify the pose over a prior (``probe-plan/3``).

    Attributes
    ----------
    part : Part
    prior : PosePrior
    eps : float
    sigma_local : float
        Poses within this weighted distance (modulo the symmetry) count as one.
    symmetry : int
        The order of the part's rotational symmetry; poses are reported modulo
        2 pi / symmetry.
    symmetry_deviation : float
        How far the turned boundary is from the part (0 for an exact symmetry).
    probes : list of Beam
    identifies : bool
        Proven by the branch and bound (:mod:`planner.identify.proof`).
    separation : float
        The smallest largest-reading-difference found over far-apart pose pairs, in
        units of 2 eps (attained by ``separation_witness``; the proof's lower bound is
        ``proof["separation_lower"]``).
    separation_witness : numpy.ndarray or None, shape (2, 3)
    witness : numpy.ndarray or None, shape (2, 3)
        When the plan does not identify: the closest pair of poses it cannot tell apart
        (``witness_exact``: their exact readings agree within 2 eps), or the closest
        pair the proof left unresolved.
    witness_exact : bool
    proof : dict
    n_candidates : int
    elapsed_s : float
    notes : list of str

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> p = plan_global(Part.builtin("l-bracket"), PosePrior(20.0, 1.0), sigma_local=6.0,
    ...                 directions=12, offsets=7)
    >>> seeds = p.locate_seeds(p.reading_model().readings(np.array([[0.3, -0.2, 0.1]])))
    >>> len(seeds), seeds[0].shape[1], bool(np.abs(seeds[0] - [0.3, -0.2, 0.1]).max() < 3)
    (1, 3, True)
    """

    part: Part
    prior: PosePrior
    eps: float
    sigma_local: float
    symmetry: int
    symmetry_deviation: float
    probes: list
    identifies: bool
    separation: float
    separation_witness: np.ndarray | None
    witness: np.ndarray | None
    witness_exact: bool
    proof: dict
    n_candidates: int
    elapsed_s: float
    method: str = "lazy-hitting-set"
    seed: int = 0
    notes: list[str] = field(default_factory=list)
    gamma_tiles: float | None = None
    _index: object = field(default=None, repr=False)

    SCHEMA = SCHEMA
    #: The pose metric: the weighted 2-norm (``probe locate`` folds poses in it).
    norm = "2"
    #: The proof holds when every beam is read (a miss, ``inf``, is a reading); a lost
    #: reading (``nan``) leaves no bound (:func:`planner.estimation.locate.subset_bounds`).
    needs_every_beam = True

    # -- the bound ----------------------------------------------------------------------
    @property
    def gamma_certified(self) -> float:
        """The bound on every consistent estimate's error anywhere in the prior."""
        if not self.identifies:
            return math.inf
        if self.gamma_tiles is not None and self.gamma_tiles < self.sigma_local:
            return self.gamma_tiles
        return self.sigma_local

    @property
    def certified(self) -> bool:
        """True when the plan identifies the pose (the bound is finite)."""
        return self.identifies

    @property
    def count(self) -> int:
        """Number of beams."""
        return len(self.probes)

    @property
    def starts(self) -> np.ndarray:
        """Beam starts (m, 2), world frame."""
        return np.array([b.start for b in self.probes]).reshape(-1, 2)

    @property
    def directions(self) -> np.ndarray:
        """Beam directions (m, 2), world frame."""
        return np.array([b.direction for b in self.probes]).reshape(-1, 2)

    def reading_model(self) -> BeamModel:
        """The exact readings of the beams at any pose (``readings(o)``, ``jacobian(o)``
        for o of shape (3,) or (B, 3); inf where a beam misses)."""
        return BeamModel(self.part, self.starts, self.directions)

    # -- readings to starting poses -------------------------------------------------------
    def _grid(self):
        """A deterministic grid of poses over the prior and their exact readings."""
        if self._index is None:
            R = self.part.radius
            step = self.sigma_local / 3.0
            lo, hi = self.prior.theta_domain(self.symmetry)
            W = self.prior.window
            nx = max(1, math.ceil(2 * W / step))
            nt = max(1, math.ceil(R * (hi - lo) / step))
            xs = -W + (np.arange(nx) + 0.5) * (2 * W / nx)
            ts = lo + (np.arange(nt) + 0.5) * ((hi - lo) / nt)
            X, Y, T = np.meshgrid(xs, xs, ts, indexing="ij")
            poses = np.column_stack([X.ravel(), Y.ravel(), T.ravel()])
            poses = poses[np.hypot(poses[:, 0], poses[:, 1]) <= W + step]
            H = self.reading_model().readings(poses)
            self._index = (poses, np.where(np.isfinite(H), H, BIG), {})
        return self._index

    def locate_seeds(self, readings, k: int = 12) -> list[np.ndarray]:
        """Starting poses for a local estimator, one per pose cluster near the readings.

        Parameters
        ----------
        readings : array_like, shape (n, m)
            One row per part seen, one column per beam in the plan's order; NaN: missing,
            inf: the beam saw nothing.
        k : int
            Grid poses looked at per row.

        Returns
        -------
        list of numpy.ndarray, each (k_i, 3)
            Per row, displacements (x, y, theta) of the grid poses whose readings come
            nearest (infinity norm over the present beams), one per cluster of poses
            within ``sigma_local`` of each other (modulo the symmetry), best first.
        """
        R = np.atleast_2d(np.asarray(readings, float))
        if R.shape[1] != self.count:
            raise PlanError(f"readings have {R.shape[1]} columns, the plan {self.count} beams")
        poses, H, trees = self._grid()
        out: list[np.ndarray] = [np.zeros((0, 3))] * len(R)
        missing = np.isnan(R)
        masks, which = np.unique(missing, axis=0, return_inverse=True)
        which = np.asarray(which).ravel()
        kk = min(k, len(poses))
        radius = self.part.radius
        for mi, mask in enumerate(masks):
            rows = np.flatnonzero(which == mi)
            cols = np.flatnonzero(~mask)
            if len(cols) == 0:
                continue
            key = tuple(cols)
            if key not in trees:
                trees[key] = cKDTree(H[:, cols])
            Q = R[np.ix_(rows, cols)]
            Q = np.where(np.isfinite(Q), Q, BIG)
            d, j = trees[key].query(Q, k=kk, p=np.inf)
            d, j = d.reshape(len(rows), kk), j.reshape(len(rows), kk)
            slack = d[:, :1] + 2.0 * self.eps + self.sigma_local / 3.0
            cand = poses[j]  # (r, kk, 3)
            D = pose_distance(cand[:, :, None, :], cand[:, None, :, :], radius, self.symmetry)
            good = d <= slack
            better = np.triu(np.ones((kk, kk), bool), 1).T  # [a, b]: b ranks above a
            shadowed = (better[None] & (D <= self.sigma_local) & good[:, None, :]).any(axis=2)
            keep = good & ~shadowed
            for r, row in enumerate(rows):
                out[row] = cand[r][keep[r]]
        return out

    # -- JSON -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The ``probe-plan/3`` object."""

        def pair(w):
            return None if w is None else np.asarray(w).tolist()

        return {
            "schema": SCHEMA,
            "dim": 2,
            "part": self.part.to_dict(),
            "units": self.part.units,
            "prior": self.prior.to_dict(),
            "eps": self.eps,
            "sigma_local": self.sigma_local,
            "symmetry": self.symmetry,
            "symmetry_deviation": self.symmetry_deviation,
            "method": self.method,
            "seed": self.seed,
            "candidates": self.n_candidates,
            "probes": [b.to_dict() for b in self.probes],
            "identifies": self.identifies,
            "separation": json_float(self.separation),
            "separation_witness": pair(self.separation_witness),
            "witness": pair(self.witness),
            "witness_exact": self.witness_exact,
            "gamma_certified": json_float(self.gamma_certified),
            "gamma_tiles": None if self.gamma_tiles is None else json_float(self.gamma_tiles),
            "certified": self.certified,
            "proof": dict(self.proof),
            "elapsed_s": self.elapsed_s,
            "notes": list(self.notes),
        }

    @classmethod
    def from_json(cls, data: str | dict) -> GlobalPlan:
        """Read a ``probe-plan/3`` document (the proof's claims are read, not re-run;
        the symmetry is recomputed and must agree)."""
        data = parse_plan_text(data)
        if data.get("schema") != SCHEMA:
            raise PlanError(f"plan: expected schema {SCHEMA!r}")
        with malformed_fields():
            pd = data["part"]
            boundary = pd.get("boundary")
            part = Part(
                pd["vertices"], name=pd.get("name", "part"), units=pd.get("units", "mm"),
                boundary=None if boundary is None else [feature_from_dict(f) for f in boundary],
            )  # fmt: skip
            prior = PosePrior.from_dict(data["prior"])
            starts = np.array([p["start"] for p in data["probes"]], float).reshape(-1, 2)
            dirs = np.array([p["direction"] for p in data["probes"]], float).reshape(-1, 2)
            eps, sigma_local = float(data["eps"]), float(data["sigma_local"])
            symmetry = int(data["symmetry"])
        if not (np.isfinite(starts).all() and np.isfinite(dirs).all()) or not len(starts):
            raise PlanError("plan: probes must be finite starts and directions")
        if not np.allclose(np.hypot(*dirs.T), 1.0, atol=1e-9):
            raise PlanError("plan: every probe direction must be a unit vector")
        if not (eps > 0 and sigma_local > 0):
            raise PlanError("plan: eps and sigma_local must be positive")
        n, dev = symmetry_order(part)
        if n != symmetry:
            raise PlanError(f"plan: the part's symmetry is {n}, the file says {symmetry}")

        def pair(key):
            w = data.get(key)
            return None if w is None else np.asarray(w, float).reshape(2, 3)

        sep = data.get("separation")
        gt = data.get("gamma_tiles")
        if gt is not None and not (isinstance(gt, (int, float)) and gt > 0):
            raise PlanError("plan: gamma_tiles must be a positive number")
        return cls(
            part=part, prior=prior, eps=eps, sigma_local=sigma_local, symmetry=symmetry,
            symmetry_deviation=dev, probes=_beams(part, starts, dirs),
            identifies=bool(data["identifies"]),
            separation=math.inf if sep is None else float(sep),
            separation_witness=pair("separation_witness"), witness=pair("witness"),
            witness_exact=bool(data.get("witness_exact", False)),
            proof=dict(data.get("proof") or {}), n_candidates=int(data.get("candidates", 0)),
            elapsed_s=float(data.get("elapsed_s", 0.0)), method=str(data.get("method", "")),
            seed=int(data.get("seed") or 0), notes=[str(x) for x in data.get("notes", [])],
            gamma_tiles=None if gt is None else float(gt),
        )  # fmt: skip

    def plot(self, path: str | Path | None = None):
        """Draw the beams over the window, the part at a few orientations, and the
        witness pair when the plan does not identify."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 7))
        c = self.part.centroid
        W = self.prior.window
        ax.add_patch(plt.Circle(c, W, fill=False, ls="--", color="0.5", label="window"))
        lo, hi = self.prior.theta_domain(self.symmetry)
        for th in np.linspace(lo, hi, 4, endpoint=False):
            v = self.part.transformed([0.0, 0.0, th])
            ax.fill(*v.T, alpha=0.12, color="tab:blue")
        reach = np.hypot(*(self.starts - c).T).max() * 2
        for b in self.probes:
            e = b.start + reach * b.direction
            ax.plot([b.start[0], e[0]], [b.start[1], e[1]], color="tab:red", lw=0.8)
            ax.plot(*b.start, "o", color="tab:red", ms=3)
        if self.witness is not None:
            for w, col in zip(self.witness, ("tab:green", "tab:purple"), strict=True):
                ax.plot(*np.vstack([self.part.transformed(w)] * 1).T, color=col, lw=2)
        ax.set_aspect("equal")
        lim = np.hypot(*(self.starts - c).T).max() * 1.05
        ax.set_xlim(c[0] - lim, c[0] + lim)
        ax.set_ylim(c[1] - lim, c[1] + lim)
        ax.set_title(
            f"{self.part.name}: {self.count} beams, symmetry {self.symmetry}, "
            f"identifies {self.identifies}"
        )
        if path is not None:
            fig.savefig(path, dpi=110)
        return fig


def plan_global(
    part: Part,
    prior: PosePrior,
    eps: float = DEFAULT_EPS,
    sigma_local: float | None = None,
    max_beams: int | None = None,
    seed: int = 0,
    directions: int = 24,
    offsets: int = 13,
    time_limit: float = 60.0,
    progress=None,
    d0: float | None = None,
) -> GlobalPlan:
    """Plan beams that identify the pose over the prior, and prove it.

    Parameters
    ----------
    part : Part
    prior : PosePrior
    eps : float
        Reading error bound (part units).
    sigma_local : float, optional
        Poses this close count as one; default :data:`DEFAULT_SIGMA_LOCAL` times R.
    max_beams : int, optional
        The most beams allowed.
    seed : int
    directions, offsets : int
        The candidate beams (:func:`planner.identify.beams.beam_candidates`).
    time_limit : float
        Seconds for the search and its proofs.
    progress : callable, optional
    d0 : float, optional
        Tile the prior with pose balls holding every pair within ``d0``
        (:func:`planner.identify.tiles.tile_bound`) and certify each: the bound becomes
        the tiles' ``max_k min(Gamma_k, d0)`` instead of ``sigma_local``. Below
        ``sigma_local``, the proof is re-run separating only pairs farther apart than
        ``d0`` (the tiles settle the rest). Default: no tiles.

    Returns
    -------
    GlobalPlan

    Raises
    ------
    PlanError
        eps or sigma_local not positive.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> plan_global(Part.builtin("l-bracket"), PosePrior(None, 1.0), eps=-1.0)
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: eps must be positive, got -1.0
    """
    t0 = time.perf_counter()
    if not eps > 0:
        raise PlanError(f"eps must be positive, got {eps!r}")
    sigma_local = DEFAULT_SIGMA_LOCAL * part.radius if sigma_local is None else sigma_local
    if not (sigma_local > 0 and math.isfinite(sigma_local)):
        raise PlanError(f"sigma_local must be positive, got {sigma_local!r}")
    n, dev = symmetry_order(part)
    starts, dirs = beam_candidates(part, prior.window, directions, offsets)
    lay = plan_layout(
        part, prior, starts, dirs, n, eps, sigma_local, deviation=dev, max_beams=max_beams,
        seed=seed, time_limit=time_limit, progress=progress,
    )  # fmt: skip
    chosen = lay.chosen
    proof = lay.proof
    identifies = bool(proof is not None and proof.identifies and lay.unhittable is None)
    proof_dict = proof.to_dict() if proof is not None else {}
    gamma_tiles, tiled = None, None
    if d0 is not None and lay.unhittable is None and len(chosen):
        # Tiles settle pairs within d0; the proof then separates only those farther apart.
        # The proof at sigma_local, if it holds, stands either way.
        gamma_tiles, tiled, added = _tiled(part, prior, starts, dirs, chosen, n, eps,
                                           sigma_local, float(d0), dev, proof_dict,
                                           identifies, time_limit)  # fmt: skip
        chosen = np.concatenate([chosen, added]).astype(int)
        if tiled is not None and tiled.identifies and gamma_tiles <= sigma_local:
            identifies = True
        elif not (gamma_tiles is not None and gamma_tiles <= sigma_local and identifies):
            gamma_tiles = None
    witness, exact = None, False
    if not identifies:
        if lay.unhittable is not None:
            witness, exact = lay.unhittable, True  # sampled: its readings were exact
        elif proof is not None:
            witness, exact = proof.witness, proof.exact_witness
        if witness is None:  # the proof stopped before any pair: the closest sampled one
            witness, exact = lay.separation_witness, False
    notes = [f"prior: {prior.describe()}"]
    if n > 1:
        notes.append(
            f"symmetry {n}: poses are reported modulo {360 / n:g} deg "
            f"(turned outline within {dev:.2g} {part.units})"
        )
    if proof is not None:
        notes.append(proof.note)
    if "gamma" in proof_dict.get("tiles", {}):
        tb = proof_dict["tiles"]
        notes.append(
            f"tiles: {tb['certified']} of {tb['tiles']} balls of radius {tb['rho']:.3g} "
            f"{part.units} certified below d0 {tb['d0']:g}; pairs within d0 are within "
            f"{tb['gamma']:.3g} ({tb['elapsed_s']:.1f} s)"
        )
    if tiled is not None:
        notes.append(f"with the tiles: {tiled.note}")
    if identifies:
        g = sigma_local if gamma_tiles is None else min(gamma_tiles, sigma_local)
        notes.append(
            f"certified: every estimate consistent with the readings is within "
            f"{g:.4g} {part.units} of the true pose, anywhere in the prior"
        )
    beams = _beams(part, starts[chosen], dirs[chosen]) if len(chosen) else []
    return GlobalPlan(
        part=part, prior=prior, eps=float(eps), sigma_local=float(sigma_local), symmetry=n,
        symmetry_deviation=dev, probes=beams, identifies=identifies,
        separation=lay.separation, separation_witness=lay.separation_witness,
        witness=witness, witness_exact=exact, proof=proof_dict,
        n_candidates=len(starts), elapsed_s=time.perf_counter() - t0, seed=seed, notes=notes,
        gamma_tiles=gamma_tiles,
    )  # fmt: skip


def _tiled(
    part, prior, cand_s, cand_d, chosen, n, eps, sigma_local, d0, dev, proof_dict, proven, limit
):
    """The tiles' bound (None: too many balls, or not proven), the proof with them (None:
    not run, the proof at sigma_local already covers ``d0 <= sigma_local``) and the
    candidates added so that the balls certify, all recorded in the proof's summary.

    Derivation: docs/theory/identification.md#theory-identification-tiles
    """
    t0 = time.perf_counter()
    none = np.zeros(0, int)
    tiles = tile_prior(prior, n, float(part.radius), d0)
    if len(tiles.centres) > MAX_TILES:
        proof_dict["tiles"] = {"d0": d0, "tiles": len(tiles.centres), "note": "too many balls"}
        return None, None, none
    target = min(d0, sigma_local)
    rest = np.setdiff1d(np.arange(len(cand_s)), chosen)
    add, g = add_beams_for_tiles(part, cand_s[chosen], cand_d[chosen], cand_s[rest],
                                 cand_d[rest], tiles, eps, target, time_limit=limit)  # fmt: skip
    added = rest[add]
    capped = np.minimum(g, d0)
    tb = TileBound(float(capped.max()), d0, tiles.rho, len(g), int((g < d0).sum()),
                   time.perf_counter() - t0)  # fmt: skip
    proof_dict["tiles"] = {**tb.to_dict(), "added_beams": len(added)}
    beams = np.concatenate([chosen, added]).astype(int)
    if proven and d0 >= sigma_local:
        return tb.gamma, None, added
    again = prove(part, cand_s[beams], cand_d[beams], prior, n, eps, sigma_local,
                  deviation=dev, near=d0, time_limit=limit)  # fmt: skip
    proof_dict["tiled_proof"] = again.to_dict()
    # Proven at sigma_local only, with d0 below it: pairs between them stay at sigma_local.
    return (tb.gamma if again.identifies else None), again, added
