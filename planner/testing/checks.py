"""Named checks of a plan of any kind, each one property, and :func:`check_plan` of them all.

In the style of gymnasium's ``utils/env_checker.py``: every ``check_*`` function tests
one property of a plan and raises ``AssertionError`` whose message starts with the
check's name and names the probe that fails; :func:`check_plan` runs them in order.
Each accepts a plan object (planar, spatial or conveyor) or a plan dict read from a
file (the part then comes from the file itself), and re-derives what it checks with
the oracles of :mod:`planner.testing.oracles`, not with the code that made the plan.

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
>>> check_plan(s)
>>> d = s.to_dict()
>>> d["probes"][0]["start"] = [-100.0, -100.0]  # moved off the part
>>> check_plan(d)
Traceback (most recent call last):
...
AssertionError: check_probes_valid: probe 0 (feature 0) misses the part at the nominal pose
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.conveyor.beams import belt_axes
from planner.conveyor.model import BeamModel, readings_drift
from planner.core.displacement import gamma as primal_gamma
from planner.errors import PartError, PlanError
from planner.planar.arc_model import PlanModel
from planner.planar.reading_model import ReadingModel
from planner.spatial.reading_model import MeshReadingModel
from planner.testing.oracles import (
    ball_extremes,
    beam_crossings,
    boundary_crossings,
    displaced_vertices,
    dual_gamma,
    feature_hits,
    first_hits,
    sample_ball,
)
from planner.testing.plans import PlanView, load_any, plan_view

__all__ = [
    "check_probes_valid",
    "check_contacts_and_gradients",
    "check_gamma_primal_dual",
    "check_json_round_trip",
    "check_drift_bound",
    "check_stored_claims",
    "check_plan",
]

#: Samples of the sigma-ball (besides its extreme poses) a check casts every probe at.
SAMPLES = 48
# Readings of the oracle and of the plan's model agree to rounding: both are exact.
_READING_RTOL = 1e-8
# Stored contacts agree with the oracle's hit within this many part radii (the loaders'
# own tolerance).
_CONTACT_RTOL = 1e-6
# Central differences with steps of this many R (weighted): rounding and truncation both
# stay below 1e-9 relative, far under the tolerance.
_FD_STEP = 1e-6
_FD_TOL = 1e-6


# -- targets and casting ----------------------------------------------------------------
def _int(p: dict, key: str, default: int = -1) -> int:
    value = p.get(key, default)
    return int(value) if isinstance(value, int | float) and not isinstance(value, bool) else -2


# Each kind's oracle: what a probe targets, how the exact geometry is cast at a pose, the
# plan's own model, and the slides across a beam, behind one table (_ORACLES), as
# trimesh keeps its ray intersectors behind one interface.
def _planar_target(v: PlanView, i: int) -> int:
    feature = _int(v.probes[i], "feature")
    if feature >= 0:
        return feature
    edge = _int(v.probes[i], "edge")
    return int(v.part.edge_feature[edge]) if 0 <= edge < v.part.n_edges else -2


def _spatial_target(v: PlanView, i: int) -> int:
    patch = _int(v.probes[i], "patch")
    return patch if patch >= 0 else _int(v.probes[i], "facet")


def _conveyor_target(v: PlanView, i: int) -> int:
    # The edge on a line feature; n_edges + k on arc k (boundary_crossings' keys).
    edge = _int(v.probes[i], "edge")
    if v.part.has_arcs and 0 <= edge < v.part.n_edges:
        k = _planar_target(v, i)
        if 0 <= k < len(v.part.boundary) and v.part.boundary[k].kind == "arc":
            return v.part.n_edges + k
    return edge


def _planar_name(v: PlanView, i: int) -> str:
    return f"feature {_target(v, i)}"


def _spatial_name(v: PlanView, i: int) -> str:
    return f"{'patch' if _int(v.probes[i], 'patch') >= 0 else 'facet'} {_target(v, i)}"


def _conveyor_name(v: PlanView, i: int) -> str:
    key = _target(v, i)
    what = f"arc {key - v.part.n_edges}" if key >= v.part.n_edges else f"edge {key}"
    return f"{what}, {v.probes[i].get('kind')}"


def _planar_cast(v: PlanView, w: np.ndarray, S: np.ndarray, L: np.ndarray):
    t, hit = feature_hits(v.part, v.unweighted(w), S, L)
    return t, hit, np.array([hit[i] == _target(v, i) for i in range(len(S))])


def _spatial_cast(v: PlanView, w: np.ndarray, S: np.ndarray, L: np.ndarray):
    t, face = first_hits(displaced_vertices(v.part, w), v.part.faces, S, L)
    ok = np.zeros(len(S), bool)
    hit = face.copy()
    for i in range(len(S)):
        if face[i] < 0:
            continue
        if _int(v.probes[i], "patch") >= 0:
            hit[i] = v.part.patches.face_patch[face[i]]
        else:
            hit[i] = v.part.facets.face_facet[face[i]]
        ok[i] = hit[i] == _target(v, i)
    return t, hit, ok


def _conveyor_cast(v: PlanView, w: np.ndarray, S: np.ndarray, L: np.ndarray):
    # The j-th crossing of the record's beam line with the moved polygon.
    belt, _ = belt_axes(float(v.data["conveyor"]["direction_deg"]))
    moved = v.part.transformed(v.unweighted(w))
    k = len(S)
    t, hit, ok = np.full(k, np.inf), np.full(k, -1), np.zeros(k, bool)
    for i in range(k):
        if v.part.has_arcs:  # arcs on their circles, not on the polygon's chords
            dist, edges, entry = boundary_crossings(v.part, v.unweighted(w), S[i], L[i], belt)
        else:
            dist, edges, entry = beam_crossings(moved, S[i], L[i], belt)
        j = v.beam_position(i)
        if j < len(edges):
            t[i], hit[i] = dist[j], edges[j]
            is_entry = v.probes[i].get("kind") == "entry"
            ok[i] = edges[j] == _target(v, i) and bool(entry[j]) == is_entry
    return t, hit, ok


def _planar_model(v: PlanView, S: np.ndarray, L: np.ndarray):
    edges = np.array([_int(p, "edge") for p in v.probes])
    if v.part.has_arcs:
        feats = np.array([_target(v, i) for i in range(len(S))])
        if any(v.part.boundary[f].kind == "arc" for f in feats):
            return PlanModel(v.part, S, L, edges, feats)
    return ReadingModel(v.part, S, L, edges)


def _spatial_model(v: PlanView, S: np.ndarray, L: np.ndarray):
    return MeshReadingModel(v.part, S, L, sigma=v.sigma, norm=v.norm)


def _beam_model(v: PlanView, S: np.ndarray, L: np.ndarray):
    edges = np.array([_int(p, "edge") for p in v.probes])
    if v.part.has_arcs:  # each record's edge line, or its arc's circle
        feats = np.array([_int(p, "feature") for p in v.probes])
        return BeamModel(v.part, S, L, edges, feats)
    return ReadingModel(v.part, S, L, edges)


def _across_plane(p: np.ndarray, beam: np.ndarray, R: float) -> list:
    u = np.array([-beam[1], beam[0]])
    return [[u[0], u[1], (u[1] * p[0] - u[0] * p[1]) / R]]


def _across_space(p: np.ndarray, beam: np.ndarray, R: float) -> list:
    basis = np.linalg.svd(beam[None])[2][1:]  # two unit vectors across the beam
    return [np.concatenate([u, np.cross(p, u) / R]) for u in basis]


@dataclass(frozen=True)
class _Oracle:
    target: Callable  # (view, i) -> the probe's own feature, facet/patch or edge
    name: Callable  # (view, i) -> how a message names that target
    cast: Callable  # (view, w, S, L) -> readings, what was hit, on target
    model: Callable  # (view, S, L) -> the plan's own exact reading model
    across: Callable  # (contact, beam, R) -> pose functionals of a slide across the beam


_ORACLES = {
    "planar": _Oracle(_planar_target, _planar_name, _planar_cast, _planar_model, _across_plane),
    "spatial": _Oracle(_spatial_target, _spatial_name, _spatial_cast, _spatial_model,
                       _across_space),
    "conveyor": _Oracle(_conveyor_target, _conveyor_name, _conveyor_cast, _beam_model,
                        _across_plane),
}  # fmt: skip


def _target(v: PlanView, i: int) -> int:
    """Probe i's own target: feature (planar), facet or patch (spatial), edge (conveyor)."""
    return _ORACLES[v.kind].target(v, i)


