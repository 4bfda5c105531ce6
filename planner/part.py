"""Polygonal parts: validation, geometry, file loaders and built-in shapes.

A :class:`Part` is a simple polygon given in the user's frame at the nominal pose.
Everything downstream (probes, displacement space, simulation) uses the conventions
fixed here: vertices are stored counter-clockwise, the frame's origin for rotations
is the area centroid, and the radius R (largest vertex distance from the centroid)
weights rotations in the pose metric.

Examples
--------
>>> from planner.part import Part
>>> part = Part([[0, 0], [40, 0], [40, 25], [0, 25]], name="plate")
>>> part.area, tuple(part.centroid)
(1000.0, (20.0, 12.5))
>>> round(part.radius, 3)
23.585
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely

__all__ = ["Part", "PartError", "builtin_names", "DXF_CHORD_TOLERANCE"]

#: Largest sagitta (mm, or drawing units) allowed when arcs and circles are polygonized.
DXF_CHORD_TOLERANCE = 0.01


class PartError(ValueError):
    """A part outline that cannot be used, with a message naming the problem and where."""


def _format_point(p: np.ndarray) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g})"


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _as_vertex_array(vertices: object) -> np.ndarray:
    try:
        v = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PartError(f"vertices must be numbers in an N x 2 array: {exc}") from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise PartError(f"vertices must be an N x 2 array, got shape {v.shape}")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if bad.size:
        raise PartError(f"vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    return v


def _clean_outline(v: np.ndarray, notes: list[str]) -> np.ndarray:
    """Drop the closing repeat, merge duplicate and collinear vertices, orient CCW."""
    if len(v) < 3:
        raise PartError(f"a part needs at least 3 vertices, got {len(v)}")
    scale = float(np.ptp(v, axis=0).max()) or 1.0
    if len(v) > 3 and np.allclose(v[0], v[-1], rtol=0, atol=1e-12 * scale):
        v = v[:-1]
    if abs(_signed_area(v)) <= 1e-12 * scale * scale:
        raise PartError("zero area: the outline encloses no area")
    # Consecutive duplicates (cyclically).
    step = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    dup = step <= 1e-12 * scale
    if dup.any():
        notes.append(f"merged {int(dup.sum())} duplicate consecutive vertices")
        v = v[~dup]
    if len(v) < 3:
        raise PartError(f"a part needs at least 3 distinct vertices, got {len(v)}")
    # Collinear vertices: repeat until stable, since merging can expose new ones.
    merged = 0
    while len(v) >= 3:
        prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
        a, b = v - prev, nxt - v
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        norms = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        collinear = np.abs(cross) <= 1e-12 * norms
        if not collinear.any():
            break
        reverse = collinear & (np.einsum("ij,ij->i", a, b) < 0)
        if reverse.any():
            i = int(np.flatnonzero(reverse)[0])
            raise PartError(
                f"self-intersection: the outline doubles back on itself at vertex {i} "
                f"{_format_point(v[i])}"
            )
        # Drop every other collinear vertex per pass so neighbours are judged afresh.
        idx = np.flatnonzero(collinear)
        keep = np.ones(len(v), bool)
        keep[idx[::2]] = False
        merged += int((~keep).sum())
        v = v[keep]
    if merged:
        notes.append(f"merged {merged} collinear vertices")
    if len(v) < 3:
        raise PartError("zero area: all vertices are collinear")
    area = _signed_area(v)
    if abs(area) <= 1e-12 * scale * scale:
        raise PartError("zero area: the outline encloses no area")
    if area < 0:
        notes.append("vertices were clockwise; reoriented to counter-clockwise")
        v = v[::-1].copy()
    return v


def _check_simple(v: np.ndarray) -> None:
    """Raise PartError naming two crossing edges, using an STR-tree (O(n log n))."""
    n = len(v)
    if n == 3:
        return
    segs = shapely.linestrings(np.stack([v, np.roll(v, -1, axis=0)], axis=1))
    tree = shapely.STRtree(segs)
    i, j = tree.query(segs, predicate="intersects")
    keep = i < j
    i, j = i[keep], j[keep]
    adjacent = (j - i == 1) | ((i == 0) & (j == n - 1))
    i, j = i[~adjacent], j[~adjacent]
    if i.size:
        a, b = int(i[0]), int(j[0])
        hit = shapely.intersection(segs[a], segs[b])
        p = np.asarray(shapely.get_coordinates(hit))[0]
        raise PartError(
            f"self-intersection: edge {a} (vertex {a} to {(a + 1) % n}) crosses edge {b} "
            f"(vertex {b} to {(b + 1) % n}) at {_format_point(p)}"
        )


@dataclass(frozen=True, eq=False)
class Part:
    """A simple polygonal part at its nominal pose.

    Parameters
    ----------
    vertices : array_like, shape (N, 2)
        Outline in the user's frame at the nominal pose, either orientation. A closing
        repeat of the first vertex, consecutive duplicates and collinear vertices are
        merged; clockwise input is reoriented. Each of these is recorded in ``notes``.
    name : str
        A label carried into plans and reports.
    units : str
        Length unit of the coordinates (``sigma``, ``eps`` and Gamma share it).
    notes : sequence of str, optional
        Notes from a loader (for example "holes ignored"); cleaning notes are appended.

    Raises
    ------
    PartError
        Fewer than 3 vertices, non-numeric or non-finite values, zero area, or a
        self-intersection (naming the two edges and the crossing point).

    Examples
    --------
    >>> p = Part([[0, 0], [0, 10], [10, 10], [10, 0]])
    >>> p.notes
    ['vertices were clockwise; reoriented to counter-clockwise']
    >>> p.normals[0].tolist()
    [0.0, -1.0]
    """

    vertices: np.ndarray
    name: str = "part"
    units: str = "mm"
    notes: list[str] = field(default_factory=list)

    def __init__(
        self,
        vertices: object,
        name: str = "part",
        units: str = "mm",
        notes: Sequence[str] = (),
    ) -> None:
        all_notes = list(notes)
        v = _clean_outline(_as_vertex_array(vertices), all_notes)
        _check_simple(v)
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "units", str(units))
        object.__setattr__(self, "notes", all_notes)
        object.__setattr__(self, "_cache", {})

    # -- geometry ---------------------------------------------------------------------
    def _cached(self, key: str, fn):
        cache = self._cache  # type: ignore[attr-defined]
        if key not in cache:
            value = fn()
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            cache[key] = value
        return cache[key]

    @property
    def n_edges(self) -> int:
        """Number of edges (equal to the number of stored vertices)."""
        return len(self.vertices)

    @property
    def area(self) -> float:
        """Enclosed area (positive)."""
        return self._cached("area", lambda: _signed_area(self.vertices))

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid: the origin of rotations in every pose displacement."""

        def compute() -> np.ndarray:
            v = self.vertices
            # Shift first so the shoelace sums stay well conditioned far from the origin.
            ref = v.mean(axis=0)
            x, y = (v - ref).T
            xn, yn = np.roll(x, -1), np.roll(y, -1)
            cross = x * yn - xn * y
            a = cross.sum() / 2.0
            cx = ((x + xn) * cross).sum() / (6.0 * a)
            cy = ((y + yn) * cross).sum() / (6.0 * a)
            return ref + np.array([cx, cy])

        return self._cached("centroid", compute)

    @property
    def radius(self) -> float:
        """R: the largest distance from the centroid to a vertex (weights rotations)."""
        return self._cached(
            "radius", lambda: float(np.linalg.norm(self.vertices - self.centroid, axis=1).max())
        )

    @property
    def edges(self) -> np.ndarray:
        """Edges as an (N, 2, 2) array; edge i runs from vertex i to vertex i + 1."""
        return self._cached(
            "edges", lambda: np.stack([self.vertices, np.roll(self.vertices, -1, axis=0)], 1)
        )

    @property
    def edge_lengths(self) -> np.ndarray:
        """Length of each edge."""
        return self._cached(
            "lengths", lambda: np.linalg.norm(self.edges[:, 1] - self.edges[:, 0], axis=1)
        )

    @property
    def tangents(self) -> np.ndarray:
        """Unit direction of each edge (from vertex i to vertex i + 1)."""
        return self._cached(
            "tangents",
            lambda: (self.edges[:, 1] - self.edges[:, 0]) / self.edge_lengths[:, None],
        )

    @property
    def normals(self) -> np.ndarray:
        """Outward unit normal of each edge (the tangent turned clockwise, as CCW)."""
        return self._cached(
            "normals", lambda: np.stack([self.tangents[:, 1], -self.tangents[:, 0]], 1)
        )

    @property
    def is_convex(self) -> bool:
        """True when no interior angle exceeds 180 degrees."""

        def compute() -> bool:
            t = self.tangents
            tn = np.roll(t, -1, axis=0)
            return bool((t[:, 0] * tn[:, 1] - t[:, 1] * tn[:, 0] >= 0).all())

        return self._cached("convex", compute)

    @property
    def polygon(self) -> shapely.Polygon:
        """The outline as a prepared shapely polygon."""

        def compute() -> shapely.Polygon:
            poly = shapely.Polygon(self.vertices)
            shapely.prepare(poly)
            return poly

        return self._cached("polygon", compute)

    @property
    def edge_tree(self) -> shapely.STRtree:
        """An STR-tree over the edges as line strings (indices are edge numbers)."""
        return self._cached("tree", lambda: shapely.STRtree(shapely.linestrings(self.edges)))

    def transformed(self, displacement: Sequence[float]) -> np.ndarray:
        """Vertices after a pose displacement (x, y, theta) about the centroid.

        Parameters
        ----------
        displacement : sequence of 3 floats
            Translation (x, y) in the part's units and rotation theta in radians,
            applied as: rotate about the centroid, then translate.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
        """
        x, y, th = (float(d) for d in displacement)
        c, s = math.cos(th), math.sin(th)
        rel = self.vertices - self.centroid
        rot = np.column_stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]])
        return rot + self.centroid + np.array([x, y])

    def to_dict(self) -> dict:
        """The ``part`` object of the ``probe-plan/1`` JSON schema."""
        return {
            "name": self.name,
            "units": self.units,
            "vertices": self.vertices.tolist(),
            "centroid": self.centroid.tolist(),
            "radius": self.radius,
        }

    def __repr__(self) -> str:
        return f"Part({self.name!r}, {self.n_edges} edges, R={self.radius:.4g} {self.units})"

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path, chord_tolerance: float = DXF_CHORD_TOLERANCE) -> Part:
        """Load a part by file suffix.

        Parameters
        ----------
        path : str or Path
            ``.json`` (``{"name", "units", "vertices"}`` or GeoJSON), ``.geojson``,
            ``.wkt`` or ``.dxf``.
        chord_tolerance : float
            For DXF: the largest distance between an arc and its polygonization.

        Raises
        ------
        PartError
            Missing or unreadable file, unknown suffix, or no usable outline in it.
        """
        from planner import loaders

        return loaders.load(Path(path), chord_tolerance)

    @classmethod
    def builtin(cls, name: str) -> Part:
        """A built-in part by name; see :func:`builtin_names`.

        Examples
        --------
        >>> Part.builtin("gear:12").n_edges
        48
        >>> Part.builtin("random:50:7").n_edges
        50
        """
        from planner import shapes

        return shapes.make(name)

    @classmethod
    def resolve(cls, spec: str) -> Part:
        """A part from a command-line spec: an existing file path, else a built-in name."""
        path = Path(spec)
        if path.suffix and (path.exists() or "/" in spec or path.suffix.lower() in _SUFFIXES):
            return cls.from_file(path)
        return cls.builtin(spec)


_SUFFIXES = {".json", ".geojson", ".wkt", ".dxf"}


def builtin_names() -> list[str]:
    """Names accepted by :meth:`Part.builtin` (``gear:N`` and ``random:N:SEED`` as patterns)."""
    from planner import shapes

    return shapes.names()


def load_json_text(text: str, source: str) -> dict:
    """Parse JSON, raising PartError naming the file and position on failure."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise PartError(f"{source}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
