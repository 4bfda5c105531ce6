"""Conveyor validation in pybullet: the part rides the belt past fixed vertical beams.

Each trial draws a true pose in the sigma-ball, a scan phase and per-scan jitter, and
moves the part along the belt direction b past the plan's beams, sampled by scans at
``scan_rate``: one vertical ray per beam per scan, every scan of a batch of trials in
``rayTestBatch`` calls of at most :data:`sim.scene.MAX_RAYS_PER_BATCH` rays. As in
:mod:`sim.beams`, the part stays at its nominal pose and each ray is moved by the
inverse pose (a rigid motion keeps what a ray hits).

Timing, as :mod:`planner.conveyor.beams` states it: scan j is triggered at
``t_j = (j + phase) / f`` and stamped with the belt position ``v t_j`` (with an
encoder, ``floor(v t_j encoder) / encoder``); its beams are sampled at ``t_j + e_j``,
``e_j`` uniform in ``[-jitter, jitter]``. An event is reported at the first scan that
shows the new state, centred by ``- v / (2 f)`` (``+ 1 / (2 encoder)``). Entries become
readings ``p + b . start`` and exits ``-p - b . start`` (the records' conventions).

The estimate is the planner's (:func:`planner.estimation.estimate.estimate_batch` on the exact
reading model, which intersects each record's line with its edge's line: entries,
exits and inner crossings alike), and every error is checked against the finite-sigma
certificate of the readings (:func:`planner.certificate.bound.certify_probes`) at
``eps + ray_slack``: Bullet's ray-triangle test (``btTriangleRaycastCallback``) accepts
a hit when ``(v_i - p) x (v_j - p) . N >= -1e-4 |N|^2`` for each triangle edge, N the
unnormalised normal, i.e. up to ``1e-4 (2 A / L)`` outside an edge of length L of a
triangle of area A. :func:`ray_slack` is that with :data:`RAY_SLACK_FACTOR`, the
largest over the top face's triangles (0.005 mm for the one-triangle triangle part);
a reading crossing its edge at ``|n . l|`` moves along the beam by that over ``|n . l|``,
so the slack is divided by the smallest ``|n . l|`` of the plan's readings.
A trial whose beams do not report the plan's crossings, or whose readings no pose
explains, counts as a violation too. A ``bias`` is added to every reading after the
scans (a fault injected on purpose, as ``--bias`` in :class:`sim.beams.NoiseModel`), so
that one can see the verdict fail.

Examples
--------
>>> from planner import Part
>>> from planner.conveyor.plan import plan_conveyor
>>> p = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
>>> v = validate_conveyor(p, trials=20, seed=1)
>>> v.violations, v.trials, bool(v.max_ratio < 1.0)
(0, 20, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.certificate.bound import certify_probes
from planner.conveyor.beams import belt_axes
from planner.conveyor.plan import ConveyorPlan
from planner.core.displacement import motion_bound, norm_values
from planner.core.pose import weighted
from planner.estimation.estimate import estimate_batch
from planner.planar.raycast import sample_ball
from planner.planar.reading_model import ReadingModel
from sim.errors import SimError
from sim.scene import Scene, prism_mesh

__all__ = [
    "ConveyorValidation",
    "validate_conveyor",
    "scan_readings",
    "ray_slack",
    "RAY_SLACK_FACTOR",
]

#: Bullet's relative edge tolerance, with a margin (module docstring).
RAY_SLACK_FACTOR = 1.05e-4
# Trials per ray batch group (bounds memory: trials x scans x beams rays at once).
_TRIALS_PER_GROUP = 50


@dataclass
class ConveyorValidation:
    """What a conveyor validation found.

    Attributes
    ----------
    trials, violations : int
        Trials run; trials whose error broke the bound, or that were inconsistent or
        saw other crossings than the plan's.
    bound : float
        The certified bound the errors are held to (``inf`` if it does not close).
    eps_used : float
        The plan's eps plus the ray slack.
    errors : numpy.ndarray
        Weighted pose error per trial (NaN where the crossings differed).
    max_ratio : float
        Largest error over the bound.
    max_reading_error : float
        Largest |reading - exact reading at the true pose|, over the trials.
    mismatched, inconsistent : int
        Trials whose beams saw other crossings than the plan's; trials whose readings
        no pose in the ball explains within ``eps_used``.
    bias : float
        The constant offset added to every reading (0 unless injected).

    Examples
    --------
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> v = validate_conveyor(plan, trials=5, seed=1)
    >>> v.certified, v.errors.shape, bool(v.max_reading_error <= v.eps_used)
    (True, (5,), True)
    >>> d = v.to_dict()
    >>> d["trials"], d["violations"], d["mismatched"], bool(d["max_error"] <= d["bound"])
    (5, 0, 0, True)
    """

    trials: int
    violations: int
    bound: float
    eps_used: float
    errors: np.ndarray
    max_ratio: float
    max_reading_error: float
    mismatched: int
    inconsistent: int
    bias: float = 0.0

    @property
    def certified(self) -> bool:
        """True when the bound closed (else errors are reported with no bound to hold)."""
        return math.isfinite(self.bound)

    def to_dict(self) -> dict:
        """A JSON-ready summary (strict JSON: null where a value does not exist)."""

        def num(x):
            return float(x) if math.isfinite(x) else None

        finite = self.errors[np.isfinite(self.errors)]
        return {
            "trials": self.trials,
            "violations": self.violations,
            "certified": self.certified,
            "bound": num(self.bound),
            "eps_used": self.eps_used,
            "max_error": num(float(finite.max())) if finite.size else None,
            "max_ratio": num(self.max_ratio),
            "max_reading_error": num(self.max_reading_error),
            "mismatched": self.mismatched,
            "inconsistent": self.inconsistent,
            "bias": self.bias,
        }


def ray_slack(part, thickness: float) -> float:
    """How far outside the top face a vertical ray can still hit: ``1e-4 max (2 A / L)``.

    Examples
    --------
    >>> from planner import Part
    >>> round(ray_slack(Part.builtin("rectangle"), 1.0), 6)
    0.0042
    """
    verts, faces = prism_mesh(part, thickness)
    top = faces[(verts[faces][:, :, 2] == thickness).all(axis=1)]
    tri = verts[top][:, :, :2]
    e = np.roll(tri, -1, axis=1) - tri
    lengths = np.hypot(e[..., 0], e[..., 1])
    area2 = np.abs(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0])
    return float(RAY_SLACK_FACTOR * (area2 / lengths.min(axis=1)).max())


def _timing(plan: ConveyorPlan) -> tuple[float, float, float, float | None]:
    t = plan.timing
    if not t.get("speed") or not t.get("scan_rate"):
        raise SimError("conveyor validation needs a plan made with speed and scan_rate")
    if t.get("speed_tolerance") and not t.get("encoder"):
        raise SimError("conveyor validation simulates a known belt speed (no speed_tolerance)")
    return float(t["speed"]), float(t["scan_rate"]), float(t.get("jitter") or 0.0), t.get("encoder")


def scan_readings(
    plan: ConveyorPlan, scene: Scene, poses: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Quantised readings of the plan's beams for each true pose.

    Returns
    -------
    readings : numpy.ndarray, shape (B, k)
        One per plan reading (NaN for a trial whose beam saw other crossings).
    matched : numpy.ndarray of bool, shape (B,)
        False where some beam's crossings differed from the plan's.

    Raises
    ------
    SimError
        A plan without timing, or with an unknown belt speed.

    Examples
    --------
    At the nominal pose the scanned readings differ from the exact ones by at most
    half a scan's travel (the plan's eps, 200 / (2 1000) = 0.1 mm) plus Bullet's ray
    slack:

    >>> import numpy as np
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> from planner.planar.reading_model import ReadingModel
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> P = plan.probes
    >>> model = ReadingModel(plan.part, [q.start for q in P], [q.direction for q in P],
    ...                      [q.edge for q in P])
    >>> with Scene(plan.part, table=False) as scene:
    ...     readings, matched = scan_readings(plan, scene, np.zeros((2, 3)),
    ...                                       np.random.default_rng(0))
    ...     slack = ray_slack(plan.part, scene.thickness)
    >>> plan.kinds, matched.tolist(), round(plan.eps, 6)
    (['entry', 'exit', 'entry', 'exit'], [True, True], 0.1)
    >>> bool(np.all(np.abs(readings - model.readings(np.zeros((1, 3)))) <= plan.eps + slack))
    True
    """
    speed, rate, jitter, encoder = _timing(plan)
    part = plan.part
    b, a = belt_axes(plan.direction_deg)
    poses = np.atleast_2d(np.asarray(poses, float))
    B, nb = len(poses), len(plan.beams)
    along = part.vertices @ b
    h = motion_bound(plan.sigma, plan.norm)
    margin = 2.0 * h + 2.0 * speed / rate + 0.01 * part.radius
    # X runs from the beam row ahead of the part to behind it (trace o a - X b).
    j0 = math.floor((-(along.max() + margin)) * rate / speed)
    j1 = math.ceil((-(along.min() - margin)) * rate / speed)
    scans = np.arange(j0, j1 + 1)
    phase = rng.random(B)
    t = (scans[None, :] + phase[:, None]) / rate  # (B, S) stamps' times
    e = rng.uniform(-jitter, jitter, size=t.shape) if jitter > 0 else np.zeros(t.shape)
    x_act = speed * (t + e)
    stamp = speed * t
    if encoder:
        stamp = np.floor(stamp * encoder) / encoder + 0.5 / encoder
    stamp = stamp - 0.5 * speed / rate
    offsets = np.array([bm["offset"] for bm in plan.beams])
    # Beam traces at nominal-frame world points, then moved by the inverse pose.
    P = offsets[None, None, :, None] * a - x_act[:, :, None, None] * b  # (B, S, nb, 2)
    c = part.centroid
    th = poses[:, 2][:, None, None]
    dx = P[..., 0] - c[0] - poses[:, 0][:, None, None]
    dy = P[..., 1] - c[1] - poses[:, 1][:, None, None]
    px = np.cos(th) * dx + np.sin(th) * dy + c[0]
    py = -np.sin(th) * dx + np.cos(th) * dy + c[1]
    z_hi, z_lo = 2.0 * scene.thickness, 0.5 * scene.thickness
    n = px.size
    froms = np.column_stack([px.ravel(), py.ravel(), np.full(n, z_hi)])
    tos = np.column_stack([px.ravel(), py.ravel(), np.full(n, z_lo)])
    frac, _ = scene.ray_test(froms, tos)
    blocked = np.isfinite(frac).reshape(B, len(scans), nb)
    out = np.full((B, len(plan.probes)), np.nan)
    matched = np.ones(B, bool)
    starts_b = np.array([p.start @ b for p in plan.probes])
    entry = np.array([k == "entry" for k in plan.kinds])
    for i, bm in enumerate(plan.beams):
        idx = np.asarray(bm["readings"], int)
        change = blocked[:, 1:, i] != blocked[:, :-1, i]  # event seen at scan s + 1
        counts = change.sum(axis=1)
        ok = (counts == len(idx)) & ~blocked[:, 0, i] & ~blocked[:, -1, i]
        matched &= ok
        rows, cols = np.nonzero(change & ok[:, None])
        p = stamp[rows, cols + 1].reshape(-1, len(idx))
        r = np.where(entry[idx], p + starts_b[idx], -p - starts_b[idx])
        out[np.flatnonzero(ok)[:, None], idx[None, :]] = r
    out[~matched] = np.nan
    return out, matched


