"""The exact mesh reading model and the 6-DOF estimator.

Oracles: trimesh's own ray-triangle intersection on the mesh moved by
:meth:`Mesh.transformed` (the ray stays put, nothing of the model's inverse-pose trick
is shared), central finite differences for the Jacobians, and the plan's stored
gradients at the nominal pose.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from trimesh.ray.ray_triangle import ray_triangle_id

from planner.estimation.estimate import estimate_batch
from planner.spatial.facets import STORED_RTOL
from planner.spatial.mesh import Mesh, rotation_matrix
from planner.spatial.probes import spatial_candidates
from planner.spatial.reading_model import MeshReadingModel, left_jacobians, rotation_matrices
from planner.spatial.strategy import SpatialStrategy, plan_mesh
from planner.testing import sample_ball

DATA = Path(pybullet_data.getDataPath())
BUILTINS = ["block-pocket", "l-bracket", "tetrahedron", "stepped-shaft"]
SIGMA, EPS = 0.5, 0.025
# Float64 rounding of a ray parameter: a few ulps of the lengths involved.
ULP = np.finfo(float).eps


class _AllTriangles:
    """Stands in for trimesh's r-tree (rtree is not installed): every triangle is a
    candidate of every ray, so trimesh intersects them all."""

    def __init__(self, tri: np.ndarray) -> None:
        flat = tri.reshape(-1, 3)
        self.bounds = np.concatenate([flat.min(axis=0), flat.max(axis=0)])
        self.n = len(tri)

    def intersection(self, bounds):
        return range(self.n)


def trimesh_readings(mesh: Mesh, pose: np.ndarray, starts, dirs) -> np.ndarray:
    """First-hit distances of the rays on the mesh displaced by ``pose`` (NaN: a miss)."""
    # The carrier's sliver triangles (slivers="keep") have zero area: no ray meets one
    # (they lie on the edges of real triangles), but trimesh's barycentric coordinates
    # divide by their area (triangles.py) and, though mostly inf/NaN and rejected, once
    # passed: a hit 2.3 mm along a beam on a sliver 21 mm away. Leave them out.
    tri = mesh.transformed(pose)[mesh.faces[~mesh.degenerate]]
    c = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(c, axis=1)
    normals = np.where(length[:, None] > 0, c / np.where(length > 0, length, 1)[:, None], 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        _, ray, loc = ray_triangle_id(tri, starts, dirs, normals, tree=_AllTriangles(tri))
    out = np.full(len(starts), np.inf)
    np.minimum.at(out, ray, np.linalg.norm(loc - starts[ray], axis=1))
    return np.where(np.isfinite(out), out, np.nan)


def poses_of(mesh: Mesh, w: np.ndarray) -> np.ndarray:
    """Poses (x, y, z, rx, ry, rz) of weighted displacements (x, y, z, R r)."""
    o = np.array(w, float, copy=True)
    o[..., 3:] /= mesh.radius
    return o


class _Probes:
    """Probes of a mesh with what a plan stores about them (start, direction, gradient,
    nominal reading), from a plan or straight from the candidates."""

    def __init__(self, part, sigma, norm, starts, dirs, gradients, nominal) -> None:
        self.part, self.sigma, self.norm = part, sigma, norm
        self.starts, self.dirs = starts, dirs
        self.gradients, self.nominal = gradients, nominal
        self.count = len(starts)

    @classmethod
    def of_plan(cls, s):
        P = s.probes
        starts = np.array([p.start for p in P])
        dirs = np.array([p.direction for p in P])
        return cls(s.part, s.sigma, s.norm, starts, dirs, s.gradients, s.nominal_readings())

    @classmethod
    def of_candidates(cls, mesh, sigma, count, seed):
        c = spatial_candidates(mesh, sigma, "2")
        pick = np.random.default_rng(seed).choice(len(c), count, replace=False)
        nominal = np.linalg.norm(c.contacts[pick] - c.starts[pick], axis=1)
        return cls(mesh, sigma, "2", c.starts[pick], c.directions[pick], c.gradients[pick], nominal)

    def model(self):
        return MeshReadingModel(self.part, self.starts, self.dirs, self.sigma, self.norm)


@pytest.fixture(scope="module")
def plans():
    """Greedy plans of the built-ins (the stepped shaft: 12 of its candidates)."""
    out = {
        n: _Probes.of_plan(plan_mesh(Mesh.builtin(n), SIGMA, EPS, method="greedy"))
        for n in BUILTINS[:3]
    }
    out["stepped-shaft"] = _Probes.of_candidates(Mesh.builtin("stepped-shaft"), SIGMA, 12, 0)
    return out


@pytest.fixture(scope="module")
def carrier():
    """The differential's carrier (2808 faces, slivers kept) and 16 of its candidates."""
    mesh = Mesh.from_file(DATA / "differential/diff_carrier.stl", slivers="keep")
    cands = spatial_candidates(mesh, SIGMA, "2")
    pick = np.random.default_rng(3).choice(len(cands), 16, replace=False)
    return mesh, cands, pick


