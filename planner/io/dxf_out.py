"""Write a plan back as a DXF drawing: the outline, each beam on its own layer, contacts.

The outline goes on layer ``OUTLINE`` as its exact features (LINE and ARC entities);
each probe's beam, from its start to its nominal contact, is a LINE on layer
``PROBE_<k>``; contacts are POINTs on layer ``CONTACTS``. ``$INSUNITS`` states the
part's unit (0, unitless, when it is not a DXF unit).

Examples
--------
>>> import tempfile, pathlib, ezdxf
>>> from planner import Part, plan
>>> out = pathlib.Path(tempfile.mkdtemp()) / "plan.dxf"
>>> write_plan_dxf(plan(Part.builtin("rectangle")), out)
>>> doc = ezdxf.readfile(out)
>>> sorted(layer.dxf.name for layer in doc.layers if layer.dxf.name.startswith("PROBE"))
['PROBE_0', 'PROBE_1', 'PROBE_2', 'PROBE_3']
>>> doc.header["$INSUNITS"]
4
"""

from __future__ import annotations

import math
from pathlib import Path

import ezdxf

from planner.core.units import INSUNITS, canonical_unit
from planner.errors import PlanError

__all__ = ["write_plan_dxf"]


def write_plan_dxf(strategy, path: str | Path) -> None:
    """Write ``strategy`` as a DXF drawing at ``path``.

    Parameters
    ----------
    strategy : planner.planar.strategy.Strategy
        The plan: its part's boundary features and its probes are drawn, in the part's
        units and frame.
    path : str or Path
        The drawing to write (overwritten).

    Raises
    ------
    PlanError
        The file cannot be written (one line).

    Examples
    --------
    >>> import tempfile, ezdxf
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"))
    >>> out = Path(tempfile.mkdtemp()) / "triangle-plan.dxf"
    >>> write_plan_dxf(s, out)
    >>> msp = ezdxf.readfile(out).modelspace()
    >>> len(msp.query('LINE[layer=="OUTLINE"]')), len(msp.query("POINT")) == len(s.probes)
    (3, True)
    >>> contact = msp.query("POINT")[0].dxf.location
    >>> [round(c, 4) for c in contact][:2] == s.probes[0].contact.round(4).tolist()
    True
    >>> write_plan_dxf(s, "/nonexistent/dir/x.dxf")
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: cannot write /nonexistent/dir/x.dxf: No such file or directory
    """

    part = strategy.part
    unit = canonical_unit(part.units)
    code = next((c for c, u in INSUNITS.items() if u is not None and u == unit), 0)
    doc = ezdxf.new(units=code)
    msp = doc.modelspace()
    doc.layers.add("OUTLINE", color=7)
    doc.layers.add("CONTACTS", color=1)
    for f in part.boundary:
        if f.kind == "line":
            msp.add_line(f.start, f.end, dxfattribs={"layer": "OUTLINE"})
        elif f.span >= 2 * math.pi - 1e-12:
            msp.add_circle(f.center, f.radius, dxfattribs={"layer": "OUTLINE"})
        else:
            msp.add_arc(
                f.center,
                f.radius,
                math.degrees(f.start_angle),
                math.degrees(f.end_angle),
                dxfattribs={"layer": "OUTLINE"},
            )
    for k, p in enumerate(strategy.probes):
        layer = f"PROBE_{k}"
        doc.layers.add(layer, color=3 + k % 4)
        msp.add_line(tuple(p.start), tuple(p.contact), dxfattribs={"layer": layer})
        msp.add_point(tuple(p.contact), dxfattribs={"layer": "CONTACTS"})
    try:
        doc.saveas(Path(path))
    except OSError as exc:
        raise PlanError(f"cannot write {path}: {exc.strerror}") from None
