"""Fitted curves: a plan of a drawing with SPLINEs and ellipses is certified on the drawing.

The part's arcs are fitted to the drawing within a tolerance (0.4 eps at the defaults);
each probe on them carries its own reading bound, eps plus the fit's deviation along
its ray (planner.planar.fit_error), and the certificate, cover and Gamma use it. The
oracle is the drawing itself, flattened again 10,000 times finer than the part's chords
by its own reader and cast exactly (planner.testing.oracles.OutlineReadings), never the
fitted arcs.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import ezdxf
import numpy as np
import pytest

from planner import Part, plan
from planner.errors import PlanError
from planner.planar.fit_error import feature_deviations
from planner.planar.strategy import Strategy
from planner.testing import feature_hits, sample_ball
from planner.testing.drawings import drawing_outline, drawing_pair_ratio
from planner.testing.oracles import OutlineReadings, ball_extremes


@pytest.fixture(scope="module")
def drawings(tmp_path_factory) -> dict[str, Path]:
    """An ellipse, and a slot with an elliptical end and a SPLINE end (mm)."""
    d = tmp_path_factory.mktemp("fitted")
    doc = ezdxf.new(units=4)
    doc.modelspace().add_ellipse((0, 0), major_axis=(40, 0), ratio=0.55)
    doc.saveas(d / "ellipse.dxf")
    doc = ezdxf.new(units=4)
    ms = doc.modelspace()
    ms.add_line((-30, -15), (30, -15))
    ms.add_ellipse(
        (30, 0), major_axis=(0, 15), ratio=0.6, start_param=math.pi, end_param=2 * math.pi
    )
    ms.add_line((30, 15), (-30, 15))
    ms.add_spline([(-30, 15), (-38, 8), (-34, 0), (-40, -8), (-30, -15)])
    doc.saveas(d / "slot.dxf")
    doc = ezdxf.new(units=4)  # lines and a true arc only: nothing is fitted
    ms = doc.modelspace()
    ms.add_line((0, 0), (40, 0))
    ms.add_line((40, 0), (40, 20))
    ms.add_arc((30, 20), 10, 0, 180)
    ms.add_line((20, 20), (0, 20))
    ms.add_line((0, 20), (0, 0))
    doc.saveas(d / "arc_plate.dxf")
    (d / "bezier.svg").write_text(  # an SVG outline of two cubic Beziers (y down)
        '<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="60mm" '
        'viewBox="0 0 100 60"><path d="M 10 30 C 10 0, 90 0, 90 30 C 90 60, 10 60, 10 30 Z"/>'
        "</svg>"
    )
    return {p.stem: p for p in d.iterdir()}


def _readings(s, path: Path, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Readings on the drawing itself and on the plan's fitted features, per pose."""
    S = np.array([p.start for p in s.probes])
    L = np.array([p.direction for p in s.probes])
    band = 4 * s.sigma + 10 * s.eps  # the rays stay this near their nominal lines here
    truth = OutlineReadings(drawing_outline(path, s.part.units), s.part.centroid, S, L, band)
    real = np.array([truth.readings(o) for o in poses])
    model = np.array([feature_hits(s.part, o, S, L)[0] for o in poses])
    return real, model


@pytest.mark.parametrize("name", ["ellipse", "slot", "bezier"])
def test_each_probe_bound_covers_the_drawing_over_the_ball(drawings, name):
    """On every pose tried (the ball's extremes and samples), a probe's reading of the
    drawing is within its own eps - eps of the fitted model's: the bound the certificate
    adds (fails on the old code: no per-probe eps, and the fit is up to 0.3 eps off)."""
    s = plan(Part.from_file(drawings[name]))
    R = s.part.radius
    poses = np.vstack(
        [
            np.zeros((1, 3)),
            ball_extremes(s.sigma, s.norm, 3),
            sample_ball(np.random.default_rng(0), 12, s.sigma, s.norm, 3),
        ]
    ) / np.array([1.0, 1.0, R])
    real, model = _readings(s, drawings[name], poses)
    gap = np.abs(real - model).max(axis=0)
    assert (gap > 0.05 * s.eps).any()  # the fit is visibly off the drawing at a contact
    # Up to rounding: the two exact casts of a drawn LINE differ by ~1e-13 eps.
    slack = 1e-9 * s.eps
    assert (gap <= s.probe_eps - s.eps + slack).all(), (gap / s.eps, s.probe_eps / s.eps - 1)
    # The plan says so, and certifies with it.
    assert any("probes meet fitted curves" in n for n in s.notes)
    assert s.certified and s.gamma_certified >= s.gamma


