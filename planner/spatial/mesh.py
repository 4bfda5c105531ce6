"""Spatial parts: closed triangle meshes in the user's frame at the nominal pose.

A :class:`Mesh` is checked when built: finite coordinates, faces that index its
vertices, no degenerate faces, watertight (every edge shared by exactly two faces),
consistently wound, one body, positive volume (an inside-out mesh is flipped, with a
note). A mesh that fails any check raises a one-line :class:`PartError` naming the
problem. The origin of rotations is the volume centroid and the radius R is the largest
vertex distance from it, as for planar parts.

Files (STL, OBJ, PLY, OFF, GLB) are read through trimesh; units come from the ``units``
argument, else from the file, else millimetres (with a note). Built-ins are in
:mod:`planner.spatial.shapes`.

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

from planner.core.units import canonical_unit
from planner.errors import PartError

__all__ = ["Mesh", "rotation_matrix", "MESH_SUFFIXES", "DEGENERATE_RTOL", "SLIVER_POLICIES"]

#: File suffixes a mesh part can be read from (lower case, with the dot).
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb")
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
            from planner.spatial.facets import Facets  # facets imports this module

            self._cache["facets"] = Facets.of(self)
        return self._cache["facets"]

    @property
    def patches(self):
        """The smooth surface patches (:class:`planner.spatial.patches.SurfacePatches`)."""
        if "patches" not in self._cache:
            from planner.spatial.patches import SurfacePatches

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
        else is repaired, so a broken file is refused with the reason.

        Raises
        ------
        PartError
            An unreadable file, an unknown suffix, or a mesh that fails a check.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in MESH_SUFFIXES:
            raise PartError(f"{path}: not a mesh file (expected one of {', '.join(MESH_SUFFIXES)})")
        if not path.is_file():
            raise PartError(f"{path}: no such file")
        if units is not None and canonical_unit(units) is None:
            raise PartError(f"unknown length unit {units!r:.40}")  # as for planar parts
        if suffix == ".stl":
            problem = _stl_problem(path)
            if problem:
                raise PartError(f"{path}: {problem}")
        try:
            tm = trimesh.load(str(path), force="mesh", process=False)
        except ModuleNotFoundError:
            # trimesh reaches for an optional text decoder when a file parses as nothing
            # (found by review: "No module named 'charset_normalizer'" sent users to pip).
            raise PartError(f"{path}: not a readable {suffix[1:].upper()} file") from None
        except Exception as exc:  # trimesh raises many types for malformed files
            raise PartError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
        if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
            raise PartError(f"{path}: the file holds no triangles")
        if not np.isfinite(np.asarray(tm.vertices, float)).all():
            # Before merging: trimesh's vertex grouping casts NaN to int with a warning.
            raise PartError(f"{path}: a vertex coordinate is not a finite number")
        tm.merge_vertices()
        file_units = getattr(tm, "units", None)
        out = cls(
            np.asarray(tm.vertices, float),
            np.asarray(tm.faces, np.int64),
            name=name or path.stem,
            units=units or file_units or "mm",
            source=str(path),
            slivers=slivers,
        )
        if units is None and file_units is None:
            out.notes.append("the file gives no units: millimetres assumed")
        return out

    @classmethod
    def builtin(cls, name: str) -> Mesh:
        """A built-in spatial part (see :func:`planner.spatial.shapes.names`)."""
        from planner.spatial.shapes import make  # mesh_shapes imports this module

        return make(name)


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


def _stl_problem(path: Path) -> str | None:
    """Why ``path`` is no STL trimesh can read, or None (binary of the right size, or text).

    A binary STL is an 80-byte header, a triangle count n and 50 bytes a triangle: its
    size is 84 + 50 n exactly. A text STL starts with "solid" (some binary headers do
    too: the size decides first).
    """
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(84)
    if len(head) == 84:
        n = int.from_bytes(head[80:84], "little")
        if size == 84 + 50 * n:
            return None
    if head.lstrip()[:5].lower() == b"solid":
        return None
    if len(head) < 84:
        return f"not an STL file ({size} bytes, shorter than a binary STL's 84-byte header)"
    return (
        f"not a valid binary STL: its header counts {n} triangles ({84 + 50 * n} bytes), "
        f"the file has {size} bytes (truncated, or not an STL)"
    )
