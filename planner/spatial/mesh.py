"""Spatial parts: closed triangle meshes in the user's frame at the nominal pose.

A :class:`Mesh` is checked when built: finite coordinates, faces that index its
vertices, no degenerate faces, watertight (every edge shared by exactly two faces),
consistently wound, one body, positive volume (an inside-out mesh is flipped, with a
note). A mesh that fails any check raises a one-line :class:`PartError` naming the
problem. The origin of rotations is the volume centroid and the radius R is the largest
vertex distance from it, as for planar parts.

Files (STL, OBJ, PLY, OFF, GLB) are read through trimesh, by suffix in
:mod:`planner.io.registry`; units come from the ``units`` argument, else from the file,
else millimetres (with a note). Built-ins are the solids of :mod:`planner.spatial.solids`
(as arrays; :mod:`planner.spatial.shapes` builds meshes from them).

Examples
--------
>>> from planner.spatial.mesh import Mesh
>>> m = Mesh.builtin("tetrahedron")
>>> m.n_faces, m.units, round(m.volume, 6)
(4, 'mm', 1333.333333)
>>> Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
Traceback (most recent call last):
...
planner.errors.PartError: mesh 'part': not watertight (3 edges used by 1 face, not 2)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

from planner.errors import PartError
from planner.io import registry
from planner.io.meshes import MESH_SUFFIXES
from planner.spatial import solids
from planner.spatial.facets import Facets
from planner.spatial.patches import SurfacePatches

__all__ = ["Mesh", "rotation_matrix", "MESH_SUFFIXES", "DEGENERATE_RTOL", "SLIVER_POLICIES"]

# MESH_SUFFIXES (the suffixes a mesh is read from) is defined with the mesh reader in
# planner.io.meshes; it stays importable from here.
#: A face is degenerate when its height (twice its area over its longest edge) is below
#: this fraction of R: its vertices are collinear within float noise, so it has no normal.
DEGENERATE_RTOL = 1e-9
#: What to do with degenerate faces: refuse the mesh, or keep zero-area slivers that
#: close the surface between their neighbours (no probe ever targets them).
SLIVER_POLICIES = ("reject", "keep")


class Mesh:
    """A closed, consistently wound triangle mesh of one body.

    Parameters
    ----------
    vertices : array_like, shape (V, 3)
        Coordinates in the user's frame at the nominal pose.
    faces : array_like of int, shape (F, 3)
        Vertex indices of each triangle.
    name, units, source : str
        Shown in plans; ``source`` says where the mesh came from.
    slivers : {"reject", "keep"}
        Degenerate faces raise PartError ("reject"), or are kept as zero-area slivers.

    Attributes
    ----------
    vertices : numpy.ndarray, shape (V, 3)
    faces : numpy.ndarray of int, shape (F, 3)
    degenerate : numpy.ndarray of bool, shape (F,)
        The kept slivers (all False under "reject").
    notes : list of str

    Raises
    ------
    PartError
        Any failed check, named in one line.

    Examples
    --------
    >>> m = Mesh.builtin("tetrahedron")
    >>> m.n_faces, round(m.volume, 3)
    (4, 1333.333)
    """

    def __init__(
        self,
        vertices: np.ndarray | Sequence[Sequence[float]],
        faces: np.ndarray | Sequence[Sequence[int]],
        name: str = "part",
        units: str = "mm",
        source: str = "array",
        slivers: str = "reject",
    ) -> None:
        self.name, self.units, self.source = str(name), str(units), str(source)
        self.notes: list[str] = []
        #: True when the file gave no units and its numbers were read as ``units``.
        self.units_assumed = False
        if slivers not in SLIVER_POLICIES:
            raise PartError(f"slivers must be one of {SLIVER_POLICIES}, got {slivers!r}")
        v = _array(vertices, float, 3, self._where("vertices"))
        f = _array(faces, None, 3, self._where("faces"))
        if not np.isfinite(v).all():
            raise PartError(f"{self._where('vertices')}: coordinates must be finite numbers")
        if not np.issubdtype(f.dtype, np.integer):
            if not (np.isfinite(f).all() and (f == np.round(f)).all()):
                raise PartError(f"{self._where('faces')}: indices must be integers")
            f = f.astype(np.int64)
        if len(f) < 4 or len(v) < 4:
            if len(f) and f.min() >= 0 and f.max() < len(v):
                self._check_topology(v, f.astype(np.int64))
            raise PartError(f"{self._where('faces')}: a closed mesh needs at least 4 faces")
        if f.min() < 0 or f.max() >= len(v):
            raise PartError(
                f"{self._where('faces')}: index {int(f.max() if f.max() >= len(v) else f.min())}"
                f" is outside the {len(v)} vertices"
            )
        self.vertices = v.copy()
        self.faces = f.astype(np.int64)
        scale = float(np.ptp(v, axis=0).max())
        if not scale > 0:
            raise PartError(f"{self._where('vertices')}: all vertices coincide")
        self.degenerate = self._degenerate(scale)
        n_bad = int(self.degenerate.sum())
        if n_bad and slivers == "reject":
            first = int(np.flatnonzero(self.degenerate)[0])
            raise PartError(
                f"{self._where('faces')}: {n_bad} degenerate (collinear) face"
                f"{'s' if n_bad > 1 else ''}, first {first}; slivers='keep' keeps zero-area "
                "slivers that close the surface"
            )
        if n_bad:
            self.notes.append(f"{n_bad} zero-area sliver faces kept; no probe targets them")
        self._tm = trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)
        self._check_topology(self.vertices, self.faces)
        if self._tm.volume < 0:
            self.faces = self.faces[:, ::-1].copy()
            self._tm = trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)
            self.notes.append("faces were wound inward; flipped to face outward")
        if not self._tm.volume > 0:
            raise PartError(f"mesh {self.name!r}: encloses no volume")
        self._cache: dict = {}

    def _where(self, what: str) -> str:
        return f"mesh {self.name!r} {what}"

    def _degenerate(self, scale: float) -> np.ndarray:
        tri = self.vertices[self.faces]
        e = np.stack([tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2]], 1)
        longest = np.linalg.norm(e, axis=2).max(axis=1)
        double_area = np.linalg.norm(np.cross(e[:, 0], -e[:, 2]), axis=1)
        repeated = (self.faces[:, 0] == self.faces[:, 1]) | (self.faces[:, 1] == self.faces[:, 2])
        repeated |= self.faces[:, 0] == self.faces[:, 2]
        # Height over the longest edge, against the mesh's size (collinear within noise).
        return repeated | (double_area <= DEGENERATE_RTOL * scale * np.maximum(longest, 1e-300))

    def _check_topology(self, v: np.ndarray, f: np.ndarray) -> None:
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        # One integer per undirected edge: a 1-D unique, far faster than rows.
        _, counts = np.unique(edges[:, 0] * (int(f.max()) + 1) + edges[:, 1], return_counts=True)
        if (counts != 2).any():
            bad = counts[counts != 2]
            what = "1 face" if bad[0] == 1 else f"{int(bad[0])} faces"
            raise PartError(
                f"mesh {self.name!r}: not watertight ({int(len(bad))} edges used by {what}, not 2)"
            )
        tm = getattr(self, "_tm", None)
        if tm is None or tm.faces is not f and not np.array_equal(tm.faces, f):
            tm = trimesh.Trimesh(v, f, process=False, validate=False)
        if not tm.is_winding_consistent:
            raise PartError(f"mesh {self.name!r}: faces are not consistently wound")
        bodies = int(tm.body_count)
        if bodies != 1:
            raise PartError(f"mesh {self.name!r}: {bodies} separate bodies, expected one")

    # -- geometry --------------------------------------------------------------------
    @property
    def trimesh(self) -> trimesh.Trimesh:
        """The mesh as a :class:`trimesh.Trimesh` (do not modify it)."""
        return self._tm

    @property
    def n_faces(self) -> int:
        """Number of triangles."""
        return len(self.faces)

    @property
    def volume(self) -> float:
        """Enclosed volume."""
        return float(self._tm.volume)

    @property
    def centroid(self) -> np.ndarray:
        """The volume centroid: the origin of rotations."""
        if "centroid" not in self._cache:
            self._cache["centroid"] = np.asarray(self._tm.center_mass, float).copy()
        return self._cache["centroid"].copy()

    @property
    def radius(self) -> float:
        """R: the largest vertex distance from the centroid (the rotation weight)."""
        if "radius" not in self._cache:
            d = np.linalg.norm(self.vertices - self.centroid, axis=1)
            self._cache["radius"] = float(d.max())
        return self._cache["radius"]

    @property
    def triangles(self) -> np.ndarray:
        """Face corner coordinates, shape (F, 3, 3) (computed once; do not modify)."""
        if "triangles" not in self._cache:
            self._cache["triangles"] = self.vertices[self.faces]
        return self._cache["triangles"]

    @property
    def face_normals(self) -> np.ndarray:
        """Outward unit normals, shape (F, 3); zero rows for kept slivers."""
        if "normals" not in self._cache:
            tri = self.triangles
            c = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            length = np.linalg.norm(c, axis=1)
            ok = ~self.degenerate
            out = np.zeros_like(c)
            out[ok] = c[ok] / length[ok, None]
            self._cache["normals"] = out
        return self._cache["normals"]

    @property
    def facets(self):
        """The planar facets (:class:`planner.spatial.facets.Facets`), computed once."""
        if "facets" not in self._cache:
            self._cache["facets"] = Facets.of(self)
        return self._cache["facets"]

    @property
    def patches(self):
        """The smooth surface patches (:class:`planner.spatial.patches.SurfacePatches`)."""
        if "patches" not in self._cache:
            self._cache["patches"] = SurfacePatches.of(self)
        return self._cache["patches"]

    def transformed(self, displacement: Sequence[float]) -> np.ndarray:
        """Vertices displaced by ``(x, y, z, rx, ry, rz)``: rotate about the centroid, then
        translate (the rotation vector in radians)."""
        d = np.asarray(displacement, float).ravel()
        if d.shape != (6,):
            raise ValueError(f"a spatial displacement has 6 numbers, got {d.size}")
        Q = rotation_matrix(d[3:])
        c = self.centroid
        return (self.vertices - c) @ Q.T + c + d[:3]

    def to_dict(self) -> dict:
        """The part object of ``probe-plan/2``."""
        return {
            "name": self.name,
            "units": self.units,
            "source": self.source,
            "centroid": self.centroid.tolist(),
            "radius": self.radius,
            "vertices": self.vertices.tolist(),
            "faces": self.faces.tolist(),
        }

    def converted(self, units: str) -> Mesh:
        """The same mesh scaled to other units ("m", "mm", "in", ...)."""
        try:
            factor = float(trimesh.units.unit_conversion(self.units, units))
        except (ValueError, KeyError, TypeError):
            raise PartError(f"unknown units {units!r} (or {self.units!r})") from None
        out = Mesh(
            self.vertices * factor,
            self.faces,
            self.name,
            units,
            self.source,
            "keep" if self.degenerate.any() else "reject",
        )
        out.notes = [*self.notes, f"converted from {self.units} to {units}"]
        return out

    def __repr__(self) -> str:
        return f"Mesh({self.name!r}, {self.n_faces} faces, {self.units})"

    # -- constructors ----------------------------------------------------------------
    @classmethod
    def from_file(
        cls,
        path: str | Path,
        units: str | None = None,
        name: str | None = None,
        slivers: str = "reject",
    ) -> Mesh:
        """Read a mesh file (STL, OBJ, PLY, OFF, GLB) through trimesh.

        Duplicate vertices are merged (STL stores each triangle's corners apart); nothing
        else is repaired, so a broken file is refused with the reason
        (:func:`planner.io.meshes.read_mesh`).

        Raises
        ------
        PartError
            An unreadable file, an unknown suffix, or a mesh that fails a check.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> f = pathlib.Path(tempfile.mkdtemp()) / "box.stl"
        >>> _ = trimesh.creation.box((10, 20, 30)).export(f)
        >>> m = Mesh.from_file(f)
        >>> m.name, m.n_faces, round(m.volume), m.notes
        ('box', 12, 6000, ['the file gives no units: millimetres assumed'])
        >>> Mesh.from_file(f.with_suffix(".dxf"))  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        planner.errors.PartError: .../box.dxf: not a mesh file (unknown mesh file type '.dxf'; ...)
        """
        path = Path(path)
        data = registry.read(path, "mesh", units=units)
        out = cls(
            data.vertices,
            data.faces,
            name=name or path.stem,
            units=units or data.units or "mm",
            source=str(path),
            slivers=slivers,
        )
        if units is None and data.units is None:
            out.notes.append("the file gives no units: millimetres assumed")
            out.units_assumed = True
        return out

    @classmethod
    def builtin(cls, name: str) -> Mesh:
        """A built-in spatial part (see :func:`planner.spatial.solids.names`).

        Raises
        ------
        PartError
            An unknown name.

        Examples
        --------
        >>> m = Mesh.builtin("Tetrahedron")
        >>> m.name, m.n_faces, m.source
        ('tetrahedron', 4, 'builtin')
        """
        vertices, faces, key = solids.solid(name)
        return cls(vertices, faces, name=key, source="builtin")


def rotation_matrix(r: Sequence[float]) -> np.ndarray:
    """The rotation matrix of a rotation vector (Rodrigues' formula).

    Examples
    --------
    >>> Q = rotation_matrix([0, 0, math.pi / 2])
    >>> np.round(Q @ [1.0, 0, 0], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    r = np.asarray(r, float).ravel()
    theta = float(np.linalg.norm(r))
    if theta < 1e-300:
        return np.eye(3)
    k = r / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * (K @ K)


def _array(data, dtype, cols: int, where: str) -> np.ndarray:
    try:
        arr = np.asarray(data, dtype=dtype)
    except (TypeError, ValueError):
        raise PartError(f"{where}: expected an (n, {cols}) array of numbers") from None
    if arr.ndim != 2 or arr.shape[1] != cols or not np.issubdtype(arr.dtype, np.number):
        raise PartError(f"{where}: expected an (n, {cols}) array of numbers, got {arr.shape}")
    return arr