def _target_name(v: PlanView, i: int) -> str:
    return _ORACLES[v.kind].name(v, i)


def _rays(v: PlanView, check: str) -> tuple[np.ndarray, np.ndarray]:
    n = v.pose.dim - len(v.pose.rotation_names)  # a point's coordinates: 2 or 3
    try:
        S, L = v.vectors("start"), v.vectors("direction")
        assert S.shape == (len(v.probes), n) and L.shape == S.shape
    except (KeyError, TypeError, ValueError, AssertionError):
        raise AssertionError(f"{check}: a probe's start or direction is not {n} numbers") from None
    length = np.linalg.norm(L, axis=1)
    bad = np.flatnonzero(~(length > 0))
    if len(bad):
        raise AssertionError(f"{check}: probe {bad[0]} has no direction")
    return S, L / length[:, None]


def _cast(v: PlanView, w: np.ndarray, S: np.ndarray, L: np.ndarray):
    """The oracle at one weighted pose: per probe (reading, what it hit, on target?)."""
    return _ORACLES[v.kind].cast(v, w, S, L)


def _model(v: PlanView, S: np.ndarray, L: np.ndarray):
    """The plan's own exact reading model of the stored probes."""
    return _ORACLES[v.kind].model(v, S, L)


def _functionals(v: PlanView, L: np.ndarray) -> np.ndarray:
    """Per probe, the linear pose functionals whose extremes are its worst poses: its
    reading (the gradient) and the slide of its contact across the beam."""
    R = v.part.radius
    out = []
    try:
        G, C = v.vectors("gradient"), v.vectors("contact") - v.part.centroid
    except (KeyError, TypeError, ValueError):
        return np.zeros((0, v.dim))
    for g, p, beam in zip(G, C, L, strict=True):
        if len(g) == v.dim:
            out.append(g)
        out.extend(_ORACLES[v.kind].across(p, beam, R))
    return np.array(out, float).reshape(-1, v.dim)


