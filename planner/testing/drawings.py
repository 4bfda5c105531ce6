"""The adversarial pair search of a planar plan against the drawing itself, not its fit.

A plan of a DXF or SVG part is certified on lines and arcs fitted to the drawing; its
bound must hold for the drawing. :func:`drawing_pair_ratio` flattens the drawing again,
independently of the part (its own reader at a chord tolerance far below eps), casts
every probe exactly on that outline (:class:`~planner.testing.oracles.OutlineReadings`)
and searches (:func:`~planner.testing.oracles.worst_pair`) for two poses of the ball
that the readings cannot tell apart, two ways:

- *estimate*: the true pose read on the drawing (within eps), the estimate explaining
  those readings in the plan's model within each probe's own bound (what a plan's
  estimator does): ``|h_model(o_e) - h_drawing(o_t)| <= eps + eps_i``;
- *drawing*: both poses read on the drawing, within ``2 eps``.

The largest distance found, over ``gamma_certified``, must stay at most 1.

Examples
--------
>>> import tempfile, pathlib, ezdxf
>>> from planner import Part, plan
>>> doc = ezdxf.new(units=4)
>>> _ = doc.modelspace().add_ellipse((0, 0), major_axis=(40, 0), ratio=0.55)
>>> f = pathlib.Path(tempfile.mkdtemp()) / "ellipse.dxf"
>>> doc.saveas(f)
>>> s = plan(Part.from_file(f))
>>> ratio = drawing_pair_ratio(s, f, np.random.default_rng(0), starts=2)
>>> bool(0.5 < ratio["estimate"] <= 1.0 and 0.5 < ratio["drawing"] <= 1.0)
True
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import linprog

from planner.core.displacement import motion_bound
from planner.core.units import convert
from planner.io import registry
from planner.io.dxf_reader import read_dxf
from planner.planar.arc_model import reading_model_of
from planner.testing.oracles import OutlineReadings, worst_pair

__all__ = ["drawing_outline", "drawing_pair_ratio", "DRAWING_FLATTENING"]

#: The drawing is flattened again at this chord tolerance (its own units per part unit):
#: 1e-6 mm, 4e-5 of the default eps.
DRAWING_FLATTENING = 1e-6


def drawing_outline(path: str | Path, units: str, tolerance: float = DRAWING_FLATTENING):
    """The drawing's outline flattened at ``tolerance`` (in ``units``), by its own reader.

    Examples
    --------
    >>> import tempfile, pathlib, ezdxf
    >>> doc = ezdxf.new(units=4)
    >>> _ = doc.modelspace().add_circle((0, 0), 10)
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "disc.dxf"
    >>> doc.saveas(f)
    >>> v = drawing_outline(f, "mm", 1e-4)
    >>> len(v) > 100, bool(np.allclose(np.hypot(*v.T), 10))
    (True, True)
    """

    path = Path(path)
    drawing = registry.read(path, "part", units=None, chord_tolerance=None)
    tol = convert(tolerance, units, drawing.units)
    if path.suffix.lower() == ".dxf":  # no finer original of the fine reading itself
        fine = read_dxf(path, drawing.units, tol, original=False)
    else:
        fine = registry.read(path, "part", units=None, chord_tolerance=tol)
    return np.asarray(fine.vertices, float) * convert(1.0, drawing.units, units)


def drawing_pair_ratio(strategy, path, rng, starts: int = 8) -> dict:
    """The worst pair against the drawing over ``gamma_certified``, both ways.

    Parameters
    ----------
    strategy : Strategy
        A planar plan of the part read from ``path`` (its units).
    path : str or Path
        The drawing.
    rng : numpy.random.Generator
    starts : int
        SLSQP starts per search.

    Returns
    -------
    dict
        ``{"estimate": ratio, "drawing": ratio}`` (see the module).

    Examples
    --------
    A part with no curves: the drawing is the part, and the bound holds as for any plan.

    >>> import tempfile, pathlib, ezdxf
    >>> from planner import Part, plan
    >>> doc = ezdxf.new(units=4)
    >>> _ = doc.modelspace().add_lwpolyline([(0, 0), (40, 0), (40, 25), (0, 25)], close=True)
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "plate.dxf"
    >>> doc.saveas(f)
    >>> r = drawing_pair_ratio(plan(Part.from_file(f)), f, np.random.default_rng(0), starts=1)
    >>> bool(0.5 < r["estimate"] <= 1.0)
    True
    """
    s = strategy
    loop = drawing_outline(path, s.part.units)
    S = np.array([p.start for p in s.probes])
    L = np.array([p.direction for p in s.probes])
    # Over the ball the ray moves against the part by at most the motion bound, times
    # the farthest start's distance from the centroid in radii.
    far = max(1.0, float(np.hypot(*(S - s.part.centroid).T).max()) / s.part.radius)
    band = 2.0 * motion_bound(s.sigma, s.norm) * far + 10 * s.eps
    truth = OutlineReadings(loop, s.part.centroid, S, L, band=band)
    model = reading_model_of(s)
    args = (s.gradients, s.sigma, s.eps, s.part.radius, s.norm, rng)
    tol = s.eps + s.probe_eps
    first = _lp_starts(model, truth, tol, s, rng)
    est = worst_pair(model, *args, starts=starts, truth=truth, tolerance=tol, initial=first)
    first = _lp_starts(truth, truth, np.full(s.count, 2 * s.eps), s, rng)
    both = worst_pair(truth, *args, starts=starts, initial=first)
    return {"estimate": est / s.gamma_certified, "drawing": both / s.gamma_certified}


def _lp_starts(model, truth, tol, s, rng, directions: int = 8) -> list:
    """Pairs maximising ``u . (w_e - w_t)`` for the readings linearised at the nominal pose
    (an LP per direction u: the witness's and random ones), as starts for the search."""
    R = s.part.radius
    scale = np.array([1.0, 1.0, R])
    o0 = np.zeros(3)
    step = 1e-3 * s.sigma
    Jm = _jac_weighted(model, o0, step, scale)
    Jt = _jac_weighted(truth, o0, step, scale)
    d = model.readings(o0) - truth.readings(o0)
    # |d + Jm w_e - Jt w_t| <= tol, |w| <= sigma per coordinate (the box around the ball).
    A = np.vstack([np.hstack([-Jt, Jm]), np.hstack([Jt, -Jm])])
    b = np.concatenate([tol - d, tol + d])
    bounds = [(-s.sigma, s.sigma)] * 6
    dirs = [np.asarray(s.witness().weighted, float)]
    dirs += [rng.normal(size=3) for _ in range(directions)]
    out = []
    for u in dirs:
        u = u / np.linalg.norm(u)
        res = linprog(np.concatenate([u, -u]), A_ub=A, b_ub=b, bounds=bounds, method="highs")
        if res.status == 0:
            w = res.x.reshape(2, 3) * 0.98  # inside the ball's box, a little
            out.append(np.concatenate([w[0] / scale, w[1] / scale]))
    return out


def _jac_weighted(m, o0, step: float, scale: np.ndarray) -> np.ndarray:
    """The Jacobian per weighted coordinate ``(x, y, R theta)``."""
    cols = []
    for j in range(3):
        d = np.zeros(3)
        d[j] = step / scale[j]
        cols.append((m.readings(o0 + d) - m.readings(o0 - d)) / (2 * step))
    return np.column_stack(cols)
