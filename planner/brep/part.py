"""A STEP solid: its exact faces (planes, cylinders, others) and a fine tessellation.

A :class:`BrepPart` is a :class:`~planner.spatial.mesh.Mesh` (the tessellation, within
``deflection`` of the faces, each triangle naming its face) that also knows the exact
surfaces: the spatial (6-DOF) pipeline runs on it unchanged, and the B-rep's own
candidates, readings and drift (:mod:`planner.brep.candidates`,
:mod:`planner.brep.reading_model`, :mod:`planner.brep.drift`) replace the facet ones
where the surface is a plane or a cylinder. Volume and centroid are Open CASCADE's.

Examples
--------
>>> from planner.brep.surfaces import Surfaces
>>> BrepPart.from_dict({"name": "x"})
Traceback (most recent call last):
...
planner.errors.PlanError: plan: the part's vertices, faces, surfaces and triangle_surface are needed
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.brep.surfaces import Surfaces, checked_record
from planner.errors import PartError, PlanError
from planner.io import registry
from planner.spatial.mesh import Mesh

__all__ = ["BrepPart"]


class BrepPart(Mesh):
    """A solid read from a STEP file: exact faces and their tessellation.

    Parameters
    ----------
    vertices, faces : array_like
        The tessellation (outward wound, watertight).
    triangle_surface : array_like of int, shape (F,)
        The face of each triangle (an index into ``surfaces``).
    surfaces : list of dict
        One record per face (:mod:`planner.brep.surfaces`).
    volume : float
    centroid : array_like, shape (3,)
        Open CASCADE's (the origin of rotations).
    deflection : float
        Largest distance between the tessellation and the faces.
    name, units, source : str
    file_units : str, optional
        The unit of the file it was read from.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from planner.brep.samples import write_sample
    >>> p = BrepPart.from_file(write_sample(pathlib.Path(tempfile.mkdtemp()) / "b.step"))
    >>> p.kinds_summary(), round(p.volume, 3), p.centroid.round(4).tolist(), p.notes
    ('6 planes, 1 cylinder', 7717.257, [20.2931, 10.0, 5.0], ['units from the STEP file: mm'])
    >>> p.surfaces.records[6]["radius"], p.surfaces.records[6]["outward"]
    (3.0, False)
    """

    def __init__(
        self,
        vertices,
        faces,
        triangle_surface,
        surfaces,
        volume: float,
        centroid,
        deflection: float,
        name: str = "part",
        units: str = "mm",
        source: str = "array",
        file_units: str | None = None,
    ) -> None:
        super().__init__(vertices, faces, name=name, units=units, source=source, slivers="keep")
        self.notes = [n for n in self.notes if "sliver" not in n]
        ts = np.asarray(triangle_surface, np.int64).reshape(-1)
        if len(ts) != self.n_faces:
            raise PartError(f"{len(ts)} triangle faces for {self.n_faces} triangles")
        self.surfaces = Surfaces(surfaces)
        if len(ts) and (ts.min() < 0 or ts.max() >= len(self.surfaces)):
            raise PartError(f"a triangle names a face outside the {len(self.surfaces)} faces")
        self.triangle_surface = ts
        self._volume = float(volume)
        self._centroid = np.asarray(centroid, float).reshape(3).copy()
        self.deflection = float(deflection)
        self.file_units = file_units or units

    @property
    def volume(self) -> float:
        """Open CASCADE's volume of the solid."""
        return self._volume

    @property
    def centroid(self) -> np.ndarray:
        """Open CASCADE's centroid of the solid: the origin of rotations."""
        return self._centroid.copy()

    @property
    def n_surfaces(self) -> int:
        """The number of B-rep faces."""
        return len(self.surfaces)

    def kinds_summary(self) -> str:
        """``"14 planes, 3 cylinders"``: the faces by kind."""
        counts: dict[str, int] = {}
        for k in self.surfaces.kind:
            counts[k] = counts.get(k, 0) + 1
        return ", ".join(f"{n} {k}{'s' if n > 1 else ''}" for k, n in counts.items())

    # -- files -------------------------------------------------------------------------
    @classmethod
    def from_file(
        cls,
        path: str | Path,
        units: str | None = None,
        solid: int | None = None,
        deflection: float | None = None,
        name: str | None = None,
    ) -> BrepPart:
        """Read a STEP file (one solid: the largest by volume unless ``solid`` says).

        Raises
        ------
        PartError
            One line naming the file: no Open CASCADE (naming the extra to install), an
            unreadable file, no solid, an unknown unit.
        """
        path = Path(path)
        data = registry.read(path, "solid", units=units, solid=solid, deflection=deflection)
        out = cls(
            data.vertices,
            data.faces,
            data.triangle_surface,
            data.surfaces,
            data.volume,
            data.centroid,
            data.deflection,
            name=name or path.stem,
            units=data.units,
            source=str(path),
            file_units=data.file_units,
        )
        out.notes = [*data.notes, *out.notes]
        return out

    def to_dict(self) -> dict:
        """The part object of ``probe-plan/2``: the mesh's fields, and the faces."""
        out = super().to_dict()
        out.update(
            surfaces=self.surfaces.records,
            triangle_surface=self.triangle_surface.tolist(),
            volume=self.volume,
            centroid=self.centroid.tolist(),
            deflection=self.deflection,
            file_units=self.file_units,
        )
        return out

    @classmethod
    def from_dict(cls, pd: dict) -> BrepPart:
        """The part of a plan file (as :meth:`to_dict` wrote it), checked.

        Raises
        ------
        PlanError
            Fields missing or malformed.
        """
        need = ("vertices", "faces", "surfaces", "triangle_surface")
        if not all(k in pd for k in need):
            raise PlanError(
                "plan: the part's vertices, faces, surfaces and triangle_surface are needed"
            )
        if not isinstance(pd["surfaces"], list):
            raise PlanError("plan: part.surfaces must be a list of face records")
        records = [checked_record(i, r) for i, r in enumerate(pd["surfaces"])]
        try:
            return cls(
                pd["vertices"],
                pd["faces"],
                pd["triangle_surface"],
                records,
                float(pd["volume"]),
                pd["centroid"],
                float(pd.get("deflection", 0.0)),
                name=pd.get("name", "part"),
                units=pd.get("units", "mm"),
                source=pd.get("source", "plan"),
                file_units=pd.get("file_units"),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise PlanError(f"plan: a malformed STEP part ({exc})") from None
        except PartError as exc:
            raise PlanError(f"plan: {exc}") from None

    def __repr__(self) -> str:
        return f"BrepPart({self.name!r}, {self.kinds_summary()}, {self.units})"