# -- rotations ------------------------------------------------------------------------
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3))
def test_rotation_matrices_match_rodrigues_and_left_jacobian_is_the_derivative(r):
    r = np.array(r)
    assert np.abs(rotation_matrices(r) - rotation_matrix(r)).max() <= 16 * ULP
    # Q(r + h e_i) Q(r)^T = exp([J_l e_i h]x) + O(h^2): the columns of J_l.
    h = 1e-6
    Q = rotation_matrix(r)
    J = left_jacobians(r)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        D = (rotation_matrix(r + e) - rotation_matrix(r - e)) @ Q.T / (2 * h)
        omega = np.array([D[2, 1], D[0, 2], D[1, 0]])
        # Central differences: truncation ~ h^2, rounding ~ ULP / h.
        assert np.abs(omega - J[:, i]).max() <= 1e-9


# -- readings against trimesh ---------------------------------------------------------
@pytest.mark.parametrize("name", BUILTINS)
def test_nominal_readings_and_gradients_are_the_plans(plans, name):
    s = plans[name]
    m = s.model()
    assert len(m) == s.count and m.dim == 6 and m.part is s.part
    h = m.readings(np.zeros(6))
    assert np.abs(h - s.nominal).max() <= 64 * ULP * s.part.radius
    G = m.weighted_jacobian(np.zeros(6))
    assert G.shape == (s.count, 6)
    assert np.abs(G - s.gradients).max() <= 64 * ULP * np.abs(s.gradients).max()


@pytest.mark.parametrize("name", BUILTINS)
@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(seed=st.integers(0, 2**32 - 1), norm=st.sampled_from(["1", "2", "inf"]))
def test_readings_match_trimesh_over_the_ball(plans, name, seed, norm):
    s = plans[name]
    m = s.model()
    rng = np.random.default_rng(seed)
    # The sigma-ball, and a few poses far outside it (the whole-mesh path).
    w = np.vstack([sample_ball(rng, 4, SIGMA, norm), sample_ball(rng, 2, 20 * SIGMA, norm)])
    o = poses_of(s.part, w)
    h = m.readings(o)
    for b in range(len(o)):
        ref = trimesh_readings(s.part, o[b], m.starts, m.dirs)
        assert (np.isnan(ref) == np.isnan(h[b])).all()
        ok = ~np.isnan(ref)
        # trimesh intersects the moved triangles' planes: both are exact to rounding of
        # coordinates of size ~ |start| + R.
        scale = np.abs(m.starts).max() + s.part.radius
        assert np.abs(h[b, ok] - ref[ok]).max(initial=0) <= 1e3 * ULP * scale
    if norm != "inf":  # the plans are valid over the 2-ball, which holds the 1-ball
        assert np.isfinite(h[:4]).all(), "a valid probe missed the part inside the ball"


