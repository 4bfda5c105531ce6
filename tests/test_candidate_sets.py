"""One candidate-set type for every kind of part (planner.plans.candidates.CandidateSet).

Planar, spatial and conveyor candidates share their fields through the base class; code
generic over kinds reads ``len(c)``, ``c[i]``, ``c.gradients`` and ``c.pose``. The
candidate functions are split into named stages, none over 120 lines, and their module
docstrings cite the derivations in docs/theory by label instead of holding them.
"""

from __future__ import annotations

import ast
import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from planner.conveyor.layout import LayoutCandidates, layout_candidates
from planner.core.pose import PLANAR_POSE, SPATIAL_POSE
from planner.planar.part import Part
from planner.planar.probes import Candidates, candidates
from planner.plans.candidates import CandidateSet
from planner.spatial.mesh import Mesh
from planner.spatial.probes import SpatialCandidates, spatial_candidates

ROOT = Path(__file__).resolve().parents[1]
OWN = [
    "planner/plans/candidates.py",
    "planner/planar/probes.py",
    "planner/spatial/probes.py",
    "planner/conveyor/layout.py",
]

KINDS = {
    "planar": lambda: candidates(Part.builtin("gear:12"), 0.3, directions="axis", interior=1),
    "spatial": lambda: spatial_candidates(Mesh.builtin("block-pocket"), 0.5),
    "conveyor": lambda: layout_candidates(
        Part.builtin("rectangle"), 30.0, 0.3, resolution=2.0, array=3, pitch=2.0
    ),
}
TYPES = {"planar": Candidates, "spatial": SpatialCandidates, "conveyor": LayoutCandidates}
POSES = {"planar": PLANAR_POSE, "spatial": SPATIAL_POSE, "conveyor": PLANAR_POSE}


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_is_a_candidate_set_of_parallel_rows(kind):
    c = KINDS[kind]()
    assert type(c) is TYPES[kind] and isinstance(c, CandidateSet)
    assert c.pose is POSES[kind]
    k, d = c.starts.shape
    assert k == len(c) > 0 and c.gradients.shape == (k, c.pose.dim)
    for name in ("directions", "contacts", "normals"):
        assert getattr(c, name).shape == (k, d), name
    # Each row's probe object carries that row's geometry and gradient.
    for i in (0, k // 2, k - 1):
        p = c[i]
        assert np.array_equal(p.start, c.starts[i]) and np.array_equal(p.contact, c.contacts[i])
        assert np.array_equal(p.gradient, c.gradients[i])
    assert np.allclose(c.nominal_readings, [c[i].nominal_reading for i in range(k)])


def test_old_names_still_read_the_shared_fields():
    s = KINDS["spatial"]()
    assert s.mesh is s.part
    lc = KINDS["conveyor"]()
    assert lc.probes[3] is lc[3] and len(lc.probes) == len(lc)
    # The conveyor's gradients were a property over its probes: now the shared field.
    assert np.array_equal(lc.gradients, np.array([p.gradient for p in lc.probes]))
    assert sum(len(g) for g in lc.groups) == len(lc)


def test_spatial_candidates_keep_their_positional_order_and_replace():
    c = KINDS["spatial"]()
    old_order = SpatialCandidates(
        c.mesh, c.sigma, c.norm, c.starts, c.directions, c.facets, c.faces, c.contacts,
        c.normals, c.gradients,
    )  # fmt: skip
    assert np.array_equal(old_order.facets, c.facets) and (old_order.patches == -1).all()
    half = dataclasses.replace(c, sigma=c.sigma / 2)
    assert half.sigma == c.sigma / 2 and half.skipped == c.skipped
    assert np.array_equal(half.patches, c.patches)


def test_rows_that_do_not_line_up_are_refused():
    c = KINDS["planar"]()
    with pytest.raises(ValueError, match="one row per probe"):
        dataclasses.replace(c, starts=c.starts[:-1])
    with pytest.raises(ValueError, match="gradients 6 columns"):
        SpatialCandidates(
            c.part, c.sigma, c.norm, *(np.zeros((len(c), 3)),) * 2, c.edges, c.edges,
            *(np.zeros((len(c), 3)),) * 2, c.gradients,
        )  # fmt: skip


def _bodies(path: Path):
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                body = body[1:]  # the docstring does not count
            yield node.name, body[-1].end_lineno - body[0].lineno + 1 if body else 0


@pytest.mark.parametrize("path", OWN)
def test_no_function_over_120_lines(path):
    long = [(name, n) for name, n in _bodies(ROOT / path) if n > 120]
    assert not long


@pytest.mark.parametrize("path", OWN)
def test_cited_derivations_exist(path):
    text = (ROOT / path).read_text(encoding="utf-8")
    cites = re.findall(r"docs/theory/([a-z_]+\.md)#(theory-[a-z0-9-]+)", text)
    for page, label in cites:
        headings = (ROOT / "docs" / "theory" / page).read_text(encoding="utf-8").splitlines()
        assert f"## {label}" in headings, (page, label)
    if path.endswith("/probes.py"):
        # A summary and its citations, not the proof (the proofs live in docs/theory).
        doc = ast.get_docstring(ast.parse(text)) or ""
        assert len(doc.splitlines()) <= 25 and len(cites) >= 2