def _poses(v: PlanView, L: np.ndarray, samples: int, seed: int) -> np.ndarray:
    """Weighted poses: nominal, the ball's extremes, each probe's worst, then samples."""
    rng = np.random.default_rng(seed)
    return np.vstack(
        [
            np.zeros((1, v.dim)),
            ball_extremes(v.sigma, v.norm, v.dim, _functionals(v, L)),
            sample_ball(rng, samples, v.sigma, v.norm, v.dim),
        ]
    )


def _where(w: np.ndarray) -> str:
    if not np.any(w):
        return "at the nominal pose"
    return f"at the weighted pose {np.round(w, 6).tolist()}"


# -- the checks -------------------------------------------------------------------------
def check_probes_valid(plan, samples: int = SAMPLES, seed: int = 0) -> None:
    """Every probe's first hit is on its own target over the sigma-ball, reading as the
    plan's reading model says.

    Poses: the nominal one, the ball's vertices and largest rotations, each probe's
    worst poses (its reading and its contact's slide across the beam at their extremes)
    and ``samples`` random ones (half on the ball's surface). At each, every probe's ray
    is cast exactly against the displaced part (:mod:`planner.testing.oracles`).

    Parameters
    ----------
    plan : plan object or dict
    samples : int
        Random poses besides the extreme ones.
    seed : int

    Raises
    ------
    AssertionError
        Naming the check, the probe, what it hit instead (or that it missed) and where.

    Examples
    --------
    >>> from planner import Part, plan
    >>> d = plan(Part.builtin("rectangle"), 0.3, 0.025).to_dict()
    >>> check_probes_valid(d)
    >>> P = d["probes"]
    >>> j = next(j for j, p in enumerate(P) if p["feature"] != P[0]["feature"])
    >>> P[0]["start"], P[0]["direction"] = P[j]["start"], P[j]["direction"]  # j's beam
    >>> check_probes_valid(d)
    Traceback (most recent call last):
    ...
    AssertionError: check_probes_valid: probe 0 (feature 0) first hits feature ... nominal pose
    """
    name = "check_probes_valid"
    v = plan_view(plan)
    S, L = _rays(v, name)
    W = _poses(v, L, samples, seed)
    cast = [_cast(v, w, S, L) for w in W]
    for w, (t, hit, ok) in zip(W, cast, strict=True):
        bad = np.flatnonzero(~ok)
        if len(bad):
            i = int(bad[0])
            what = "misses the part" if not math.isfinite(t[i]) else f"first hits {hit[i]}"
            if math.isfinite(t[i]):
                kind = {"planar": "feature", "spatial": "facet", "conveyor": "edge"}[v.kind]
                if v.kind == "spatial" and _int(v.probes[i], "patch") >= 0:
                    kind = "patch"
                what = f"first hits {kind} {hit[i]}"
                if v.kind == "conveyor" and hit[i] == _target(v, i):
                    what = f"crosses its edge the other way (not as {v.probes[i]['kind']})"
            raise AssertionError(f"{name}: probe {i} ({_target_name(v, i)}) {what} {_where(w)}")
    try:
        model = _model(v, S, L).readings(v.unweighted(W))
    except (IndexError, ValueError) as exc:
        raise AssertionError(f"{name}: the plan's reading model cannot be built ({exc})") from None
    tol = _READING_RTOL * v.part.radius
    for b, (t, _, _) in enumerate(cast):
        off = np.abs(model[b] - t)
        bad = np.flatnonzero(~(off <= tol))
        if len(bad):
            i = int(bad[0])
            raise AssertionError(
                f"{name}: probe {i} ({_target_name(v, i)}) reads {t[i]:.12g} by ray casting "
                f"but {model[b, i]:.12g} by the plan's reading model {_where(W[b])}"
            )