def test_readings_match_trimesh_on_the_carrier(carrier):
    mesh, cands, pick = carrier
    m = MeshReadingModel(mesh, cands.starts[pick], cands.directions[pick], sigma=SIGMA)
    assert (
        np.abs(
            m.readings(np.zeros(6))
            - np.linalg.norm(cands.contacts[pick] - cands.starts[pick], axis=1)
        ).max()
        # Contacts come from their facet's plane, readings from the triangle hit: the
        # facets merge triangles within float32 storage noise (STORED_RTOL of the largest
        # coordinate), seen along the beam at incidence above 1/4 (measured: 1.9e-6 mm,
        # one float32 step at 40 mm; the certificate's drift rows bound it).
        <= 4 * STORED_RTOL * np.abs(mesh.vertices).max()
    )
    # Facet normals are averages over coplanar triangles (within NORMAL_ATOL), the
    # model's are the hit triangle's own.
    G = m.weighted_jacobian(np.zeros(6))
    assert np.abs(G - cands.gradients[pick]).max() <= 1e-5 * np.abs(G).max()
    rng = np.random.default_rng(7)
    o = poses_of(mesh, np.vstack([sample_ball(rng, 6, SIGMA), sample_ball(rng, 2, 10 * SIGMA)]))
    h = m.readings(o)
    scale = np.abs(m.starts).max() + mesh.radius
    for b in range(len(o)):
        ref = trimesh_readings(mesh, o[b], m.starts, m.dirs)
        assert (np.isnan(ref) == np.isnan(h[b])).all()
        ok = ~np.isnan(ref)
        assert np.abs(h[b, ok] - ref[ok]).max(initial=0) <= 1e3 * ULP * scale


