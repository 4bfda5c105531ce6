"""Read STEP solids (``.step``, ``.stp``) through Open CASCADE: exact faces and a fine mesh.

The reader keeps what the planner needs of the B-rep and nothing of Open CASCADE: one
record per face (its surface: a plane's point and outward normal, a cylinder's axis
point, axis, radius and whether the material is outside or inside it; any other
surface by its kind only, for validity), the solid's volume and centroid (Open
CASCADE's), and a tessellation (BRepMesh) whose triangles each name their face. The
tessellation is within ``deflection`` of the faces (by default 1e-5 of the solid's
size): the planner checks validity against it (with that margin) and the simulation
uses it as the part's body.

Units come from the file (its length unit is kept and said in a note); ``units``
converts into another. A file holding several solids gives the largest by volume (said
in a note) unless ``solid`` picks another. Open CASCADE is imported only here and only
when a file is read: without it a STEP file is refused in one line naming the extra.

Examples
--------
>>> STEP_SUFFIXES
('.step', '.stp')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from planner.core.units import canonical_unit, mm_per_unit
from planner.errors import PartError

__all__ = ["STEP_SUFFIXES", "STEP_EXTRA", "StepData", "read_step", "DEFLECTION_RTOL"]

STEP_SUFFIXES = (".step", ".stp")
#: How to install what reading STEP needs.
STEP_EXTRA = "pip install 'probe-testbed[step]'"
#: Default tessellation deflection, relative to the solid's bounding-box diagonal.
DEFLECTION_RTOL = 1e-5
# The angular deflection of BRepMesh (radians): the linear one decides on these parts.
_ANGULAR = 0.1
# Open CASCADE's length unit names -> ours.
_UNIT_NAMES = {
    "millimetre": "mm",
    "millimeter": "mm",
    "metre": "m",
    "meter": "m",
    "centimetre": "cm",
    "centimeter": "cm",
    "micrometre": "um",
    "micrometer": "um",
    "inch": "in",
    "foot": "ft",
}


@dataclass(frozen=True)
class StepData:
    """One solid of a STEP file, before it becomes a :class:`planner.brep.part.BrepPart`.

    Attributes
    ----------
    vertices : numpy.ndarray, shape (V, 3)
    faces : numpy.ndarray of int, shape (F, 3)
        The tessellation's triangles, wound outward.
    triangle_surface : numpy.ndarray of int, shape (F,)
        The B-rep face each triangle lies on (an index into ``surfaces``).
    surfaces : list of dict
        One record per B-rep face (``kind`` "plane", "cylinder" or another surface's
        name; see :mod:`planner.brep.surfaces`).
    units : str
        The unit the arrays are in.
    volume : float
    centroid : numpy.ndarray, shape (3,)
        Open CASCADE's, in ``units``.
    deflection : float
        Largest distance between the tessellation and the faces, in ``units``.
    file_units : str
        The file's own length unit.
    notes : tuple of str

    Examples
    --------
    >>> [f for f in StepData.__dataclass_fields__][:4]
    ['vertices', 'faces', 'triangle_surface', 'surfaces']
    """

    vertices: np.ndarray
    faces: np.ndarray
    triangle_surface: np.ndarray
    surfaces: list
    units: str
    volume: float
    centroid: np.ndarray
    deflection: float
    file_units: str
    notes: tuple[str, ...] = field(default_factory=tuple)


def _ocp():
    try:
        import OCP  # noqa: F401
    except ImportError:
        raise PartError(f"reading STEP files needs Open CASCADE: {STEP_EXTRA}") from None


def read_step(
    path: str | Path,
    units: str | None = None,
    chord_tolerance: float | None = None,
    solid: int | None = None,
    deflection: float | None = None,
) -> StepData:
    """Read one solid of a STEP file (the registry's reader for ``.step`` and ``.stp``).

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Convert into this unit (default: the file's).
    chord_tolerance : float, optional
        Unused (the tessellation's deflection is ``deflection``).
    solid : int, optional
        Which solid of the file (0-based, in file order); default the largest by volume.
    deflection : float, optional
        Tessellation deflection in the part's units (default 1e-5 of its size).

    Raises
    ------
    PartError
        No Open CASCADE, an unreadable file, no solid in it, or ``solid`` out of range.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from planner.brep.samples import write_sample
    >>> d = read_step(write_sample(pathlib.Path(tempfile.mkdtemp()) / "pin.step", "pin"))
    >>> [s["kind"] for s in d.surfaces], d.units, round(d.volume, 2), d.centroid.round(6).tolist()
    (['cylinder', 'plane', 'plane'], 'mm', 1507.96, [0.0, 0.0, 15.0])
    """
    _ocp()
    from OCP.BRepGProp import BRepGProp
    from OCP.collections import Sequence_TCollection_AsciiString as Names
    from OCP.GProp import GProp_GProps
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Message import Message, Message_Gravity
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    printers = Message.DefaultMessenger_s().Printers()
    for i in range(1, printers.Length() + 1):  # Open CASCADE prints to stdout otherwise
        printers.Value(i).SetTraceLevel(Message_Gravity.Message_Fail)
    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise PartError("not a readable STEP file")
    lengths, angles, solids_ = Names(), Names(), Names()
    reader.FileUnits(lengths, angles, solids_)
    names = [lengths.Value(i).ToCString().lower() for i in range(1, lengths.Length() + 1)]
    file_units = next((_UNIT_NAMES[n] for n in names if n in _UNIT_NAMES), None)
    reader.TransferRoots()
    shape = reader.OneShape()  # Open CASCADE works in millimetres
    found = []
    ex = TopExp_Explorer(shape, TopAbs_SOLID)
    while ex.More():
        s = TopoDS.Solid(ex.Current())
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(s, props)
        found.append((s, props))
        ex.Next()
    if not found:
        raise PartError("the STEP file holds no solid")
    notes = []
    if file_units is None:
        file_units = "mm"
        notes.append("the STEP file names no length unit: millimetres assumed")
    out_units = file_units if units is None else canonical_unit(units)
    if out_units is None:
        raise PartError(f"unknown length unit {units!r:.40}")
    volumes = [abs(p.Mass()) for _, p in found]
    if solid is None:
        index = int(np.argmax(volumes))
        if len(found) > 1:
            notes.append(
                f"the file holds {len(found)} solids: planned solid {index}, the largest by "
                f"volume; --solid N picks another (0-{len(found) - 1})"
            )
    else:
        if isinstance(solid, bool) or not isinstance(solid, int | np.integer):
            raise PartError(f"solid must be an index, got {solid!r:.40}")
        if not 0 <= solid < len(found):
            raise PartError(
                f"solid {solid} is not in the file: it holds {len(found)} solid"
                f"{'s' if len(found) > 1 else ''} (0-{len(found) - 1})"
            )
        index = int(solid)
    body, props = found[index]
    scale = 1.0 / mm_per_unit(out_units)  # millimetres -> the part's units
    c = props.CentreOfMass()
    centroid = np.array([c.X(), c.Y(), c.Z()]) * scale
    converted = f", converted to {out_units}" if out_units != file_units else ""
    notes.append(f"units from the STEP file: {file_units}{converted}")
    verts, tris, tri_face, surfaces, defl_mm = _tessellate(body, deflection, scale)
    others = sorted({s["kind"] for s in surfaces} - {"plane", "cylinder"})
    if others:
        n = sum(s["kind"] in others for s in surfaces)
        notes.append(
            f"{n} face{'s' if n > 1 else ''} ({', '.join(others)}) are part of the solid for "
            "validity but not probed: only planes and cylinders are"
        )
    return StepData(
        verts,
        tris,
        tri_face,
        surfaces,
        out_units,
        float(volumes[index]) * scale**3,
        centroid,
        defl_mm * scale,
        file_units,
        tuple(notes),
    )


def _tessellate(body, deflection: float | None, scale: float):
    """The solid's faces as surface records and a watertight mesh (part units)."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRep import BRep_Tool
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    box = Bnd_Box()
    BRepBndLib.Add_s(body, box)
    lo, hi = box.CornerMin(), box.CornerMax()
    diag_mm = math.dist(_vec(lo), _vec(hi))
    defl_mm = DEFLECTION_RTOL * diag_mm if deflection is None else float(deflection) / scale
    if not (math.isfinite(defl_mm) and defl_mm > 0):
        raise PartError(f"deflection must be a positive length, got {deflection!r:.40}")
    BRepMesh_IncrementalMesh(body, defl_mm, False, _ANGULAR, True)
    points, triangles, owner, surfaces = [], [], [], []
    offset = 0
    ex = TopExp_Explorer(body, TopAbs_FACE)
    while ex.More():
        face = TopoDS.Face(ex.Current())
        reversed_ = face.Orientation() == TopAbs_REVERSED
        k = len(surfaces)
        surfaces.append(_surface_record(face, reversed_, scale))
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None:
            raise PartError(f"face {k} could not be tessellated")
        trsf = loc.Transformation()
        nodes = []
        for i in range(1, tri.NbNodes() + 1):
            p = tri.Node(i).Transformed(trsf)
            nodes.append((p.X(), p.Y(), p.Z()))
        idx = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)])
        idx = idx.reshape(-1, 3) - 1 + offset
        if reversed_:
            idx = idx[:, ::-1]
        points.extend(nodes)
        triangles.append(idx)
        owner.append(np.full(len(idx), k, np.int64))
        offset += len(nodes)
        ex.Next()
    v = np.asarray(points, float) * scale
    f = np.vstack(triangles).astype(np.int64)
    v, f = _merge(v, f, 1e-9 * diag_mm * scale)
    return v, f, np.concatenate(owner), surfaces, defl_mm