def check_contacts_and_gradients(plan, step: float = _FD_STEP) -> None:
    """Each probe's stored contact is where its ray meets the part, and its stored
    gradient the central difference of the oracle's reading.

    Parameters
    ----------
    plan : plan object or dict
    step : float
        Finite-difference step, in part radii (weighted coordinates).

    Raises
    ------
    AssertionError
        Naming the check, the probe and the stored and re-derived values.

    Examples
    --------
    >>> from planner import Part, plan
    >>> d = plan(Part.builtin("rectangle"), 0.3, 0.025).to_dict()
    >>> check_contacts_and_gradients(d)
    >>> d["probes"][2]["gradient"][2] += 1e-3
    >>> check_contacts_and_gradients(d)
    Traceback (most recent call last):
    ...
    AssertionError: check_contacts_and_gradients: probe 2 (feature 1) stores gradient [...] but ...
    """
    name = "check_contacts_and_gradients"
    v = plan_view(plan)
    S, L = _rays(v, name)
    R = v.part.radius
    t0, hit, ok = _cast(v, np.zeros(v.dim), S, L)
    for i in range(len(S)):
        p = v.probes[i]
        if not ok[i]:
            raise AssertionError(
                f"{name}: probe {i} ({_target_name(v, i)}) does not reach its target at the "
                "nominal pose"
            )
        contact = S[i] + t0[i] * L[i]
        stored = np.asarray(p.get("contact", []), float)
        if stored.shape != contact.shape or not np.linalg.norm(stored - contact) <= (
            _CONTACT_RTOL * R
        ):
            raise AssertionError(
                f"{name}: probe {i} ({_target_name(v, i)}) stores contact "
                f"{np.round(stored, 9).tolist()} but its ray meets the part at "
                f"{np.round(contact, 9).tolist()}"
            )
    h = step * R
    fd = np.zeros((len(S), v.dim))
    for j in range(v.dim):
        e = np.zeros(v.dim)
        e[j] = h
        fd[:, j] = (_cast(v, e, S, L)[0] - _cast(v, -e, S, L)[0]) / (2 * h)
    for i in range(len(S)):
        g = np.asarray(v.probes[i].get("gradient", []), float)
        if g.shape != fd[i].shape or not np.abs(g - fd[i]).max() <= _FD_TOL * (
            1 + np.abs(fd[i]).max()
        ):
            raise AssertionError(
                f"{name}: probe {i} ({_target_name(v, i)}) stores gradient "
                f"{np.round(g, 9).tolist()} but finite differences give "
                f"{np.round(fd[i], 9).tolist()}"
            )


