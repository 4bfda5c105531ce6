"""ArcCellProbes: per-cell arc rows and their rigorous drift (planner/certificate/arc_cells.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.certificate.arc_cells import ArcCellProbes
from planner.planar.arc_model import ArcReadingModel
from planner.planar.part import Part

CYCLOID = Path(__file__).resolve().parents[2] / "shared" / "data" / "cad2d" / "125_cycloidal.DXF"


def _reading(p, s, ell, q, r, centroid, R):
    """Exact reading at weighted poses p (B, 3): h = w . l - sqrt(r^2 - P^2)."""
    th = p[:, 2] / R
    c, si = np.cos(th), np.sin(th)
    rq = np.stack([c * (q[0] - centroid[0]) - si * (q[1] - centroid[1]),
                   si * (q[0] - centroid[0]) + c * (q[1] - centroid[1])], axis=1)  # fmt: skip
    w = rq + p[:, :2] - (np.asarray(s) - centroid)
    lp = np.array([-ell[1], ell[0]])
    P = w @ lp
    return w @ ell - np.sqrt(r * r - P * P)


def _fd_gradient(p, *args):
    """Central finite differences of the weighted reading, (B, 3)."""
    h = 1e-6
    out = np.empty_like(p)
    for j in range(3):
        dp = np.zeros(3)
        dp[j] = h
        out[:, j] = (_reading(p + dp, *args) - _reading(p - dp, *args)) / (2 * h)
    return out


def _samples(lo, hi, rho, sigma, rng, n=300):
    """Poses of the 2-ball in the cell dilated by rho/2, corners included (if in the ball)."""
    dlo, dhi = np.maximum(lo - rho / 2, -sigma), np.minimum(hi + rho / 2, sigma)
    corners = np.array(np.meshgrid(*zip(dlo, dhi, strict=True))).reshape(3, -1).T
    p = np.vstack([corners, rng.uniform(dlo, dhi, (n, 3)), 0.5 * (lo + hi)])
    return p[np.linalg.norm(p, axis=1) <= sigma]


def test_drift_bounds_exact_gradients_on_a_disc():
    # The arc_model's exact Jacobian (checked against finite differences) never leaves c +- e.
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    disc = Part(np.column_stack([np.cos(t) + 3.0, np.sin(t)]) * 10, curves=1e-3)
    feat = [i for i, b in enumerate(disc.boundary) if b.kind == "arc"][0]
    arc = disc.boundary[feat]
    starts, dirs = np.array([[arc.center[0] - 2.0, -30.0]]), np.array([[0.0, 1.0]])
    model = ArcReadingModel(disc, starts, dirs, [feat])
    cells = ArcCellProbes(starts, dirs, [arc.center], [arc.radius], disc.centroid, disc.radius)
    sigma, rho = 1.0, 0.6
    lo = np.array([[-0.4, 0.1, -0.2], [0.0, 0.0, 0.0]])
    hi = lo + np.array([[0.2, 0.2, 0.3], [0.05, 0.05, 0.05]])
    c, e = cells.rows_and_drift(lo, hi, rho, sigma, "2")
    rng = np.random.default_rng(1)
    for n in range(len(lo)):
        p = _samples(lo[n], hi[n], rho, sigma, rng)
        o = np.column_stack([p[:, :2], p[:, 2] / disc.radius])
        g = model.weighted_jacobian(o)[:, 0]
        args = (starts[0], dirs[0], arc.center, arc.radius, disc.centroid, disc.radius)
        assert np.allclose(g, _fd_gradient(p, *args), atol=1e-6)
        assert np.linalg.norm(g - c[n, 0], axis=1).max() <= e[n, 0]
        centre = 0.5 * (lo[n] + hi[n])
        oc = np.array([*centre[:2], centre[2] / disc.radius])
        assert np.allclose(c[n, 0], model.weighted_jacobian(oc)[0], atol=1e-12)


def test_drift_shrinks_with_cells_and_rho():
    cells = ArcCellProbes([[0, -50.0]], [[0, 1.0]], [[1.0, 0.0]], [5.0], [0, 0], 10.0)
    widths = [0.1, 0.01, 0.001]
    es = [cells.rows_and_drift([[0, 0, 0]], [[w, w, w]], 0.0, 0.5)[1][0, 0] for w in widths]
    # Linear convergence: the bound falls by about the width's factor (at least 5 of 10).
    assert es[0] > 5 * es[1] > 25 * es[2] > 0
    big = cells.rows_and_drift([[0, 0, 0]], [[0.01] * 3], 0.4, 0.5)[1][0, 0]
    assert big > es[1]


def test_miss_gives_inf():
    # The beam's offset from the center is P = 4.9 - tx (radius 5): tx in [0.2, 0.4] keeps
    # it inside, tx in [-0.3, -0.25] misses; with rho = 0.4 the first reaches tx = 0.
    cells = ArcCellProbes([[4.9, -50.0]], [[0, 1.0]], [[0.0, 0.0]], [5.0], [0, 0], 10.0)
    lo, hi = [[0.2, 0, 0], [-0.3, 0, 0]], [[0.4, 0.2, 0.2], [-0.25, 0, 0]]
    e = cells.rows_and_drift(lo, hi, 0.0, 1.0)[1]
    assert np.isfinite(e[0, 0]) and np.isinf(e[1, 0])
    e = cells.rows_and_drift(lo, hi, 0.4, 1.0)[1]
    assert np.isfinite(e[0, 0])
    # Dilated by 0.6/2 it reaches tx = -0.1, P = 5.0: past EXTEND r, so inf.
    assert np.isinf(cells.rows_and_drift(lo, hi, 0.6, 1.0)[1][0, 0])


@settings(max_examples=40, deadline=None)
@given(
    cx=st.floats(-20, 20),
    cy=st.floats(-20, 20),
    r=st.floats(1.0, 10.0),
    offset=st.floats(-0.8, 0.8),
    angle=st.floats(0, 2 * np.pi),
    w=st.floats(0.01, 0.3),
    rho=st.floats(0.0, 0.5),
    seed=st.integers(0, 10**6),
)
def test_hypothesis_random_arcs(cx, cy, r, offset, angle, w, rho, seed):
    ell = np.array([np.cos(angle), np.sin(angle)])
    lp = np.array([-ell[1], ell[0]])
    center = np.array([cx, cy])
    start = center + offset * r * lp - 3 * r * ell  # P0 = -offset r ... inside the circle
    centroid, R, sigma = np.array([1.0, -2.0]), 25.0, 0.5
    rng = np.random.default_rng(seed)
    mid = rng.uniform(-sigma / 2, sigma / 2, (1, 3))  # in the ball: its samples are too
    lo, hi = mid - w / 2, mid + w / 2
    cells = ArcCellProbes([start], [ell], [center], [r], centroid, R)
    c, e = cells.rows_and_drift(lo, hi, rho, sigma, "2")
    if not np.isfinite(e[0, 0]):
        return
    p = _samples(lo[0], hi[0], rho, sigma, rng, n=100)
    g = _fd_gradient(p, start, ell, center, r, centroid, R)
    # Finite differences err by ~h^2 |h'''| + rounding/h: allow 1e-6 beyond the bound.
    assert np.linalg.norm(g - c[0, 0], axis=1).max() <= e[0, 0] + 1e-6


def test_cycloid_plan_cells():
    from planner import plan

    part = Part.from_file(CYCLOID)
    sigma, eps = 0.5 / 25.4, 0.025 / 25.4
    s = plan(part, sigma, eps)
    feats = [part.boundary[p.feature] for p in s.probes]
    assert all(f.kind == "arc" for f in feats)  # the plan probes the lobes
    cells = ArcCellProbes(
        [p.start for p in s.probes],
        [p.direction for p in s.probes],
        [f.center for f in feats],
        [f.radius for f in feats],
        part.centroid,
        part.radius,
    )
    m = np.random.default_rng(0).uniform(-sigma / 2, sigma / 2, (50, 3))
    w = sigma / 64
    c, e0 = cells.rows_and_drift(m - w / 2, m + w / 2, 0.0, sigma)
    _, e2 = cells.rows_and_drift(m - w / 2, m + w / 2, 2 * s.gamma, sigma)
    # Small cells: the drift is small; dilated by Gamma it is the segment's own turn.
    assert np.isfinite(e2).all() and e0.max() < 0.01 and e0.max() < e2.max()