def validate_conveyor(
    plan: ConveyorPlan,
    trials: int = 2000,
    seed: int = 0,
    surface: bool = False,
    bias: float = 0.0,
) -> ConveyorValidation:
    """Run ``trials`` conveyor passes in pybullet and hold every error to the certificate.

    Parameters
    ----------
    plan : ConveyorPlan
        Made with ``speed`` and ``scan_rate`` (and a known speed).
    trials : int
    seed : int
        Seeds the poses, phases and jitter (results depend on nothing else).
    surface : bool
        Draw true poses on the sigma-ball's surface (the hardest poses).
    bias : float
        Added to every reading after the scans, in the part's units (a fault to inject:
        beyond the slack left under the bound it breaks the verdict).

    Returns
    -------
    ConveyorValidation

    Raises
    ------
    SimError
        A plan without timing, with an unknown speed, a bad trial count, or a bias that
        is not a finite number.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> part = Part.builtin("rectangle")
    >>> plan = plan_conveyor(part, 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> v = validate_conveyor(plan, trials=10, seed=2, surface=True)
    >>> v.violations, v.inconsistent, bool(v.max_ratio <= 1.0)
    (0, 0, True)
    >>> validate_conveyor(plan_conveyor(part, 20.0, 0.3, eps=0.1), trials=10)
    Traceback (most recent call last):
    ...
    sim.errors.SimError: conveyor validation needs a plan made with speed and scan_rate
    >>> validate_conveyor(plan, trials=0)
    Traceback (most recent call last):
    ...
    sim.errors.SimError: trials must be a positive integer, got 0

    A 2 mm bias on every reading is caught:

    >>> bad = validate_conveyor(plan, trials=10, seed=2, bias=2.0)
    >>> bad.violations > 0, bad.to_dict()["bias"]
    (True, 2.0)
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise SimError(f"trials must be a positive integer, got {trials!r}")
    if isinstance(bias, bool) or not isinstance(bias, (int, float)) or not math.isfinite(bias):
        raise SimError(f"bias must be a finite number, got {bias!r}")
    _timing(plan)
    part = plan.part
    rng = np.random.default_rng(seed)
    poses = sample_ball(rng, trials, plan.sigma, part.radius, plan.norm, surface=surface)
    with Scene(part, table=False) as scene:
        fuzz = ray_slack(part, scene.thickness)
    P = plan.probes
    slope = min(abs(float(p.normal @ p.direction)) for p in P)
    eps = plan.eps + fuzz / slope
    model = ReadingModel(part, [p.start for p in P], [p.direction for p in P], [p.edge for p in P])
    bound = certify_probes(part, model.starts, model.dirs, model.edges, eps, plan.sigma, plan.norm)
    readings = np.full((trials, len(P)), np.nan)
    matched = np.zeros(trials, bool)
    with Scene(part, table=False) as scene:
        for lo in range(0, trials, _TRIALS_PER_GROUP):
            hi = min(lo + _TRIALS_PER_GROUP, trials)
            readings[lo:hi], matched[lo:hi] = scan_readings(plan, scene, poses[lo:hi], rng)
    # After the scans, so the draws (and every unbiased number) stay those of the seed.
    readings = readings + float(bias)
    exact = model.readings(poses)
    reading_err = np.abs(readings - exact)[matched]
    errors = np.full(trials, np.nan)
    bad = ~matched  # a trial is one violation whatever the causes
    inconsistent = 0
    if matched.any():
        est = estimate_batch(
            model, readings[matched], eps, plan.norm, sigma=plan.sigma, gamma=False
        )
        d = weighted(est.poses - poses[matched], part.radius)
        errors[matched] = norm_values(d, plan.norm)
        inconsistent = int((~est.consistent).sum())
        bad[np.flatnonzero(matched)[~est.consistent]] = True
    with np.errstate(invalid="ignore"):
        bad |= errors > bound * (1.0 + 1e-9)  # NaN rows are already counted as mismatched
    finite = errors[np.isfinite(errors)]
    mismatched = int((~matched).sum())
    ratio = float(finite.max() / bound) if finite.size and math.isfinite(bound) else math.inf
    return ConveyorValidation(
        trials,
        int(bad.sum()),
        bound,
        eps,
        errors,
        ratio,
        float(reading_err.max()) if reading_err.size else math.nan,
        mismatched,
        inconsistent,
        float(bias),
    )