def check_gamma_primal_dual(plan) -> None:
    """Gamma from the vertices of S equals Gamma from the dual (the gauge of conv(+-g)
    by linear programs), and both equal the plan's stored Gamma.

    The primal is :func:`planner.core.displacement.gamma` on the stored gradients of the
    planned coordinates; the dual is :func:`planner.testing.oracles.dual_gamma`. A
    conveyor plan with an unknown belt speed stores a 4-D Gamma, so only primal and dual
    of the pose are compared there.

    Raises
    ------
    AssertionError
        Naming the check and the three values.

    Examples
    --------
    >>> from planner import Part, plan
    >>> d = plan(Part.builtin("rectangle"), 0.3, 0.025, norm="inf").to_dict()
    >>> check_gamma_primal_dual(d)
    >>> d["gamma"] *= 0.9
    >>> check_gamma_primal_dual(d)
    Traceback (most recent call last):
    ...
    AssertionError: check_gamma_primal_dual: the plan stores Gamma 0.055... but its probes give ...
    """
    name = "check_gamma_primal_dual"
    v = plan_view(plan)
    try:
        G = v.vectors("gradient")[:, list(v.dofs)]
    except (KeyError, TypeError, ValueError, IndexError):
        raise AssertionError(f"{name}: a probe's gradient is not {v.dim} numbers") from None
    # A probe bounds |g . w| <= 2 eps_i with its own eps (the plan's where it has none):
    # the rows scaled to the common eps, |(eps / eps_i) g . w| <= 2 eps.
    own = [p.get("eps", v.eps) if isinstance(p, dict) else v.eps for p in v.probes]
    if not all(isinstance(e, int | float) and not isinstance(e, bool) and e > 0 for e in own):
        raise AssertionError(f"{name}: a probe's eps is not a positive number")
    G = G * (v.eps / np.asarray(own, float))[:, None]
    primal = primal_gamma(G, v.eps, v.norm)
    dual = dual_gamma(G, v.eps, v.norm)
    both = f"(primal {primal:.12g}, dual {dual:.12g})"
    if math.isinf(primal) != math.isinf(dual) or (
        math.isfinite(primal) and not abs(primal - dual) <= 1e-7 * primal
    ):
        raise AssertionError(f"{name}: Gamma by vertex enumeration and by the dual differ {both}")
    conv = v.data.get("conveyor") or {}
    if v.kind == "conveyor" and conv.get("speed_tolerance") is not None and not conv.get("encoder"):
        return
    stored = v.stored_gamma
    if math.isinf(stored) != math.isinf(primal) or (
        math.isfinite(primal) and not abs(stored - primal) <= 1e-9 * primal
    ):
        raise AssertionError(
            f"{name}: the plan stores Gamma {stored:.12g} but its probes give {primal:.12g} {both}"
        )


def _same_probes(name: str, v: PlanView, back: PlanView) -> None:
    if len(back.probes) != len(v.probes):
        raise AssertionError(f"{name}: {len(v.probes)} probes became {len(back.probes)}")
    # A patch probe reads any triangle of its patch: losing the patch changes its target.
    keys = ("facet", "face", "patch") if v.kind == "spatial" else ("edge",)
    R = v.part.radius
    for i, (p, q) in enumerate(zip(v.probes, back.probes, strict=True)):
        # A probe-plan/1 file's probes have feature -1: the loader names their feature.
        own = ("feature",) if v.kind == "planar" and p.get("feature", -1) >= 0 else ()
        for key in keys + own:
            if p.get(key, -1) != q.get(key, -1):  # -1: no patch (the key is left out)
                raise AssertionError(
                    f"{name}: probe {i}'s {key} {p.get(key, -1)!r} came back as {q.get(key, -1)!r}"
                )
        for key in ("start", "direction", "contact", "gradient"):
            a, b = np.asarray(p[key], float), np.asarray(q[key], float)
            # Positions to 1e-9 R, unit directions and gradients to 1e-9 of their size.
            scale = R if key in ("start", "contact") else max(1.0, float(np.abs(a).max()))
            if a.shape != b.shape or not np.abs(a - b).max() <= 1e-9 * scale:
                raise AssertionError(
                    f"{name}: probe {i}'s {key} {np.round(a, 12).tolist()} came back as "
                    f"{np.round(b, 12).tolist()}"
                )


