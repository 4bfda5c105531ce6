"""Conveyor validation in pybullet: the part rides the belt past fixed vertical beams.

Each trial draws a true pose in the sigma-ball, a scan phase and per-scan jitter, and
moves the part along the belt direction b past the plan's beams, sampled by scans at
``scan_rate``: one vertical ray per beam per scan, every scan of a batch of trials in
``rayTestBatch`` calls of at most :data:`sim.physics.scene.MAX_RAYS_PER_BATCH` rays. As in
:mod:`sim.physics.beams`, the part stays at its nominal pose and each ray is moved by the
inverse pose (a rigid motion keeps what a ray hits).

Timing, as :mod:`planner.conveyor.beams` states it: scan j is triggered at
``t_j = (j + phase) / f`` and stamped with the belt position ``v t_j`` (with an
encoder, ``floor(v t_j encoder) / encoder``); its beams are sampled at ``t_j + e_j``,
``e_j`` uniform in ``[-jitter, jitter]``. An event is reported at the first scan that
shows the new state, centred by ``- v / (2 f)`` (``+ 1 / (2 encoder)``). Entries become
readings ``p + b . start`` and exits ``-p - b . start`` (the records' conventions).

The estimate is the planner's (:func:`planner.estimation.estimate.estimate_batch` on the exact
reading model, :class:`planner.conveyor.model.BeamModel`: each record's line meets its
edge's line, or its arc's circle), and every error is checked against the finite-sigma
certificate of the readings (:func:`planner.conveyor.model.certify_readings`) at
``eps + ray_slack``. The part is meshed by :func:`belt_mesh`: arcs on their circles,
and a band of small triangles along the outline over a coarse core. Bullet's
ray-triangle test (``btTriangleRaycastCallback``) accepts a hit when ``(v_i - p) x (v_j
- p) . N >= -1e-4 |N|^2`` for each triangle edge, N the unnormalised normal: where
every barycentric coordinate is at least ``-1e-4``, up to ``1e-4 max_i |2 v_i - v_j -
v_k|`` off the triangle. The ray slack is that (with :data:`RAY_SLACK_FACTOR`) over the
band triangles the beams can hit, plus the arcs' chord sagitta, over the least slope
``|n . b|`` of the plan's crossings over the ball; it must stay below
:data:`MAX_SLACK_EPS` eps, or the world refuses to check
(docs/theory/conveyor.md#theory-conveyor-arcs). A trial whose beams do not report the
plan's crossings counts as a violation; one whose readings no pose explains is
counted apart, as inconsistent (planar validate's verdict). A ``bias`` is added to
every reading after the scans (a fault injected on purpose, as ``--bias`` in
:class:`sim.physics.beams.NoiseModel`), so that one can see the verdict change.

The campaign runs it as its other worlds (:func:`sim.campaigns.campaign.run_campaign`): a
:class:`ConveyorWorld` is the plan as the campaign sees it (its JSON, its bound, its
verdict per row, its summary keys) and a :class:`ConveyorRunner` its trial function,
one per worker. Trial i draws its true pose, then its scan phase, then its jitter from
its own stream (child i of ``SeedSequence(seed)``), so its row does not depend on the
workers, the executor or the chunks. Its row has the campaign's columns
(:func:`sim.campaigns.rows.trial_fields` of its kind's pose space, the planar one): ``gamma`` is
Gamma of the readings at ``eps_used``,
``gamma_certified`` the bound, ``model_gap`` the largest |reading - exact reading|,
``outside_noise`` a reading error above ``eps_used``, ``missing`` every reading of a
trial whose beams saw other crossings than the plan's, and ``violation`` an error above
the bound (within 1e-9 relative) or a mismatched trial
(:meth:`ConveyorWorld.trial_flags`). With ``noise="adversarial"`` the readings are
the thesis's adversary's (:func:`planner.estimation.adversary.adversary`): within
``eps_used`` of the exact readings, the worst a scan timing the bound allows could
give, with the estimate as far from the truth as S lets it be.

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
from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import shapely
from scipy.spatial import cKDTree

from planner.conveyor.beams import belt_axes, crossing_slopes, exact_crossings
from planner.conveyor.io import conveyor_plan_from_json, conveyor_plan_to_json
from planner.conveyor.model import certify_readings
from planner.conveyor.plan import ConveyorPlan
from planner.core.displacement import gamma, motion_bound, norm_values, witness
from planner.core.pose import weighted
from planner.estimation.adversary import adversary
from planner.estimation.estimate import estimate_batch
from planner.kinds import CONVEYOR
from planner.raycast import sample_ball
from sim.campaigns.rows import TrialBlock, trial_fields, uniform_poses
from sim.campaigns.seeding import spawned_generators
from sim.defaults import ARC_MESH_SAGITTA
from sim.defaults import thickness as default_thickness
from sim.errors import SimError
from sim.physics.beams import NoiseModel
from sim.physics.scene import BulletWorld, Scene, prism_mesh

__all__ = [
    "ConveyorValidation",
    "ConveyorWorld",
    "ConveyorRunner",
    "validate_conveyor",
    "scan_readings",
    "ray_slack",
    "RAY_SLACK_FACTOR",
    "MAX_SLACK_EPS",
    "BeltMesh",
    "BeltScene",
    "belt_mesh",
    "WORLD",
    "NOISE_KINDS",
    "BOUND_RTOL",
]

#: The campaign's name for this world (``campaign.json``, ``summary.json``).
WORLD = "conveyor"
#: The noise kinds a conveyor campaign runs: the scans as read, or the adversary's.
NOISE_KINDS = ("uniform", "adversarial")
#: An error within this relative excess of the bound is not a violation (rounding).
BOUND_RTOL = 1e-9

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
        Trials run; trials whose error broke the bound, or that saw other crossings
        than the plan's (inconsistent trials are counted apart).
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

    Of the planar scene's prism (:func:`sim.physics.scene.prism_mesh`), over all its
    top triangles: what conveyor validation used before its own mesh; the belt's slack is
    :attr:`BeltMesh.reading_slack`, from the band triangles its beams can hit.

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


# -- the belt's mesh: arcs on their circles, small triangles along the outline --------
#: Largest Bullet ray slack accepted, as a fraction of eps (issue 23): above it the run
#: cannot check the bound and says so.
MAX_SLACK_EPS = 0.1
# Triangles per pybullet body (one body's index count is bounded).
_TRIANGLES_PER_BODY = 30_000
# Outline vertices at most (memory and build time of the belt's mesh).
_MAX_OUTLINE_VERTICES = 200_000


@dataclass(frozen=True, eq=False)
class BeltMesh:
    """The top face a conveyor trial scans, and how far off the part its readings can be.

    The face is two overlapping layers: the part shrunk by ``band`` (a coarse
    triangulation, whose triangles Bullet's tolerance cannot stretch past the outline:
    their slack is below ``band``), and a band along the outline ``1.2 band`` wide, both
    its sides sampled every ``band``: its triangles are small, so the slack they leave
    past the outline is too.

    Attributes
    ----------
    bodies : list of (numpy.ndarray, numpy.ndarray)
        Vertices (relative to the centroid, at z = ``thickness``) and triangles of each
        pybullet body.
    thickness : float
    sagitta : float
        Largest sag of the arcs' chords (arcs are meshed on their circles).
    band : float
    triangle_slack : float
        Largest distance off a band triangle that Bullet's test can still accept, over
        the triangles within the ball's motion of a beam: ``RAY_SLACK_FACTOR max_i
        |2 v_i - v_j - v_k|`` (the inflated triangle's corners).
    slope : float
        The least ``|n . b|`` of the plan's crossings over the ball.
    note : str
        What the mesh holds, in words (``summary.json``'s ``mesh_note``).

    Examples
    --------
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> m = belt_mesh(plan)
    >>> len(m.bodies), round(m.band, 6), m.note[:44]
    (2, 0.012382, 'top face: a core and a 0.0149 mm band of sma')
    """

    bodies: list
    thickness: float
    sagitta: float
    band: float
    triangle_slack: float
    slope: float
    note: str

    @property
    def reading_slack(self) -> float:
        """How far a reading can move along its beam for the mesh: ``(triangle slack +
        sagitta) / slope``."""
        return (self.triangle_slack + self.sagitta) / self.slope


def _outline_points(part, sagitta: float, band: float) -> np.ndarray:
    """The outline with arcs on their circles, no edge longer than ``band``."""
    v = part.fine_vertices(sagitta)
    nxt = np.roll(v, -1, axis=0)
    pieces = np.maximum(np.ceil(np.hypot(*(nxt - v).T) / band).astype(int), 1)
    out = [v[i] + (nxt[i] - v[i]) * (np.arange(k)[:, None] / k) for i, k in enumerate(pieces)]
    return np.vstack(out)


def _triangles(polygon) -> np.ndarray:
    """Constrained Delaunay triangles of a polygon, shape (t, 3, 2)."""
    tris = shapely.constrained_delaunay_triangles(polygon)
    return np.array([np.asarray(t.exterior.coords)[:3] for t in tris.geoms]).reshape(-1, 3, 2)


def _ccw(loop: np.ndarray) -> np.ndarray:
    x, y = loop.T
    area = float((x * np.roll(y, -1) - np.roll(x, -1) * y).sum())
    return loop if area > 0 else loop[::-1]


def _zip(outer: np.ndarray, inner: np.ndarray, how: str) -> np.ndarray:
    """A strip of triangles between two loops, each step advancing one of them: the one
    whose next vertex comes first by arc length (``how="length"``), whose next diagonal
    is shorter (``"diagonal"``), or the outer one once the inner has reached the vertex
    nearest the next outer one (``"nearest"``)."""
    n, m = len(outer), len(inner)

    def fraction(loop):
        d = np.hypot(*(np.roll(loop, -1, axis=0) - loop).T)
        return np.concatenate([[0.0], np.cumsum(d)]) / d.sum()

    fo, fi = fraction(outer), fraction(inner)
    if how == "nearest":
        near = cKDTree(inner).query(outer)[1].astype(float)
        # Unwrapped and monotone: the inner index each outer vertex pairs with.
        step = np.diff(near, prepend=near[0])
        step = np.where(step < -m / 2, step + m, np.where(step > m / 2, step - m, step))
        guide = np.maximum.accumulate(np.cumsum(step))
        guide = np.append(np.minimum(guide, m), m)
    out, i, j = [], 0, 0
    while i < n or j < m:
        a, b = outer[i % n], inner[j % m]
        if j == m:
            step_outer = True
        elif i == n:
            step_outer = False
        elif how == "length":
            step_outer = fo[i + 1] <= fi[j + 1]
        elif how == "nearest":
            step_outer = guide[i + 1] <= j
        else:
            step_outer = np.hypot(*(outer[(i + 1) % n] - b)) <= np.hypot(*(inner[(j + 1) % m] - a))
        if step_outer:
            out.append((a, outer[(i + 1) % n], b))
            i += 1
        else:
            out.append((a, inner[(j + 1) % m], b))
            j += 1
    return np.array(out, float)


def _tiles(tri: np.ndarray, area: float) -> bool:
    """Whether triangles all turn counter-clockwise and add up to ``area`` (then they
    tile the region of that area they lie in, with no overlap)."""
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return bool((area2 > 0).all() and abs(area2.sum() / 2.0 - area) <= 1e-9 * area + 1e-300)


def _band_triangles(outline: np.ndarray, rings: list) -> np.ndarray | None:
    """Triangles of the band between the outline and its one inner ring, (t, 3, 2).

    The two loops, both counter-clockwise and sampled every band width, are zipped into
    a strip (:func:`_zip`). The strip is a triangulation of the band when every triangle
    turns counter-clockwise and their areas add up to the band's, which is checked
    (:func:`_tiles`); of the strips that pass, the one with the smallest triangles is
    kept. None when no strip passes (or with another number of rings than
    one: a part narrower than the band somewhere).
    """
    if len(rings) != 1:
        return None
    outer, inner = _ccw(outline), _ccw(np.asarray(rings[0], float))
    inner = np.roll(inner, -int(np.argmin(np.hypot(*(inner - outer[0]).T))), axis=0)
    area = shapely.Polygon(outer, [inner]).area
    # Of the strips that tile the band, the one of the smallest triangles.
    strips = [_zip(outer, inner, how) for how in ("length", "diagonal", "nearest")]
    strips = [t for t in strips if _tiles(t, area)]
    if not strips:
        # No strip: the band's constrained Delaunay triangulation (slower, exact).
        tri = _triangles(shapely.Polygon(outer, [inner]))
        strips = [_ccw_triangles(tri)] if _tiles(_ccw_triangles(tri), area) else []
    return min(strips, key=lambda t: float(_inflation(t).max())) if strips else None


def _ccw_triangles(tri: np.ndarray) -> np.ndarray:
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    flip = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    return np.where(flip[:, None, None], tri[:, ::-1], tri)


def _inflation(tri: np.ndarray) -> np.ndarray:
    """How far past each triangle Bullet's test accepts a hit (module docstring)."""
    corner = 2.0 * tri - tri.sum(axis=1, keepdims=True) + tri  # 2 v_i - v_j - v_k
    return RAY_SLACK_FACTOR * np.hypot(corner[..., 0], corner[..., 1]).max(axis=1)


def _near_line(tri: np.ndarray, point: np.ndarray, normal: np.ndarray, reach: float):
    """Triangles within ``reach`` of the line through ``point`` with unit ``normal``."""
    d = (tri - point) @ normal
    return (np.abs(d).min(axis=1) <= reach) | (d.min(axis=1) * d.max(axis=1) <= 0)


def belt_mesh(plan: ConveyorPlan, thickness: float | None = None) -> BeltMesh:
    """Mesh the plan's part for the belt: arcs on their circles, small triangles along
    the outline (:class:`BeltMesh`), and the slack Bullet's tolerance leaves there.

    Arcs are meshed with chords sagging at most ``min(ARC_MESH_SAGITTA R, eps / 1000)``.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> m = belt_mesh(plan)
    >>> bool(m.reading_slack < 0.01 * plan.eps), m.sagitta
    (True, 0.0)
    """
    part = plan.part
    R = part.radius
    h = motion_bound(plan.sigma, plan.norm)
    b, a = belt_axes(plan.direction_deg)
    slopes = [
        crossing_slopes(part, exact_crossings(part, bm["offset"], b, a), b, plan.sigma, plan.norm)
        for bm in plan.beams
    ]
    slope = float(min(float(s.min()) for s in slopes if len(s)))
    sagitta = min(ARC_MESH_SAGITTA * R, 1e-3 * plan.eps) if part.has_arcs else 0.0
    reach_r = R + part.boundary_slack
    # A core triangle's slack is at most RAY_SLACK_FACTOR 2 diam <= 4.2e-4 R: the core
    # shrunk by more never reaches past the outline.
    band = 1.25 * RAY_SLACK_FACTOR * 4.0 * reach_r
    perimeter = float(np.hypot(*(np.roll(part.vertices, -1, axis=0) - part.vertices).T).sum())
    spacing = max(band, perimeter / _MAX_OUTLINE_VERTICES)
    outline = _outline_points(part, sagitta, spacing) - part.centroid
    outer = shapely.Polygon(outline)
    core = outer.buffer(-1.1 * band, quad_segs=2).simplify(0.05 * band)
    inner = outer.buffer(-1.2 * band, quad_segs=2)
    pieces = [g for g in getattr(inner, "geoms", [inner]) if not g.is_empty]
    rings = [np.asarray(shapely.segmentize(g.exterior, spacing).coords)[:-1] for g in pieces]
    band_tri = _band_triangles(outline, rings)
    if band_tri is None:
        raise SimError(
            "belt mesh: the band along the outline did not triangulate on its own "
            "vertices (a feature narrower than the band?): cannot check this part"
        )
    core_tri = np.zeros((0, 3, 2))
    for g in getattr(core, "geoms", [core]):
        if not g.is_empty:
            core_tri = np.concatenate([core_tri, _triangles(g)])
    if len(core_tri) and not float(_inflation(core_tri).max()) < band:
        raise SimError("belt mesh: a core triangle's ray slack reaches past the outline")
    # The band triangles the beams can hit: within the ball's motion of a beam's line.
    reach = h * (1.0 + part.boundary_slack / R) + 2.0 * spacing
    near = np.zeros(len(band_tri), bool)
    for bm in plan.beams:
        near |= _near_line(band_tri, bm["offset"] * a - part.centroid, a, reach)
    infl = _inflation(band_tri)
    slack = float(infl[near].max()) if near.any() else 0.0
    thick = float(thickness) if thickness else default_thickness(R)
    bodies = []
    for tri in [core_tri] + [
        band_tri[k : k + _TRIANGLES_PER_BODY] for k in range(0, len(band_tri), _TRIANGLES_PER_BODY)
    ]:
        if not len(tri):
            continue
        # Counter-clockwise seen from above: the face's normal points up, at the beams.
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        flip = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
        tri = np.where(flip[:, None, None], tri[:, ::-1], tri)
        verts = np.column_stack([tri.reshape(-1, 2), np.full(3 * len(tri), thick)])
        bodies.append((verts, np.arange(3 * len(tri)).reshape(-1, 3)))
    what = (
        f"arcs on their circles (chords sagging <= {sagitta:.3g} {part.units}), "
        if part.has_arcs
        else ""
    )
    note = (
        f"{what}top face: a core and a {1.2 * band:.3g} {part.units} band of small "
        f"triangles along the outline ({len(outline)} outline vertices, "
        f"{len(band_tri) + len(core_tri)} triangles)"
    )
    return BeltMesh(bodies, thick, sagitta, band, slack, slope, note)


class BeltScene(BulletWorld):
    """The headless pybullet world of one :class:`BeltMesh` (static bodies, no table).

    Examples
    --------
    >>> import numpy as np
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> with BeltScene(plan.part, belt_mesh(plan)) as scene:
    ...     frac, _ = scene.ray_test([[20.0, 12.5, 10.0], [41.0, 12.5, 10.0]],
    ...                              [[20.0, 12.5, -1.0], [41.0, 12.5, -1.0]])
    >>> np.isfinite(frac).tolist()
    [True, False]
    """

    def __init__(self, part, mesh: BeltMesh) -> None:
        super().__init__()
        pybullet = self._pb
        self.part = part
        self.thickness = mesh.thickness
        self.mesh_note = mesh.note
        self.body_ids = []
        for verts, faces in mesh.bodies:
            shape = self.client.createCollisionShape(
                pybullet.GEOM_MESH,
                vertices=verts.tolist(),
                indices=faces.ravel().tolist(),
                flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
            )
            pos = [*part.centroid, 0.0]
            self.body_ids.append(self.client.createMultiBody(0, shape, basePosition=pos))
        self.part_id = self.body_ids[0]


def _timing(plan: ConveyorPlan) -> tuple[float, float, float, float | None]:
    t = plan.timing
    if not t.get("speed") or not t.get("scan_rate"):
        raise SimError("conveyor validation needs a plan made with speed and scan_rate")
    if t.get("speed_tolerance") and not t.get("encoder"):
        raise SimError("conveyor validation simulates a known belt speed (no speed_tolerance)")
    return float(t["speed"]), float(t["scan_rate"]), float(t.get("jitter") or 0.0), t.get("encoder")


def _scans(plan: ConveyorPlan) -> np.ndarray:
    """The scan numbers j of a pass: from the beam row ahead of the part to behind it."""
    speed, rate, _, _ = _timing(plan)
    part = plan.part
    b, _ = belt_axes(plan.direction_deg)
    along = part.vertices @ b
    h = motion_bound(plan.sigma, plan.norm)
    margin = 2.0 * h + 2.0 * speed / rate + 0.01 * part.radius
    # X runs from the beam row ahead of the part to behind it (trace o a - X b).
    j0 = math.floor((-(along.max() + margin)) * rate / speed)
    j1 = math.ceil((-(along.min() - margin)) * rate / speed)
    return np.arange(j0, j1 + 1)


def _draw_timing(rng, trials: int, scans: int, jitter: float) -> tuple[np.ndarray, np.ndarray]:
    """Scan phases (B,) and jitters (B, S): from one generator for all trials, or from
    each trial's own (a sequence of B generators: a campaign's per-trial streams)."""
    if isinstance(rng, np.random.Generator):
        phase = rng.random(trials)
        e = rng.uniform(-jitter, jitter, size=(trials, scans)) if jitter > 0 else None
    else:
        if len(rng) != trials:
            raise SimError(f"{len(rng)} generators for {trials} poses")
        phase = np.array([g.random() for g in rng])
        e = np.array([g.uniform(-jitter, jitter, scans) for g in rng]) if jitter > 0 else None
    return phase, np.zeros((trials, scans)) if e is None else e.reshape(trials, scans)


def scan_readings(
    plan: ConveyorPlan, scene: Scene, poses: np.ndarray, rng
) -> tuple[np.ndarray, np.ndarray]:
    """Quantised readings of the plan's beams for each true pose.

    ``rng`` is one generator, which draws every pose's scan phase and then every jitter,
    or one generator per pose (a campaign's per-trial streams), each drawing its pose's
    phase and then its jitters.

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
    scans = _scans(plan)
    phase, e = _draw_timing(rng, B, len(scans), jitter)
    t = (scans[None, :] + phase[:, None]) / rate  # (B, S) stamps' times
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


class ConveyorWorld:
    """A conveyor plan as :func:`sim.campaigns.campaign.run_campaign` runs it: a campaign's world.

    What the campaign asks of a plan, for a conveyor: its JSON (``plan.json``, and
    what each worker rebuilds it from), its readings and pose, the bound each trial is
    held to (the certificate at ``eps_used``), its verdict on a row
    (:meth:`trial_flags`), its runner (:meth:`runner`) and its summary keys
    (:meth:`summary_extras`). The plan is the JSON's, read back, in the parent as in
    every worker, so that all compute the same numbers to the bit.

    Parameters
    ----------
    plan : ConveyorPlan
        Made with ``speed`` and ``scan_rate`` (and a known speed).

    Attributes
    ----------
    plan : ConveyorPlan
    eps_used, ray_slack, bound : float
        The plan's eps plus the slack; Bullet's ray slack along the beams; the
        certificate at ``eps_used`` (``inf`` if it does not close).
    eps, gamma, gamma_certified : float
        ``eps_used``; Gamma of the readings at it; ``bound``.
    model : BeamModel
    mesh : BeltMesh
        What the trials scan, and the slack it leaves.
    rays_per_trial : int
        Scans per pass times beams (what sizes the campaign's chunks).

    Raises
    ------
    SimError
        A plan without timing, or with an unknown belt speed.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> w = ConveyorWorld(plan)
    >>> w.world, w.count, w.kind.name, bool(w.eps_used > plan.eps), bool(w.bound >= w.gamma)
    ('conveyor', 4, 'conveyor', True, True)
    >>> ConveyorWorld.from_json(w.to_json()).bound == w.bound, w.rays_per_trial > w.count
    (True, True)
    """

    world = WORLD
    #: The plan's kind (its pose space, and its world: :func:`sim.worlds.world_for`).
    kind = CONVEYOR
    #: The campaign's beam modes (the beams are sampled by scans) and pose modes.
    modes = ("scan",)
    poses = ("uniform",)

    def __init__(self, plan: ConveyorPlan) -> None:
        _timing(plan)
        self._json = conveyor_plan_to_json(plan)
        plan = self.plan = conveyor_plan_from_json(self._json)
        part = plan.part
        # Arcs on their circles, small triangles where the beams cross the outline; the
        # slack Bullet's tolerance leaves there, from those triangles (issue 23).
        self.mesh = belt_mesh(plan)
        self.ray_slack = self.mesh.reading_slack
        if not self.ray_slack < MAX_SLACK_EPS * plan.eps:
            raise SimError(
                f"cannot check this layout: Bullet's ray slack on its mesh is "
                f"{self.ray_slack / plan.eps:.3g} eps, not below {MAX_SLACK_EPS:g} eps "
                f"({self.mesh.note})"
            )
        self.eps_used = plan.eps + self.ray_slack
        self.model = CONVEYOR.reading_model(plan)
        self.bound = certify_readings(part, plan.probes, self.eps_used, plan.sigma, plan.norm)
        self.gradients = plan.gradients
        self.gamma = float(gamma(self.gradients, self.eps_used, plan.norm))
        self.rays_per_trial = len(_scans(plan)) * len(plan.beams)

    @classmethod
    def from_json(cls, text: str) -> ConveyorWorld:
        """The world of a ``probe-plan-conveyor/1`` text (:meth:`to_json`)."""
        return cls(conveyor_plan_from_json(text))

    def to_json(self) -> str:
        """The plan's ``probe-plan-conveyor/1`` JSON."""
        return self._json

    @property
    def part(self):
        """The plan's part."""
        return self.plan.part

    @property
    def sigma(self) -> float:
        """The plan's sigma."""
        return self.plan.sigma

    @property
    def norm(self) -> str:
        """The plan's norm."""
        return self.plan.norm

    @property
    def eps(self) -> float:
        """The eps every reading is held to: ``eps_used``."""
        return self.eps_used

    @property
    def count(self) -> int:
        """Readings per trial (every crossing of every beam)."""
        return len(self.plan.probes)

    @property
    def gamma_certified(self) -> float:
        """The bound every trial is held to."""
        return self.bound

    @property
    def certified(self) -> bool:
        """True when the bound closed."""
        return math.isfinite(self.bound)

    @property
    def certificate(self) -> SimpleNamespace:
        """What the summary says of the certificate (its ``note``)."""
        note = None if self.certified else "no finite certificate at eps_used"
        return SimpleNamespace(note=note)

    def witness(self):
        """The vertex of S at ``eps_used`` that attains Gamma (drawn in the error plot)."""
        return witness(self.gradients, self.eps_used, self.part.radius, self.norm)

    def runner(self, noise: NoiseModel, estimator: str = "consistent") -> ConveyorRunner:
        """A runner of this world's trials (it owns a pybullet scene: close it)."""
        return ConveyorRunner(self, noise, estimator)

    def noise(self, kind: str = "uniform", bias: float = 0.0) -> NoiseModel:
        """The campaign's noise settings: ``kind`` and ``bias`` at ``eps_used``."""
        return NoiseModel(self.eps_used, kind, float(bias))

    @staticmethod
    def trial_flags(block: TrialBlock) -> tuple[np.ndarray, np.ndarray]:
        """The ``ratio`` and ``violation`` columns a block's own numbers imply.

        ``ratio`` is ``error / gamma``; a violation is an error above the bound (within
        :data:`BOUND_RTOL`) or a NaN error (its beams saw other crossings than the
        plan's); an inconsistent trial (no pose explains its readings) is counted apart,
        as planar validate counts it: the conveyor's verdict, which a resumed campaign
        holds the rows on disk to.

        Examples
        --------
        >>> from sim.campaigns.trial import CSV_FIELDS
        >>> cols = {k: np.zeros(3) for k in CSV_FIELDS}
        >>> cols.update(error=[0.5, 0.5, 2.0], gamma=[1.0] * 3, gamma_certified=[1.1] * 3)
        >>> cols.update(consistent=[True, False, True])
        >>> ratio, bad = ConveyorWorld.trial_flags(TrialBlock(cols))
        >>> ratio.tolist(), bad.tolist()  # the inconsistent trial is counted apart
        ([0.5, 0.5, 2.0], [False, False, True])
        """
        error, bound = block["error"], block["gamma_certified"]
        g = block["gamma"]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.isfinite(g) & (g > 0), error / g, np.nan)
            over = np.isfinite(bound) & ~(error <= bound * (1.0 + BOUND_RTOL))
        # As planar validate: inconsistent trials are counted apart (the summary's
        # ``inconsistent``), a violation is an error above the bound; a trial whose
        # beams saw other crossings than the plan's has no error (NaN): a violation.
        return ratio, over

    def summary_extras(self, acc, noise: NoiseModel) -> dict:
        """The conveyor's keys of ``summary.json``, beside ``probe-validate/1``'s."""

        def num(x):
            return float(x) if x is not None and math.isfinite(x) else None

        held = "gamma_certified" if self.certified else "none (no finite certificate)"
        return {
            "world": WORLD,
            "held_to": held,
            "bound": num(self.bound),
            "eps": self.plan.eps,
            "eps_used": self.eps_used,
            "ray_slack": self.ray_slack,
            "bias": noise.bias,
            "mismatched": acc.incomplete,
            "mesh_note": self.mesh.note,
            "max_error": num(acc.max_error),
            "max_reading_error": acc.stats()["max_model_gap"],
        }

    def plot(self, path) -> None:
        """Draw the layout (``plan.png``)."""
        from planner.conveyor.plot import plot_conveyor

        plot_conveyor(self.plan, path)


class ConveyorRunner:
    """Runs trials of one :class:`ConveyorWorld` in one pybullet scene (one per worker).

    Parameters
    ----------
    world : ConveyorWorld
    noise : NoiseModel
        ``kind`` uniform (the readings as scanned, plus ``bias``) or adversarial.
    estimator : str

    Raises
    ------
    SimError
        Another noise kind, or a dropout (every scan is read).

    Examples
    --------
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> plan = plan_conveyor(Part.builtin("rectangle"), 20.0, 0.3, speed=200.0, scan_rate=1000.0)
    >>> world = ConveyorWorld(plan)
    >>> runner = world.runner(world.noise())
    >>> block = runner.run_block([0, 1], spawned_generators(0, [0, 1]))
    >>> block["trial"].tolist(), block["violation"].tolist(), block["missing"].tolist()
    ([0, 1], [False, False], [0, 0])
    >>> bool((block["model_gap"] <= world.eps_used).all())
    True
    >>> runner.close()
    >>> world.runner(NoiseModel(0.1, "gaussian"))
    Traceback (most recent call last):
    ...
    sim.errors.SimError: conveyor noise must be one of uniform, adversarial, got 'gaussian'
    """

    def __init__(self, world: ConveyorWorld, noise: NoiseModel, estimator: str = "consistent"):
        if noise.kind not in NOISE_KINDS:
            raise SimError(
                f"conveyor noise must be one of {', '.join(NOISE_KINDS)}, got {noise.kind!r}"
            )
        if noise.dropout:
            raise SimError("conveyor trials read every scan: no dropout")
        self.world = self.strategy = world
        self.noise = noise
        self.estimator = estimator
        self.fields = trial_fields(world.kind.pose)
        self.names = world.kind.pose.coordinates
        self.scene = BeltScene(world.part, world.mesh)
        self._witness = None

    @property
    def rays_per_trial(self) -> int:
        """Rays one trial casts (the campaign's chunks are a ray batch of them)."""
        return self.world.rays_per_trial

    def draw_poses(self, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """True poses (B, 3), uniform in the sigma-ball, one from each stream."""
        w = self.world
        return uniform_poses(rngs, w.sigma, w.part.radius, w.norm, w.kind.pose)

    def run_block(
        self, indices: Sequence[int], rngs: Sequence[np.random.Generator], poses=None
    ) -> TrialBlock:
        """Run trials ``indices``, trial b on ``rngs[b]``: its pose (unless ``poses``
        gives them), then its scan phase and jitters. The scans of the block go to
        pybullet in ray batches of at most ``_TRIALS_PER_GROUP`` trials."""
        w, plan = self.world, self.world.plan
        rngs = list(rngs)
        truths = self.draw_poses(rngs) if poses is None else np.asarray(poses, float)
        truths = truths.reshape(-1, len(self.names))
        B, k = len(truths), w.count
        readings = np.full((B, k), np.nan)
        matched = np.zeros(B, bool)
        for lo in range(0, B, _TRIALS_PER_GROUP):
            hi = min(lo + _TRIALS_PER_GROUP, B)
            readings[lo:hi], matched[lo:hi] = scan_readings(
                plan, self.scene, truths[lo:hi], rngs[lo:hi]
            )
        exact = w.model.readings(truths)
        est = np.full((B, len(self.names)), np.nan)
        consistent = np.zeros(B, bool)  # a mismatched trial has no estimate
        if self.noise.kind == "adversarial":
            readings[matched], est[matched], consistent[matched] = self._adversary(
                truths[matched], exact[matched]
            )
        else:
            # After the scans, so the draws (and every unbiased number) stay the seed's.
            readings = readings + self.noise.bias
            if matched.any():
                e = estimate_batch(
                    w.model, readings[matched], w.eps_used, w.norm, self.estimator,
                    sigma=w.sigma, gamma=False,
                )  # fmt: skip
                est[matched], consistent[matched] = e.poses, e.consistent
        gaps = np.where(matched, np.abs(readings - exact).max(axis=1, initial=0.0), np.nan)
        errors = norm_values(weighted(est - truths, w.part.radius), w.norm)
        cols = {"trial": np.asarray(indices, np.int64)}
        cols.update({f"{c}_true": truths[:, i] for i, c in enumerate(self.names)})
        cols.update({f"{c}_est": est[:, i] for i, c in enumerate(self.names)})
        cols.update(
            error=errors,
            gamma=np.full(B, w.gamma),
            ratio=np.zeros(B),
            consistent=consistent,
            gamma_certified=np.full(B, w.bound),
            outside_noise=np.nan_to_num(gaps, nan=0.0) > w.eps_used,
            violation=np.zeros(B, bool),
            missing=np.where(matched, 0, k),
            model_gap=gaps,
        )
        block = TrialBlock(cols, self.fields)
        block.columns["ratio"], block.columns["violation"] = w.trial_flags(block)
        return block

    def _adversary(self, truths: np.ndarray, exact: np.ndarray):
        """Readings within ``eps_used`` of the exact ones, and the estimate that explains
        them as far from the truth as S allows (the thesis's adversary)."""
        w = self.world
        if not len(truths):
            return exact, np.zeros((0, 3)), np.zeros(0, bool)
        if self._witness is None:
            try:
                self._witness = w.witness().weighted
            except ValueError:
                msg = "adversarial noise needs a bounded S: this layout has none"
                raise SimError(msg) from None
        noisy, est = adversary(w.model, truths, exact, w.eps_used, w.sigma, w.norm, self._witness)
        residual = np.abs(w.model.readings(est) - noisy).max(axis=1)
        return noisy, est, residual <= w.eps_used * (1.0 + BOUND_RTOL)

    def close(self) -> None:
        """Disconnect the scene; calling it again is harmless."""
        self.scene.close()


def validate_conveyor(
    plan: ConveyorPlan,
    trials: int = 2000,
    seed: int = 0,
    surface: bool = False,
    bias: float = 0.0,
    noise: str = "uniform",
) -> ConveyorValidation:
    """Run ``trials`` conveyor passes in pybullet, in memory, and hold every error to the
    certificate (the campaign's trials: :class:`ConveyorRunner` on trial i's own stream).

    Parameters
    ----------
    plan : ConveyorPlan
        Made with ``speed`` and ``scan_rate`` (and a known speed).
    trials : int
    seed : int
        Seeds the poses, phases and jitter (results depend on nothing else): trial i
        draws from child i of ``SeedSequence(seed)``, as in a campaign.
    surface : bool
        Draw true poses on the sigma-ball's surface (the hardest poses).
    bias : float
        Added to every reading after the scans, in the part's units (a fault to inject:
        beyond the slack left under the bound it breaks the verdict).
    noise : {"uniform", "adversarial"}
        The readings as scanned, or the adversary's within ``eps_used``.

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

    A 2 mm bias on every reading is caught: no pose explains the readings (every trial
    inconsistent); a violation is an error above the bound, counted apart:

    >>> bad = validate_conveyor(plan, trials=10, seed=2, bias=2.0)
    >>> over = int((bad.errors > bad.bound).sum())
    >>> bad.inconsistent, bad.to_dict()["bias"], bad.violations == over
    (10, 2.0, True)
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise SimError(f"trials must be a positive integer, got {trials!r}")
    if isinstance(bias, bool) or not isinstance(bias, (int, float)) or not math.isfinite(bias):
        raise SimError(f"bias must be a finite number, got {bias!r}")
    world = ConveyorWorld(plan)
    runner = world.runner(world.noise(noise, bias))
    try:
        rngs = spawned_generators(seed, range(trials))
        poses = None
        if surface:
            R = world.part.radius
            poses = [sample_ball(g, 1, world.sigma, R, world.norm, surface=True)[0] for g in rngs]
        block = runner.run_block(np.arange(trials), rngs, poses)
    finally:
        runner.close()
    errors = block["error"]
    finite = errors[np.isfinite(errors)]
    bound = world.bound
    ratio = float(finite.max() / bound) if finite.size and math.isfinite(bound) else math.inf
    gaps = block["model_gap"][np.isfinite(block["model_gap"])]
    mismatched = block["missing"] > 0
    return ConveyorValidation(
        trials,
        int(block["violation"].sum()),
        bound,
        world.eps_used,
        errors,
        ratio,
        float(gaps.max()) if gaps.size else math.nan,
        int(mismatched.sum()),
        int((~block["consistent"] & ~mismatched).sum()),
        float(bias),
    )