def _merge(v: np.ndarray, f: np.ndarray, tol: float):
    """Merge the copies of each node that adjacent faces share (within ``tol``)."""
    pairs = cKDTree(v).query_pairs(tol, output_type="ndarray")
    n = len(v)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    first = np.full(label.max() + 1, -1, np.int64)
    first[label[::-1]] = np.arange(n)[::-1]
    return v[first], label[f]


def _vec(d) -> list[float]:
    return [float(d.X()), float(d.Y()), float(d.Z())]


def _surface_record(face, reversed_: bool, scale: float) -> dict:
    """The face's surface: planes and cylinders in full, any other by its kind."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Cylinder, GeomAbs_Plane

    a = BRepAdaptor_Surface(face)
    kind = a.GetType()
    sign = -1.0 if reversed_ else 1.0
    if kind == GeomAbs_Plane:
        pl = a.Plane()
        n = np.array(_vec(pl.Axis().Direction())) * sign
        return {"kind": "plane", "point": (np.array(_vec(pl.Location())) * scale).tolist(),
                "normal": n.tolist()}  # fmt: skip
    if kind == GeomAbs_Cylinder:
        cy = a.Cylinder()
        # The natural normal of Open CASCADE's cylinder points away from the axis; a
        # reversed face has the material outside it (a hole).
        return {
            "kind": "cylinder",
            "point": (np.array(_vec(cy.Location())) * scale).tolist(),
            "axis": _vec(cy.Axis().Direction()),
            "radius": float(cy.Radius()) * scale,
            "outward": not reversed_,
        }
    names = {
        "GeomAbs_Cone": "cone",
        "GeomAbs_Sphere": "sphere",
        "GeomAbs_Torus": "torus",
        "GeomAbs_BezierSurface": "bezier",
        "GeomAbs_BSplineSurface": "bspline",
        "GeomAbs_SurfaceOfRevolution": "revolution",
        "GeomAbs_SurfaceOfExtrusion": "extrusion",
        "GeomAbs_OffsetSurface": "offset",
    }
    return {"kind": names.get(str(kind.name), "other")}