def check_json_round_trip(plan) -> None:
    """The plan written as JSON and read back by its kind's loader has the same probes
    (targets, starts, directions, contacts, gradients) and the same Gamma.

    A plan dict is read by the loader first (which re-derives and re-checks every
    probe), then written and read again.

    Raises
    ------
    AssertionError
        Naming the check and the first field that differs, or the loader's refusal.

    Examples
    --------
    >>> from planner import Part, plan
    >>> d = plan(Part.builtin("rectangle"), 0.3, 0.025).to_dict()
    >>> check_json_round_trip(d)
    >>> d["probes"][1]["contact"][0] += 0.01
    >>> check_json_round_trip(d)
    Traceback (most recent call last):
    ...
    AssertionError: check_json_round_trip: the loader refuses the plan (plan: probe 1 does not ...)
    """
    name = "check_json_round_trip"
    v = plan_view(plan)
    try:
        first = v.obj if v.obj is not None else load_any(v.data, v.kind)
        text = json.dumps(first.to_dict(), allow_nan=False)
        back = load_any(text, v.kind)
    except (PlanError, PartError) as exc:
        raise AssertionError(f"{name}: the loader refuses the plan ({exc})") from None
    except ValueError as exc:  # json.dumps of NaN or infinity
        raise AssertionError(f"{name}: the plan is not strict JSON ({exc})") from None
    b = plan_view(back.to_dict())
    _same_probes(name, v, b)
    g0, g1 = v.stored_gamma, b.stored_gamma
    if math.isinf(g0) != math.isinf(g1) or (math.isfinite(g0) and not abs(g0 - g1) <= 1e-9 * g0):
        raise AssertionError(f"{name}: Gamma {g0:.12g} came back as {g1:.12g}")


def check_stored_claims(plan) -> None:
    """What the plan file claims of itself agrees with what its probes give: the
    certified bound and flag (re-derived by the kind's loader), Gamma_all no larger than
    the probes' Gamma, and a lower bound no larger than the count.

    A loader recomputes the certificate and so never shows a forged one; a file read by
    anything else would (found by review: ``gamma_certified`` set to 0.001 passed).

    Raises
    ------
    AssertionError
        Naming the check and the claim that does not hold.

    Examples
    --------
    >>> from planner import Part, plan
    >>> d = plan(Part.builtin("rectangle"), 0.3, 0.025).to_dict()
    >>> check_stored_claims(d)
    >>> d["gamma_certified"] = 0.001
    >>> check_stored_claims(d)
    Traceback (most recent call last):
    ...
    AssertionError: check_stored_claims: the file claims gamma_certified 0.001, its probes give ...
    """
    name = "check_stored_claims"
    v = plan_view(plan)
    d = v.data
    try:
        obj = v.obj if v.obj is not None else load_any(d, v.kind)
    except (PlanError, PartError) as exc:
        raise AssertionError(f"{name}: the loader refuses the plan ({exc})") from None
    derived = obj.gamma_certified
    derived = math.inf if derived is None else float(derived)
    claimed = d.get("gamma_certified")
    claimed = math.inf if claimed is None else claimed
    if not isinstance(claimed, int | float) or (
        math.isinf(claimed) != math.isinf(derived)
        or (math.isfinite(derived) and not abs(claimed - derived) <= 1e-9 * derived)
    ):
        raise AssertionError(
            f"{name}: the file claims gamma_certified {claimed!r}, its probes give {derived:.12g}"
        )
    if "certified" in d and bool(d["certified"]) != math.isfinite(derived):
        raise AssertionError(f"{name}: the file claims certified {d['certified']!r}")
    g_all, g = d.get("gamma_all"), v.stored_gamma
    if g_all is not None and not (isinstance(g_all, int | float) and g_all <= g * (1 + 1e-9)):
        raise AssertionError(f"{name}: gamma_all {g_all!r} is above the probes' Gamma {g:.12g}")
    # A conveyor's bound is on the layout's cost (beams weighted by their costs, from an
    # LP relaxation: a rounding above it is no claim); a probe plan's is on its count.
    bound = d.get("lower_bound")
    most = float(d["cost"]) if "cost" in d else float(len(v.probes))
    if bound is not None and not (
        isinstance(bound, int | float) and 0 <= bound <= most * (1 + 1e-6)
    ):
        raise AssertionError(f"{name}: lower bound {bound!r} is not within 0..{most:g}")


def _drift_of(v: PlanView, obj):
    if v.kind != "conveyor":
        return obj.certificate.drift
    # As its certificate bounds it (not stored): edges' lines, arcs' circles.
    return readings_drift(obj.part, obj.probes, obj.sigma, obj.norm)