def test_probe_records_carry_their_eps_and_files_are_checked(drawings):
    part = Part.from_file(drawings["ellipse"])
    s = plan(part)
    d = s.to_dict()
    assert [p["eps"] for p in d["probes"]] == s.probe_eps.tolist()
    assert min(p["eps"] for p in d["probes"]) > s.eps  # every probe sits on a fitted arc
    back = Strategy.from_json(s.to_json())
    assert back.probe_eps.tolist() == s.probe_eps.tolist()
    assert math.isclose(back.gamma_certified, s.gamma_certified, rel_tol=1e-9)
    back.check_matches(part)
    # The drawing travels with the plan (validate's workers mesh it, not the arcs).
    assert back.part.original is not None and len(back.part.fine_vertices(1e-4)) > 1000
    # A file whose probes carry less than the drawing gives them is refused.
    for p in d["probes"]:
        p["eps"] = s.eps
    with pytest.raises(PlanError, match="fitted to the drawing's curve"):
        Strategy.from_json(json.dumps(d))
    low = replace(s, probes=[replace(p, eps=s.eps) for p in s.probes])
    with pytest.raises(PlanError, match="needs eps >="):
        low.check_matches(part)
    d["probes"][0]["eps"] = s.eps / 2  # below the plan's own eps
    with pytest.raises(PlanError, match="below the plan's eps"):
        Strategy.from_json(json.dumps(d))


def test_old_files_without_probe_eps_load_with_the_plans():
    s = plan(Part.builtin("l-bracket"))
    d = s.to_dict()
    assert all(p["eps"] == s.eps for p in d["probes"])
    for p in d["probes"]:
        del p["eps"]
    back = Strategy.from_json(json.dumps(d))
    assert back.probe_eps.tolist() == [s.eps] * s.count
    assert back.to_dict()["probes"] == s.to_dict()["probes"]


def test_parts_without_fitted_curves_are_unchanged(drawings):
    """The drawing's own LINEs and ARC deviate by exactly 0: eps, Gamma and the bound as
    with one eps for all."""
    part = Part.from_file(drawings["arc_plate"])
    assert part.has_arcs and not feature_deviations(part).any()
    assert "original" not in part.to_dict()
    s = plan(part)
    assert (s.probe_eps == s.eps).all()
    assert np.array_equal(s.bound_gradients, s.dof_gradients)
    assert not any("fitted curves" in n for n in s.notes)


def test_the_simulation_meshes_the_drawing(drawings):
    part = Part.from_file(drawings["ellipse"])
    fine = part.fine_vertices(1e-4)
    # On the ellipse x^2/40^2 + y^2/22^2 = 1, not on the fitted arcs (up to 0.01 off).
    level = np.hypot(fine[:, 0] / 40.0, fine[:, 1] / 22.0)
    assert np.abs(level - 1).max() * 22.0 < 1e-4


@pytest.mark.slow
def test_pair_search_against_the_drawing_never_beats_the_bound(drawings):
    """The brute-force pair search (true pose read on the drawing, the estimate explaining
    it in the plan's model within each probe's bound) stays under gamma_certified."""
    for name in ("ellipse", "slot"):
        s = plan(Part.from_file(drawings[name]))
        ratio = drawing_pair_ratio(s, drawings[name], np.random.default_rng(1), starts=2)
        assert 0.3 < ratio["estimate"] <= 1.0, (name, ratio)
        assert ratio["drawing"] <= 1.0, (name, ratio)
