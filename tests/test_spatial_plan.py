"""Spatial plans: Gamma in 6-D against LPs, the covers, probe-plan/2, the certificate
against exact ray casting, and the pybullet_data meshes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from scipy.optimize import linprog

from planner.certificate.bound import certified_gamma
from planner.certificate.spatial import spatial_drift
from planner.core.displacement import gamma, gamma_dual, vertices, witness
from planner.cover import CoverProblem, best_with_k, solve
from planner.errors import PlanError, UnobservableError
from planner.spatial.mesh import Mesh
from planner.spatial.probes import spatial_candidates
from planner.spatial.strategy import SCHEMA_V2, SpatialStrategy, plan_mesh
from planner.testing import check_plan, displaced_vertices, first_hits, sample_ball

DATA = Path(pybullet_data.getDataPath())
EPS = 0.025


@pytest.fixture(scope="module")
def pocket():
    return spatial_candidates(Mesh.builtin("block-pocket"), 0.5)


def lp_gamma(G, eps, norm):
    """max ||w||_m over |G w| <= 2 eps by linear programs (the 1-norm over sign vectors)."""
    A = np.vstack([G, -G])
    b = np.full(len(A), 2 * eps)
    d = G.shape[1]
    if norm == "inf":
        objectives = list(np.eye(d))
    else:
        signs = np.array(np.meshgrid(*[[1, -1]] * (d - 1), indexing="ij")).reshape(d - 1, -1).T
        objectives = [np.concatenate([[1], s]) for s in signs]
    best = 0.0
    for c in objectives:
        res = linprog(-c, A_ub=A, b_ub=b, bounds=[(None, None)] * d, method="highs")
        best = max(best, -res.fun)
    return best


@pytest.mark.parametrize("norm", ["1", "inf"])
def test_gamma_6d_matches_linear_programs(pocket, norm):
    rng = np.random.default_rng(0)
    for size in (6, 9, 20, len(pocket)):
        G = pocket.gradients[rng.choice(len(pocket), size, replace=False)]
        g = gamma(G, EPS, norm)
        if not math.isfinite(g):
            continue
        assert g == pytest.approx(lp_gamma(G, EPS, norm), rel=1e-7)


def test_gamma_6d_primal_equals_dual(pocket):
    rng = np.random.default_rng(1)
    for size in (7, 12, len(pocket)):
        G = pocket.gradients[rng.choice(len(pocket), size, replace=False)]
        p, q = gamma(G, EPS, "2"), gamma_dual(G, EPS)
        assert p == pytest.approx(q, rel=1e-7) or (math.isinf(p) and math.isinf(q))


def test_rank_deficient_sets_give_infinite_gamma_without_crashing(pocket):
    one_facet = pocket.gradients[pocket.facets == pocket.facets[0]]
    G = np.vstack([one_facet] * 3)
    assert gamma(G, EPS) == math.inf and gamma_dual(G, EPS) == math.inf
    assert gamma(G, EPS, "inf") == math.inf and vertices(G, EPS) is None
    drift = spatial_drift(
        pocket.mesh,
        pocket.starts[: len(G)],
        pocket.directions[: len(G)],
        pocket.contacts[: len(G)],
        pocket.normals[: len(G)],
        0.5,
    )
    assert certified_gamma(G, drift, EPS, 0.5) == math.inf
    with pytest.raises(ValueError, match="unconstrained"):
        witness(G, EPS, pocket.mesh.radius)
    problem = CoverProblem(G, EPS)
    assert problem.gamma_all == math.inf


@pytest.mark.parametrize("method", ["bg", "greedy", "exact", "auto"])
def test_covers_in_6d_meet_their_target(pocket, method):
    problem = CoverProblem(pocket.gradients, EPS)
    target = 1.1 * problem.gamma_all
    result = solve(problem, target, method=method, seed=0, time_limit=5.0)
    assert gamma(pocket.gradients[result.probes], EPS) <= target * (1 + 1e-9)
    assert result.count >= 6
    if result.lower_bound is not None:
        assert result.lower_bound <= result.count


def test_fixed_k_groups_and_costs_in_6d(pocket):
    problem = CoverProblem(pocket.gradients, EPS)
    k7 = best_with_k(problem, 7, "bg", seed=0, time_limit=5.0)
    assert k7.count <= 7 and math.isfinite(gamma(pocket.gradients[k7.probes], EPS))
    # Groups: every facet's probes together; costs: facets of the pocket cost 3.
    groups = [np.flatnonzero(pocket.facets == f) for f in np.unique(pocket.facets)]
    inside = [bool(pocket.contacts[g][:, 2].max() < 19.9) for g in groups]
    costs = [3.0 if i else 1.0 for i in inside]
    gp = CoverProblem(pocket.gradients, EPS, groups=groups, costs=costs)
    res = solve(gp, 1.5 * gp.gamma_all, method="greedy")
    chosen = set(res.probes.tolist())
    for g in groups:
        assert set(g.tolist()) <= chosen or not set(g.tolist()) & chosen
    assert gamma(pocket.gradients[res.probes], EPS) <= 1.5 * gp.gamma_all * (1 + 1e-9)


def test_plan_mesh_fields_and_json_round_trip(tmp_path):
    s = plan_mesh(Mesh.builtin("l-bracket"), sigma=0.5, eps=EPS, method="greedy")
    check_plan(s)  # every planner.testing check, every triangle in its oracle
    assert s.count == len(s.probes) and s.gradients.shape == (s.count, 6)
    assert s.gamma_all <= s.gamma <= 1.1 * s.gamma_all * (1 + 1e-9)
    assert s.certified and s.gamma <= s.gamma_certified < 2 * s.sigma
    assert set(s.timings) == {"candidates", "pool", "hull", "cover", "certificate"}
    d = json.loads(s.to_json())
    assert d["schema"] == SCHEMA_V2 and d["dim"] == 3
    assert set(d["part"]) == {"name", "units", "source", "centroid", "radius", "vertices", "faces"}
    assert set(d["probes"][0]) == {
        "start",
        "direction",
        "facet",
        "face",
        "contact",
        "normal",
        "gradient",
        "eps",  # the reading bound it was certified with: the plan's (nothing fitted)
    }
    assert all(p["eps"] == d["eps"] for p in d["probes"])
    for key in ("gamma", "gamma_all", "gamma_certified", "lower_bound", "candidates", "elapsed_s"):
        assert key in d
    path = tmp_path / "plan.json"
    s.save(path)
    back = SpatialStrategy.load(path)
    assert back.count == s.count
    assert np.allclose(back.gradients, s.gradients, rtol=0, atol=1e-12)
    assert back.gamma == pytest.approx(s.gamma, rel=1e-12)
    assert back.gamma_certified == pytest.approx(s.gamma_certified, rel=1e-9)
    w = s.witness()
    assert w.gamma == pytest.approx(s.gamma, rel=1e-9) and w.displacement.shape == (6,)


def test_large_plans_cover_the_class_hull_pool_with_the_whole_sets_gamma_all(monkeypatch):
    import planner.spatial.strategy as spatial_plan_mod
    from planner.spatial.shapes import pin_plate

    mesh = pin_plate(3, 3)
    whole = plan_mesh(mesh, sigma=0.5, eps=EPS, method="greedy")
    monkeypatch.setattr(spatial_plan_mod, "POOL_ABOVE", 10)
    pooled = plan_mesh(mesh, sigma=0.5, eps=EPS, method="greedy")
    note = [n for n in pooled.notes if n.startswith("pool:")]
    assert len(note) == 1 and f"of {whole.n_candidates} candidates" in note[0]
    assert not any(n.startswith("pool:") for n in whole.notes)
    assert pooled.n_candidates == whole.n_candidates
    # Gamma_all of the pool is the whole set's; the pooled cover meets the same target.
    assert pooled.gamma_all == pytest.approx(whole.gamma_all, rel=1e-9)
    assert pooled.gamma <= 1.1 * whole.gamma_all * (1 + 1e-9)
    # A count proven on the pool would be no bound for the whole set; the rank is.
    assert pooled.lower_bound == 6 <= whole.lower_bound <= whole.count
    assert pooled.certified


def test_a_tampered_plan_is_refused():
    s = plan_mesh(Mesh.builtin("tetrahedron"), method="greedy")
    d = s.to_dict()
    d["probes"][0]["start"] = (np.array(d["probes"][0]["start"]) + [3.0, 3.0, 3.0]).tolist()
    with pytest.raises(PlanError, match="does not meet face"):
        SpatialStrategy.from_json(d)
    d = s.to_dict()
    d["probes"][0]["facet"] = 99
    with pytest.raises(PlanError, match="facet must be an index"):
        SpatialStrategy.from_json(d)
    with pytest.raises(PlanError, match="probe-plan/2"):
        SpatialStrategy.from_json({"schema": "probe-plan/1"})
    with pytest.raises(PlanError, match="not valid JSON"):
        SpatialStrategy.from_json("{")


def test_bad_plan_inputs_are_one_line_plan_errors():
    m = Mesh.builtin("tetrahedron")
    for kwargs, message in [
        ({"sigma": -1}, "sigma"),
        ({"eps": float("nan")}, "eps"),
        ({"tolerance": 0.1, "max_probes": 3}, "at most one"),
        ({"max_probes": 0}, "max_probes"),
        ({"directions": "sideways"}, "directions"),
    ]:
        with pytest.raises(PlanError, match=message):
            plan_mesh(m, **kwargs)


def exact_readings(mesh, probes, w):
    starts = np.array([p.start for p in probes])
    dirs = np.array([p.direction for p in probes])
    return first_hits(displaced_vertices(mesh, w), mesh.faces, starts, dirs)[0]


def test_certificate_holds_for_exact_readings_along_the_worst_directions():
    """Push pose pairs apart along S's worst vertices until some exact reading differs
    by more than 2 eps: the largest consistent separation never exceeds gamma_certified."""
    s = plan_mesh(Mesh.builtin("block-pocket"), sigma=0.5, eps=EPS, method="greedy")
    mesh, P = s.part, s.probes
    V = vertices(s.gradients, s.eps)
    worst = V[np.argsort(-np.linalg.norm(V, axis=1))[:6]]
    rng = np.random.default_rng(3)
    starts = sample_ball(rng, 6, 0.5 - s.gamma_certified * 0.5)
    worst_sep = 0.0
    for w_t in starts:
        base = exact_readings(mesh, P, w_t)
        for v in worst:
            u = v / np.linalg.norm(v)
            lo, hi = 0.0, 2 * s.gamma_certified
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                r = exact_readings(mesh, P, w_t + mid * u)
                if np.abs(r - base).max() <= 2 * s.eps:
                    lo = mid
                else:
                    hi = mid
            worst_sep = max(worst_sep, lo)
    assert worst_sep <= s.gamma_certified
    # The linear model's Gamma is approached: the bound is not vacuous.
    assert worst_sep >= 0.9 * s.gamma


@pytest.mark.slow
@pytest.mark.parametrize(
    "path,units",
    [
        ("differential/diff_carrier.stl", "mm"),
        ("differential/diff_pinion.stl", "mm"),
        ("differential/diff_arm.stl", "mm"),
        ("differential/diff_motor_cover.stl", "mm"),
        ("quadruped/microtaur/fr12_h101.stl", "m"),
        ("quadruped/microtaur/toe_brake.stl", "m"),
    ],
)
def test_pybullet_meshes_plan_with_finite_gamma(path, units):
    mesh = Mesh.from_file(DATA / path, units=units, slivers="keep")
    if units == "m":
        mesh = mesh.converted("mm")
    s = plan_mesh(mesh, sigma=0.5, eps=EPS, method="greedy")
    assert math.isfinite(s.gamma) and s.gamma <= 1.1 * s.gamma_all * (1 + 1e-9)
    # Every chosen probe passes the sampled SE(3) check with exact ray casting.
    facets = mesh.facets
    starts = np.array([p.start for p in s.probes])
    dirs = np.array([p.direction for p in s.probes])
    target = np.array([p.facet for p in s.probes])
    # A probe on a curved patch may hit any triangle of its patch (planner.spatial.surface_probes).
    patch = np.array([getattr(p, "patch", -1) for p in s.probes])
    on_patch = patch >= 0
    for w in sample_ball(np.random.default_rng(8), 40, 0.5):
        _, face = first_hits(displaced_vertices(mesh, w), mesh.faces, starts, dirs)
        assert (face >= 0).all()
        on_facet = facets.face_facet[face] == target
        in_patch = mesh.patches.face_patch[face] == patch
        assert np.where(on_patch, in_patch, on_facet).all()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["diff_leftshaft.stl", "diff_rightshaft.stl"])
def test_tessellated_shafts_see_their_spin_only_through_facets(name):
    # The cylinder's curved patches hold probes; the spin about the axis is seen only
    # through the tessellation's facets (the mesh is the part), so Gamma is finite but
    # about sigma, and no certificate closes. Planning the other five coordinates
    # gives a far smaller Gamma.
    mesh = Mesh.from_file(DATA / "differential" / name)
    s = plan_mesh(mesh, sigma=0.5, eps=EPS, method="greedy")
    assert math.isfinite(s.gamma) and s.gamma > 0.5 * 0.5
    assert not s.certified
    five = plan_mesh(mesh, sigma=0.5, eps=EPS, method="greedy", dofs="x,y,z,rx,ry")
    assert five.gamma < 0.5 * s.gamma


def test_plot_writes_a_png_with_every_beam(tmp_path):
    s = plan_mesh(Mesh.builtin("block-pocket"), method="greedy")
    path = tmp_path / "plan.png"
    fig = s.plot(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = fig.axes[0]
    # One beam and one normal per probe, and a dashed extension of each short approach.
    solid = [line for line in ax.lines if line.get_linestyle() == "-"]
    dashed = [line for line in ax.lines if line.get_linestyle() == "--"]
    assert len(solid) == 2 * s.count
    assert len(dashed) == sum(p.nominal_reading < 0.3 * s.part.radius for p in s.probes)
    assert f"{s.count} probes" in ax.get_title()


# -- one Strategy family: load_plan, dofs ------------------------------------------------
def test_load_plan_dispatches_on_dim(tmp_path):
    from planner import Part, plan
    from planner.kinds import load_plan
    from planner.planar.strategy import Strategy

    s3 = plan_mesh(Mesh.builtin("tetrahedron"), sigma=0.5, eps=EPS, method="greedy")
    s2 = plan(Part.builtin("rectangle"), sigma=0.5, eps=EPS, method="greedy")
    path = tmp_path / "t.json"
    s3.save(path)
    back = load_plan(path)
    assert isinstance(back, SpatialStrategy) and back.count == s3.count
    assert back.gradients.shape == (s3.count, 6) and back.gamma == pytest.approx(s3.gamma)
    assert isinstance(load_plan(s2.to_json()), Strategy)
    with pytest.raises(PlanError, match="not planar"):
        Strategy.from_json(s3.to_dict())
    with pytest.raises(PlanError, match=r"t\.json"):
        load_plan(str(path).replace("t.json", "t.json.missing").replace(".missing", "") + "x")
    bad = dict(s3.to_dict(), dim=True)
    with pytest.raises(PlanError, match="dim must be 2"):
        load_plan(bad)


def _spinning_candidates(mesh, sigma=0.5):
    """Probes on a cylinder about the mesh's z axis (radial normals) and on its end caps:
    no probe can see a spin about the axis (p x n has no z part anywhere)."""
    from planner.spatial.probes import SpatialCandidates, spatial_gradients

    c = mesh.centroid
    ang = np.deg2rad([0, 50, 130, 200, 260, 320])
    radial = np.stack([np.cos(ang), np.sin(ang), np.zeros(6)], axis=1)
    contacts = [c + 8 * radial + [0, 0, z] for z in (-5.0, 5.0)]
    normals = [radial, radial]
    for sign in (1.0, -1.0):
        cap = c + [[3, 0, 0], [-2, 3, 0], [-2, -3, 0]] + [0, 0, sign * 12]
        contacts.append(cap)
        normals.append(np.tile([0, 0, sign], (3, 1)))
    contacts, normals = np.vstack(contacts), np.vstack(normals)
    dirs = -normals
    k = len(contacts)
    G = spatial_gradients(c, mesh.radius, contacts, dirs, normals)
    zeros = np.zeros(k, int)
    return SpatialCandidates(
        mesh, sigma, "2", contacts + 3 * normals, dirs, zeros, zeros, contacts, normals, G
    )


def test_an_unobservable_spin_is_named_and_dofs_plan_the_rest(monkeypatch):
    import planner.spatial.strategy as sp

    mesh = Mesh.builtin("stepped-shaft")
    cands = _spinning_candidates(mesh)
    monkeypatch.setattr(sp, "spatial_candidates", lambda *a, **k: cands)
    with pytest.raises(UnobservableError) as info:
        plan_mesh(mesh, sigma=0.5, eps=EPS)
    assert str(info.value) == (
        "rotation about the axis (0, 0, 1) through the centroid is not observable by any "
        "probe; plan the other coordinates with dofs='x,y,z,rx,ry'"
    )
    s = plan_mesh(mesh, sigma=0.5, eps=EPS, norm="inf", dofs="x,y,z,rx,ry", method="exact")
    assert s.dofs == (0, 1, 2, 3, 4) and s.to_dict()["dofs"] == ["x", "y", "z", "rx", "ry"]
    # Gamma over the kept coordinates, against linear programs on the projected gradients.
    assert s.gamma_all == pytest.approx(lp_gamma(cands.gradients[:, :5], EPS, "inf"), rel=1e-7)
    G = np.array([p.gradient for p in s.probes])[:, :5]
    assert s.gamma == pytest.approx(lp_gamma(G, EPS, "inf"), rel=1e-7)
    assert math.isfinite(s.gamma) and s.gamma <= 1.1 * s.gamma_all * (1 + 1e-9)
    assert s.witness().displacement.shape == (5,)
    assert s.gamma_certified >= s.gamma * (1 - 1e-9) or not s.certified


def test_unobservable_motions_span_the_null_space():
    from planner.spatial.dofs import describe_motion, unobservable_motions

    rng = np.random.default_rng(5)
    for m in (1, 2, 3):
        G = rng.normal(size=(12, 6 - m)) @ rng.normal(size=(6 - m, 6))
        motions, dropped = unobservable_motions(G)
        assert len(dropped) == m and np.abs(G @ motions.T).max() < 1e-9 * np.abs(G).max()
        assert np.allclose(motions[:, list(dropped)], np.eye(m), atol=1e-9)
    # A rotation about (1, 0, 0) through q: velocity r x (p - q), i.e. t = r x (c - q).
    c, q, R = np.array([1.0, 2.0, 3.0]), np.array([1.0, 5.0, -1.0]), 4.0
    r = np.array([0.5, 0.0, 0.0])
    w = np.concatenate([np.cross(r, c - q), R * r])
    assert describe_motion(w, c, R) == "rotation about the axis (1, 0, 0) through (1, 5, -1)"
    w_screw = w + np.concatenate([0.2 * r, np.zeros(3)])
    assert "screw motion" in describe_motion(w_screw, c, R)