def check_drift_bound(plan, samples: int = SAMPLES, seed: int = 0) -> None:
    """At sampled poses of the sigma-ball, each probe's gradient (the exact model's
    weighted Jacobian) stays within the certificate's drift bound of the nominal one,
    in the 2-norm and per coordinate.

    The drift is the plan's certificate's (a conveyor plan's is recomputed, as its
    certificate is: it is not stored); a plan dict is read by its loader first.

    Raises
    ------
    AssertionError
        Naming the check, the probe, the drift found and the bound.

    Examples
    --------
    >>> from planner import Part, plan
    >>> check_drift_bound(plan(Part.builtin("rectangle"), 0.3, 0.025))
    """
    name = "check_drift_bound"
    v = plan_view(plan)
    try:
        obj = v.obj if v.obj is not None else load_any(v.data, v.kind)
    except (PlanError, PartError) as exc:
        raise AssertionError(f"{name}: the loader refuses the plan ({exc})") from None
    o = plan_view(obj)  # the loader's re-derived probes
    S, L = _rays(o, name)
    drift = _drift_of(o, obj)
    G = o.vectors("gradient")
    W = _poses(o, L, samples, seed)
    J = _model(o, S, L).weighted_jacobian(o.unweighted(W))
    dev = J - G[None]
    if drift.components.shape[1] != dev.shape[2]:
        dev = dev[..., list(o.dofs)]
    length = np.linalg.norm(dev, axis=2)
    slack = 1e-12 * (1 + np.abs(G).max())
    for i in range(len(S)):
        b = int(np.argmax(length[:, i]))
        if not length[b, i] <= drift.norm[i] * (1 + 1e-9) + slack:
            raise AssertionError(
                f"{name}: probe {i} ({_target_name(o, i)})'s gradient moves by "
                f"{length[b, i]:.9g} {_where(W[b])}, above its drift bound {drift.norm[i]:.9g}"
            )
        per = np.abs(dev[:, i]).max(axis=0)
        over = np.flatnonzero(~(per <= drift.components[i] * (1 + 1e-9) + slack))
        if len(over):
            j = int(over[0])
            raise AssertionError(
                f"{name}: probe {i} ({_target_name(o, i)})'s gradient coordinate {j} moves by "
                f"{per[j]:.9g}, above its drift bound {drift.components[i, j]:.9g}"
            )


def check_plan(plan, samples: int = SAMPLES, seed: int = 0) -> None:
    """Run every check on a plan of any kind; the first that fails raises.

    In order: :func:`check_probes_valid`, :func:`check_contacts_and_gradients`,
    :func:`check_gamma_primal_dual`, :func:`check_json_round_trip`,
    :func:`check_stored_claims`, :func:`check_drift_bound`. A plan whose fields cannot
    be read at all (a sigma of infinity, an unknown norm) fails as ``check_plan``.

    Parameters
    ----------
    plan : Strategy, SpatialStrategy, ConveyorPlan or dict
        A plan object, or a plan dict read from a file (``probe-plan/1``,
        ``probe-plan/2``, ``probe-plan-conveyor/1``).
    samples : int
        Random poses of the sigma-ball for the sampling checks (besides its extremes).
    seed : int

    Raises
    ------
    AssertionError
        Its message starts with the failing check's name and names the probe.

    Examples
    --------
    >>> from planner.conveyor.plan import plan_conveyor
    >>> from planner.planar.part import Part
    >>> p = plan_conveyor(Part.builtin("rectangle"), 30.0, 0.3, eps=0.1, resolution=1.0)
    >>> check_plan(p)
    >>> d = p.to_dict()
    >>> d["probes"][3]["start"][1] += 100.0  # the beam's line moved off the part
    >>> check_plan(d)
    Traceback (most recent call last):
    ...
    AssertionError: check_probes_valid: probe 3 (edge ..., exit) misses the part at the nominal pose
    """
    try:
        v = plan_view(plan)
        for field in ("sigma", "eps"):
            value = getattr(v, field)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{field} must be a positive finite number, got {value!r}")
        check_probes_valid(v, samples, seed)
        check_contacts_and_gradients(v)
        check_gamma_primal_dual(v)
    except (PlanError, PartError, ValueError, OverflowError) as exc:
        # Fields no check can read (found by review: sigma inf gave 'math domain error').
        raise AssertionError(f"check_plan: the plan's fields cannot be checked ({exc})") from None
    check_json_round_trip(v)
    check_stored_claims(v)
    check_drift_bound(v, samples, seed)