# -- Jacobians ------------------------------------------------------------------------
def central_differences(m: MeshReadingModel, o: np.ndarray, step: float) -> np.ndarray:
    J = np.empty((*m.readings(o).shape, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = step if i < 3 else step / m.part.radius
        J[..., i] = (m.readings(o + e) - m.readings(o - e)) / (2 * e[i])
    return J


@pytest.mark.parametrize("name", BUILTINS)
def test_jacobian_matches_finite_differences(plans, name):
    s = plans[name]
    m = s.model()
    rng = np.random.default_rng(11)
    # Rotations of a few tenths of a radian too: there the rotation-vector chart's
    # Jacobian differs from the hat map by ~|r| / 2, far above the tolerance.
    w = np.vstack([sample_ball(rng, 20, SIGMA), sample_ball(rng, 10, 0.3 * s.part.radius)])
    o = poses_of(s.part, w)
    step = 1e-6 * s.part.radius
    J, F = m.jacobian(o), central_differences(m, o, step)
    # A ray within `step` of a triangle edge sees a kink: compare where both sides of
    # the difference hit the same face as the centre (the model's own face choice).
    same = np.isfinite(F).all(axis=-1) & np.isfinite(J).all(axis=-1)
    scale = np.abs(J).max(axis=-1, where=same[..., None], initial=1.0)
    # Truncation ~ step^2 |h'''| and rounding ~ ULP |h| / step: both below 1e-6 here.
    err = np.abs(J - F).max(axis=-1) / np.maximum(scale, 1.0)
    assert (err[same] <= 1e-6).mean() >= 0.97, np.sort(err[same])[-5:]
    assert same.mean() >= 0.5
    WJ = m.weighted_jacobian(o)
    assert np.array_equal(WJ[..., :3], J[..., :3], equal_nan=True)
    assert np.allclose(
        WJ[..., 3:] * s.part.radius, J[..., 3:], rtol=4 * ULP, atol=0, equal_nan=True
    )


# -- shapes, subsets, batches ---------------------------------------------------------
def test_shapes_subset_and_batch_independence(plans):
    s = plans["block-pocket"]
    m = s.model()
    k = len(m)
    rng = np.random.default_rng(5)
    o = poses_of(s.part, np.vstack([sample_ball(rng, 30, SIGMA), sample_ball(rng, 3, 30)]))
    h, J = m.readings(o), m.jacobian(o)
    assert h.shape == (len(o), k) and J.shape == (len(o), k, 6)
    assert m.readings(o[3]).shape == (k,) and m.jacobian(o[3]).shape == (k, 6)
    # Bit-identical whatever the batch (elementwise formulas only).
    for b in (0, 7, 31):
        assert np.array_equal(m.readings(o[b : b + 1])[0], h[b], equal_nan=True)
        assert np.array_equal(m.jacobian(o[b])[None][0], J[b], equal_nan=True)
    mask = np.zeros(k, bool)
    mask[[0, 2, k - 1]] = True
    sub = m.subset(mask)
    assert len(sub) == 3
    assert np.array_equal(sub.readings(o), h[:, mask], equal_nan=True)
    assert np.array_equal(sub.jacobian(o), J[:, mask], equal_nan=True)


def test_candidate_path_equals_whole_mesh_path(plans):
    """Poses inside the candidate ball read the same from the candidates as from all
    triangles (a model whose ball is tiny sends every pose down the whole-mesh path)."""
    s = plans["l-bracket"]
    m = s.model()
    tiny = MeshReadingModel(s.part, m.starts, m.dirs, sigma=1e-9 * s.part.radius)
    o = poses_of(s.part, sample_ball(np.random.default_rng(2), 40, SIGMA))
    assert np.array_equal(m.readings(o), tiny.readings(o), equal_nan=True)


def test_a_ray_that_misses_reads_nan():
    tet = Mesh.builtin("tetrahedron")
    c = tet.centroid
    m = MeshReadingModel(tet, [c + [0, 0, -50.0], c + [0, 0, -50.0]], [[0, 0, 1.0], [0, 0, -1]])
    h = m.readings(np.zeros(6))
    assert math.isfinite(h[0]) and math.isnan(h[1])
    assert np.isnan(m.jacobian(np.zeros(6))[1]).all()


def test_bad_input_is_a_one_line_value_error():
    tet = Mesh.builtin("tetrahedron")
    with pytest.raises(ValueError, match="6 coordinates"):
        MeshReadingModel(tet, [[0, 0, -50.0]], [[0, 0, 1.0]]).readings(np.zeros(3))
    with pytest.raises(ValueError, match="directions"):
        MeshReadingModel(tet, [[0, 0, -50.0]], [[0, 0, 0.0]])
    with pytest.raises(ValueError, match="2 directions"):
        MeshReadingModel(tet, [[0, 0, -50.0]], [[0, 0, 1.0], [0, 1.0, 0]])


def test_of_a_plan_read_back():
    s = plan_mesh(Mesh.builtin("tetrahedron"), SIGMA, EPS, method="greedy")
    s2 = SpatialStrategy.from_json(s.to_json())
    o = poses_of(s.part, sample_ball(np.random.default_rng(4), 5, SIGMA))
    assert np.allclose(
        MeshReadingModel.of(s2).readings(o),
        MeshReadingModel.of(s).readings(o),
        rtol=0,
        atol=1e3 * ULP * s.part.radius,
    )


# -- the 6-DOF estimator --------------------------------------------------------------
NORMS = ["1", "2", "inf"]


@pytest.fixture(scope="module")
def norm_plans():
    """Greedy plans of the block with a pocket and the L-bracket in every norm."""
    out = {}
    for name in ("block-pocket", "l-bracket"):
        for norm in NORMS:
            sigma = SIGMA if norm != "inf" else SIGMA / 2
            out[name, norm] = plan_mesh(Mesh.builtin(name), sigma, EPS, norm, method="greedy")
    return out


def d_optimal_plan(mesh: Mesh, sigma: float, eps: float, count: int) -> SpatialStrategy:
    """A plan of `count` candidates picked greedily for log det (G^T G): no hull, no cover,
    so a 10^3-candidate mesh plans in seconds; it carries its own certificate."""
    cands = spatial_candidates(mesh, sigma, "2")
    G = cands.gradients
    A = 1e-9 * np.eye(6)
    chosen: list[int] = []
    for _ in range(count):
        gain = np.einsum("ij,jk,ik->i", G, np.linalg.inv(A), G)  # det(A + gg^T) / det(A) - 1
        gain[chosen] = -np.inf
        j = int(np.argmax(gain))
        chosen.append(j)
        A = A + np.outer(G[j], G[j])
    from planner.core.displacement import gamma

    return SpatialStrategy(
        part=mesh,
        sigma=sigma,
        eps=eps,
        norm="2",
        target={},
        method="d-optimal",
        seed=None,
        n_candidates=len(cands),
        probes=cands.probes(np.array(chosen)),
        gamma=gamma(G[chosen], eps, "2"),
        gamma_all=math.inf,
        lower_bound=None,
        elapsed_s=0.0,
    )


@pytest.fixture(scope="module")
def carrier_plan(carrier):
    mesh = carrier[0]
    return d_optimal_plan(mesh, SIGMA, EPS, 18)


def errors_of(s, poses, truth):
    from planner.core.pose import weighted
    from planner.estimation.chebyshev import ball_norms

    return ball_norms(weighted(poses - truth, s.part.radius), s.norm)


def check_estimates(s, b, truth, readings, bound=True, rows=None):
    """Consistent rows: in the ball, explaining every reading within eps by trimesh's
    own ray casting (``rows``, default the first 8 consistent ones: trimesh is slow),
    and (``bound``: readings within eps of the truth's) within the certified bound."""
    from planner.core.pose import weighted
    from planner.estimation.chebyshev import ball_norms

    assert b.poses.shape == truth.shape and b.dim == 6
    inside = ball_norms(weighted(b.poses, s.part.radius), s.norm)
    assert (inside <= s.sigma * (1 + 1e-9)).all()
    m = MeshReadingModel.of(s)
    scale = np.abs(m.starts).max() + s.part.radius
    for r in np.flatnonzero(b.consistent)[:8] if rows is None else rows:
        assert b.consistent[r]
        ref = trimesh_readings(s.part, b.poses[r], m.starts, m.dirs)
        assert np.abs(ref - readings[r]).max() <= s.eps * (1 + 1e-9) + 1e3 * ULP * scale
    err = errors_of(s, b.poses, truth)
    if bound:
        assert (err[b.consistent] <= s.gamma_certified).all(), err.max()
    return err


@pytest.mark.parametrize("norm", NORMS)
@pytest.mark.parametrize("name", ["block-pocket", "l-bracket"])
def test_noiseless_and_noisy_readings_recover_the_pose(norm_plans, name, norm):
    s = norm_plans[name, norm]
    assert s.certified
    m = MeshReadingModel.of(s)
    rng = np.random.default_rng(21)
    truth = poses_of(s.part, sample_ball(rng, 60, s.sigma, norm))
    h = m.readings(truth)
    exact = estimate_batch(m, h, s.eps, norm, sigma=s.sigma, gamma=False)
    assert exact.consistent.all()
    err = check_estimates(s, exact, truth, h)
    # Noiseless readings pin the pose down to the ball's rounding (boundary poses are
    # taken from just inside, at 0.999 sigma).
    assert err.max() <= 2e-3 * s.sigma
    # Uniform noise in [-eps, eps], and its corners (the adversary's choice).
    noise = rng.uniform(-1, 1, h.shape) * s.eps
    noise[::2] = np.sign(noise[::2]) * s.eps
    R = h + noise
    noisy = estimate_batch(m, R, s.eps, norm, sigma=s.sigma, gamma=False)
    assert noisy.consistent.all()  # the truth explains them
    check_estimates(s, noisy, truth, R)


def test_carrier_estimates_within_the_certificate(carrier_plan):
    s = carrier_plan
    assert s.certified, s.certificate.note
    m = MeshReadingModel.of(s)
    rng = np.random.default_rng(8)
    truth = poses_of(s.part, sample_ball(rng, 40, s.sigma))
    h = m.readings(truth)
    R = h + rng.uniform(-1, 1, h.shape) * s.eps
    b = estimate_batch(m, R, s.eps, "2", sigma=s.sigma, gamma=False)
    assert b.consistent.all()
    check_estimates(s, b, truth, R)


def provably_bumped(s, probe: int, bump: float) -> bool:
    """True when no pose of the ball can explain a reading bumped by `bump`: by an LP on
    the gradients, with every other probe within 2 eps and each gradient allowed to
    drift by the certificate's own inflation (gamma_certified / gamma)."""
    from scipy.optimize import linprog

    G = s.gradients
    slack = s.gamma_certified / s.gamma
    others = np.delete(G, probe, axis=0)
    # |g_j . d| <= 2 eps slack for j != probe, d = w' - w in the box [-2 sigma, 2 sigma]^6
    # (every m-ball of radius sigma lies in the inf-ball of radius sigma).
    A = np.vstack([others, -others])
    rhs = np.full(len(A), 2 * s.eps * slack)
    box = [(-2 * s.sigma, 2 * s.sigma)] * 6
    lp = linprog(-G[probe], A_ub=A, b_ub=rhs, bounds=box, method="highs")
    reach = -lp.fun * slack
    return lp.status == 0 and reach < bump - 2 * s.eps


@pytest.mark.parametrize("norm", NORMS)
def test_a_bumped_reading_is_flagged(norm_plans, norm):
    s = norm_plans["block-pocket", norm]
    m = MeshReadingModel.of(s)
    k = len(m)
    rng = np.random.default_rng(4)
    truth = poses_of(s.part, sample_ball(rng, 12, s.sigma, norm))
    R = m.readings(truth) + rng.uniform(-1, 1, (12, k)) * s.eps
    # Every (probe, row) bump in one batch (row results do not depend on the batch, so
    # this is the same as a call per probe, with one vectorized fit instead of k).
    bumped = np.tile(R, (k, 1))
    bumped[np.arange(k * 12), np.repeat(np.arange(k), 12)] += 10 * s.eps
    b = estimate_batch(m, bumped, s.eps, norm, sigma=s.sigma, gamma=False)
    # Whatever is called consistent really is (a pose of the ball within eps).
    if b.consistent.any():  # the truth no longer explains them: no bound applies
        ok = np.flatnonzero(b.consistent)
        assert (np.abs(m.readings(b.poses[ok]) - bumped[ok]) <= s.eps * (1 + 1e-9)).all()
        # trimesh on the first consistent row of each probe's bump (<= 8 rows).
        firsts = np.unique(ok // 12, return_index=True)[1][:8]
        check_estimates(s, b, np.tile(truth, (k, 1)), bumped, bound=False, rows=ok[firsts])
    flagged = 0
    for i in range(k):
        if provably_bumped(s, i, 10 * s.eps):
            assert not b.consistent[i * 12 : (i + 1) * 12].any(), f"probe {i}: called consistent"
            flagged += 1
    # With exactly 6 probes (the inf-norm plan) the other 5 leave a direction free, so
    # a bump of one can always be absorbed unless the ball stops it: nothing to prove.
    assert flagged >= 1 or s.count == 6


@settings(
    max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    seed=st.integers(0, 2**32 - 1),
    norm=st.sampled_from(NORMS),
    corner=st.booleans(),
    scale=st.floats(0.0, 0.999),
    wider=st.sampled_from([1.0, 2.0, None]),
)
def test_hypothesis_true_readings_are_consistent_and_within_the_bound(
    norm_plans, seed, norm, corner, scale, wider
):
    """Readings within eps of the truth's: consistent in the plan's ball, in one twice
    as wide and in the ball of R (sigma=None, where rays can miss the part), never a
    numpy warning; in the plan's ball the estimate is within the certified bound."""
    s = norm_plans["l-bracket", norm]
    m = MeshReadingModel.of(s)
    rng = np.random.default_rng(seed)
    truth = poses_of(s.part, sample_ball(rng, 8, s.sigma, norm))
    h = m.readings(truth)
    noise = rng.uniform(-1, 1, h.shape) * s.eps * scale
    if corner:
        noise = np.where(noise >= 0, 1.0, -1.0) * s.eps * scale
    ball = None if wider is None else wider * s.sigma
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = estimate_batch(m, h + noise, s.eps, norm, sigma=ball, gamma=False)
    assert b.consistent.all(), b.chebyshev[~b.consistent] / s.eps
    if wider == 1.0:
        assert (errors_of(s, b.poses, truth) <= s.gamma_certified).all()


def test_a_search_started_where_rays_miss_comes_back(norm_plans):
    """In the ball of R a start can sit where read rays miss the part (an infinite
    worst residual): the trust-region fit used to stay there (inf - inf, a warning, a
    wrong "inconsistent"); it now starts from the nominal pose and finds the truth."""
    from planner.estimation.chebyshev import minimax_in_ball

    s = norm_plans["l-bracket", "2"]
    m = MeshReadingModel.of(s)
    R_ = s.part.radius
    rng = np.random.default_rng(0)
    truth = poses_of(s.part, sample_ball(rng, 20, s.sigma, "2"))
    R = m.readings(truth) + rng.uniform(-1, 1, (20, len(m))) * s.eps
    far = poses_of(s.part, sample_ball(rng, 20, 0.8 * R_, "2"))
    assert np.isnan(m.readings(far)).any(axis=1).all()  # every start misses somewhere
    tol = s.eps * (1 + 1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        o, F = minimax_in_ball(m, R, np.ones(R.shape, bool), far, s.eps, R_, "2", tol)
        b = estimate_batch(m, R, s.eps, "2", sigma=None, gamma=False)
    assert (F <= tol).all() and b.consistent.all()
    assert np.array_equal(F, np.abs(m.readings(o) - R).max(axis=1))


def test_a_blind_beam_is_explained_only_where_the_model_misses(norm_plans):
    """+inf (nothing seen) is evidence: with the plan's beams (each meets the part at
    every pose of the ball) it is inconsistent; on a beam aimed away from the part
    (its model ray misses everywhere near nominal) it is what the truth reads, and a
    finite reading there is what no pose explains."""
    s = norm_plans["l-bracket", "2"]
    base = MeshReadingModel.of(s)
    c = s.part.centroid
    away = c + [0.0, 0.0, 3 * s.part.radius]  # above the part, looking up
    m = MeshReadingModel(
        s.part, np.vstack([base.starts, away]), np.vstack([base.dirs, [0, 0, 1.0]]), s.sigma
    )
    rng = np.random.default_rng(3)
    truth = poses_of(s.part, sample_ball(rng, 6, s.sigma, "2"))
    R = m.readings(truth) + rng.uniform(-1, 1, (6, len(m))) * s.eps
    assert np.isnan(R[:, -1]).all()  # that ray misses at every true pose
    R[:, -1] = np.inf
    for ball in (s.sigma, None):
        b = estimate_batch(m, R, s.eps, "2", sigma=ball, gamma=False)
        assert b.consistent.all() and np.isnan(b.residuals[:, -1]).all()
    R[:, -1] = 5.0  # the beam saw something where no pose puts the part
    b = estimate_batch(m, R, s.eps, "2", sigma=s.sigma, gamma=False)
    assert not b.consistent.any() and (b.max_residual == np.inf).all()
    # A plan beam that saw nothing: no pose of the ball explains it.
    R = base.readings(truth)
    R[:, 0] = np.inf
    b = estimate_batch(base, R, s.eps, "2", sigma=s.sigma, gamma=False)
    assert not b.consistent.any() and (b.residuals[:, 0] == -np.inf).all()


def test_spatial_estimates_do_not_depend_on_the_batch(norm_plans):
    s = norm_plans["block-pocket", "2"]
    m = MeshReadingModel.of(s)
    rng = np.random.default_rng(9)
    truth = poses_of(s.part, sample_ball(rng, 16, s.sigma))
    R = m.readings(truth) + rng.uniform(-1, 1, (16, len(m))) * s.eps
    R[3, 1] += 10 * s.eps  # one row through the Chebyshev fit
    R[5, 2] = np.nan  # one missing reading
    whole = estimate_batch(m, R, s.eps, sigma=s.sigma, gamma=False)
    for r in (0, 3, 5):
        one = estimate_batch(m, R[r : r + 1], s.eps, sigma=s.sigma, gamma=False)
        assert np.array_equal(one.poses[0], whole.poses[r])
        assert one.consistent[0] == whole.consistent[r]


def test_too_few_readings_and_gamma_in_six_dimensions(norm_plans):
    s = norm_plans["block-pocket", "2"]
    m = MeshReadingModel.of(s)
    R = m.readings(np.zeros((2, 6)))
    R[1, 4:] = np.nan  # 4 readings: below the 6 a spatial pose needs
    b = estimate_batch(m, R, s.eps, sigma=s.sigma)
    assert b.consistent.tolist() == [True, False]
    assert np.isinf(b.gamma[1]) and abs(b.gamma[0] - s.gamma) <= 1e-9 * s.gamma
    rows = b.rows()
    assert rows[1].pose.shape == (6,) and not rows[1].consistent


def test_near_hits_equal_the_full_candidate_scan_from_a_few_triangles(carrier, monkeypatch):
    """Inside the candidate ball the warm-started, distance-filtered search returns the
    scan's hits over every candidate bit for bit (face and ray parameter, ties to the
    first in key order), cutting each ray with a few triangles instead of blocks of 16."""
    mesh, cands, pick = carrier
    m = MeshReadingModel(mesh, cands.starts[pick], cands.directions[pick], sigma=SIGMA)
    rng = np.random.default_rng(13)
    # Across the whole candidate ball (REACH sigma), where warm starts miss too.
    o = poses_of(mesh, np.vstack([sample_ball(rng, 300, SIGMA), sample_ball(rng, 100, 2 * SIGMA)]))
    s, ld, _ = m._moved_rays(o)
    s, ld = s.reshape(-1, 3), ld.reshape(-1, 3)
    probe = np.tile(np.arange(len(m)), len(o))
    tn = np.repeat(np.linalg.norm(o[:, :3], axis=1), len(m))
    th = np.repeat(np.linalg.norm(o[:, 3:], axis=1), len(m))
    inside = (tn <= m.reach_t) & (th <= m.reach_r)
    assert inside.mean() > 0.9
    s, ld, probe = s[inside], ld[inside], probe[inside]
    delta = (np.minimum(th, 2.0) * (mesh.radius + tn) + tn)[inside]
    t_ref = np.full(len(s), np.inf)
    f_ref = np.full(len(s), -1, np.int64)
    m._scan(s, ld, probe, delta, *m._cand, t_ref, f_ref)
    tested = []
    intersect = m._intersect
    monkeypatch.setattr(m, "_intersect", lambda *a: tested.append(a[2].size) or intersect(*a))
    t, f = m._near_hits(s, ld, probe, delta)
    hit = np.isfinite(t_ref)
    assert 0.9 < hit.mean() < 1.0  # some rays miss in the wider poses
    assert np.array_equal(t, t_ref) and np.array_equal(f[hit], f_ref[hit])
    assert (f[~hit] == -1).all()
    # The scan cuts every ray with at least its first block of 16 candidates (56 a ray
    # on average here); the warm start about 10 (where it misses, on the carrier's
    # curved faces, every candidate near enough the ray).
    assert sum(tested) <= 16 * len(s), sum(tested) / len(s)
