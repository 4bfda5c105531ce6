"""The fast candidate search (issue 13) against the candidate sets of the code before it.

``tests/data/spatial_candidates_ref`` holds, per case below, the candidates that
``spatial_candidates`` returned at commit 4418a89 (before the culling, vectorized
corners and ring-built facets), regenerated once since, when a reflex corner's
candidate became the middle of its offset arc (every point of that arc is nearest to
the corner: the old code took whichever rounding picked, which moved with the unit the
part was drawn in): starts, directions, contacts, facets, faces, patches (``.npz``) and
the skipped reasons (``.json``). ``_write_reference`` regenerates them.

The culling steps only drop triangles proven farther than h from a corridor, so the
sets must be the same, element for element. The paths for big facets (rings instead of
unions, STR trees instead of whole-polygon distances) must give the same points too
(no tie is left to break), and stay valid by exact ray casting.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from planner.spatial.mesh import Mesh
from planner.spatial.shapes import pin_plate
from planner.testing import displaced_vertices, first_hits, sample_ball

DATA = Path(pybullet_data.getDataPath())
REF = Path(__file__).resolve().parent / "data" / "spatial_candidates_ref"


def _file(path: str, units: str) -> Mesh:
    mesh = Mesh.from_file(DATA / path, units=units, slivers="keep")
    return mesh.converted("mm") if units == "m" else mesh


CASES = {
    "block-pocket-2": (lambda: Mesh.builtin("block-pocket"), 0.5, "2", None),
    "block-pocket-inf": (lambda: Mesh.builtin("block-pocket"), 0.25, "inf", None),
    "l-bracket-axis": (lambda: Mesh.builtin("l-bracket"), 0.5, "2", "axis"),
    "stepped-shaft": (lambda: Mesh.builtin("stepped-shaft"), 0.5, "2", None),
    "pins-6": (lambda: pin_plate(6, 6), 0.5, "2", None),
    "fr12_h101": (lambda: _file("quadruped/microtaur/fr12_h101.stl", "m"), 0.5, "2", None),
    "diff_spider_shaft": (
        lambda: _file("differential/diff_spider_shaft.stl", "mm"),
        0.5,
        "2",
        None,
    ),
    "diff_pinion": (lambda: _file("differential/diff_pinion.stl", "mm"), 0.5, "2", None),
}
FAST = [k for k in CASES if k != "diff_pinion"]


def _candidates(key: str):
    from planner.spatial.probes import spatial_candidates

    make, sigma, norm, directions = CASES[key]
    return spatial_candidates(make(), sigma, norm, directions=directions)


def _write_reference(key: str, folder: Path = REF) -> None:  # pragma: no cover - by hand
    c = _candidates(key)
    arrays = {k: getattr(c, k) for k in ("starts", "directions", "contacts", "facets")}
    np.savez_compressed(folder / f"{key}.npz", faces=c.faces, patches=c.patches, **arrays)
    reasons = {
        "skipped": {str(k): v for k, v in c.skipped.items()},
        "patch_skipped": {str(k): v for k, v in c.patch_skipped.items()},
    }
    (folder / f"{key}.json").write_text(json.dumps(reasons, sort_keys=True))


def _assert_same_as_reference(key: str) -> None:
    c = _candidates(key)
    ref = np.load(REF / f"{key}.npz")
    reasons = json.loads((REF / f"{key}.json").read_text())
    assert len(c) == len(ref["facets"])
    for k in ("facets", "faces", "patches"):
        assert np.array_equal(getattr(c, k), ref[k]), k
    # Bit-identical but for the vectorized frames' rounding (norms summed another way).
    tol = 1e-12 * c.mesh.radius
    for k in ("starts", "directions", "contacts"):
        assert np.abs(getattr(c, k) - ref[k]).max() <= tol, k
    assert {str(k): v for k, v in c.skipped.items()} == reasons["skipped"]
    assert {str(k): v for k, v in c.patch_skipped.items()} == reasons["patch_skipped"]


@pytest.mark.parametrize("key", FAST)
def test_candidates_are_those_of_the_code_before_the_speedup(key):
    _assert_same_as_reference(key)


@pytest.mark.slow
def test_pinion_candidates_are_those_of_the_code_before_the_speedup():
    _assert_same_as_reference("diff_pinion")


def test_big_facet_paths_keep_the_facets_and_stay_valid(monkeypatch):
    import planner.spatial.facet_corners as corners_mod
    import planner.spatial.facets as facets_mod

    monkeypatch.setattr(facets_mod, "RING_ABOVE", 2)
    monkeypatch.setattr(corners_mod, "BIG_RING", 0)
    c = _candidates("pins-6")
    ref = np.load(REF / "pins-6.npz")
    assert np.array_equal(c.facets, ref["facets"])
    # The same points up to the rounding of another path (STR trees, rings).
    assert np.abs(c.contacts - ref["contacts"]).max() <= 1e-9 * c.mesh.radius
    mesh = c.mesh
    sub = np.random.default_rng(20).choice(len(c), 200, replace=False)
    for w in sample_ball(np.random.default_rng(21), 8, 0.5):
        v = displaced_vertices(mesh, w)
        _, face = first_hits(v, mesh.faces, c.starts[sub], c.directions[sub])
        assert (mesh.facets.face_facet[face] == c.facets[sub]).all()


def test_ring_built_facets_equal_the_unions():
    import shapely

    mesh = pin_plate(5, 4)
    f = mesh.facets
    big = np.flatnonzero(f.sizes > 2)
    built = f._from_rings(big)
    assert set(built) == set(big.tolist())  # no pinch, one outer ring each
    for k in big:
        origin, basis = f.frame(int(k))
        union = shapely.union_all(
            shapely.polygons((mesh.triangles[f.members[k]] - origin) @ basis.T)
        )
        assert union.equals(built[k])
        assert shapely.get_num_coordinates(union) == shapely.get_num_coordinates(built[k])
        assert abs(built[k].area - f.areas[k]) <= 1e-9 * f.areas[k]


def _gamma_inf_lp(G: np.ndarray, eps: float) -> float:
    """Gamma in the inf-norm by 12 linear programs (an oracle independent of qhull)."""
    from scipy.optimize import linprog

    A = np.vstack([G, -G])
    b = np.full(len(A), 2.0 * eps)
    best = 0.0
    for j in range(G.shape[1]):
        for sign in (1.0, -1.0):
            c = np.zeros(G.shape[1])
            c[j] = -sign
            res = linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * G.shape[1], method="highs")
            assert res.status == 0
            best = max(best, -res.fun)
    return best


def test_class_hull_pool_keeps_gamma_all():
    from planner.spatial.pool import class_hull_pool
    from planner.spatial.probes import spatial_candidates

    c = spatial_candidates(pin_plate(6, 5), 0.5)
    keep = class_hull_pool(c)
    assert len(keep) < len(c) / 5
    full = _gamma_inf_lp(c.gradients, 0.025)
    pool = _gamma_inf_lp(c.gradients[keep], 0.025)
    # The LP solver's tolerance (1e-9 relative) bounds the difference.
    assert abs(pool - full) <= 1e-7 * full
