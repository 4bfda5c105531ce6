"""Polygonal parts: geometry, and their constructors from files and built-in shapes.

A :class:`Part` is a simple polygon given in the user's frame at the nominal pose.
Everything downstream (probes, displacement space, simulation) uses the conventions
fixed here: vertices are stored counter-clockwise, the frame's origin for rotations
is the area centroid, and the radius R (largest vertex distance from the centroid)
weights rotations in the pose metric. Input checks live in :mod:`planner.planar.outline`;
every bad input ends as a one-line :class:`~planner.errors.PartError`.

Files are read by suffix through :mod:`planner.io.registry` (whose readers return plain
outlines, never parts) and built-ins come as vertex arrays from
:mod:`planner.planar.shapes`: both sit below this module.

Examples
--------
>>> from planner.planar.part import Part
>>> part = Part([[0, 0], [40, 0], [40, 25], [0, 25]], name="plate")
>>> part.area, part.centroid.tolist()
(1000.0, [20.0, 12.5])
>>> round(part.radius, 3)
23.585
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely

from planner.core.units import canonical_unit, convert
from planner.defaults import DXF_CHORD_TOLERANCE
from planner.errors import PartError
from planner.io import registry
from planner.io.records import Drawing, Original
from planner.messages import show_path
from planner.planar import shapes
from planner.planar.features import Arc, Feature, Line, fit_features, line_features
from planner.planar.fit_error import feature_deviations
from planner.planar.outline import MAX_COORDINATE, clean_outline, signed_area

# PartError is defined in planner.errors and DXF_CHORD_TOLERANCE in planner.defaults;
# both stay importable from here.
__all__ = [
    "Part",
    "PartError",
    "builtin_names",
    "original_from_dict",
    "DXF_CHORD_TOLERANCE",
    "MAX_COORDINATE",
]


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
    curves : float, optional
        Fit circular arcs to smooth chains of edges within this distance
        (:func:`planner.planar.features.fit_features`); default: every edge is a line.
    boundary : sequence of Line and Arc, optional
        The exact boundary features, in order (from a probe-plan/2 file); each polygon
        edge is assigned to the feature nearest its midpoint.
    holes : sequence of (k, 2) arrays, optional
        Loops inside the outline, as a drawing gave them (``holes`` attribute): drawn
        in plots only, since a probe from outside never meets them.
    original : Original, optional
        The drawing's own geometry along the outline (:class:`planner.io.records.Original`):
        what the features were fitted to. Probes on a feature that deviates from it are
        certified with that deviation added to eps (:mod:`planner.planar.fit_error`), and
        a simulation meshes it (:meth:`fine_vertices`).

    Raises
    ------
    PartError
        Fewer than 3 distinct vertices; values that are not numbers (strings and
        booleans included), not finite, or beyond :data:`MAX_COORDINATE`; a
        self-intersection (naming the repeated vertex, or the two edges and the
        crossing point), checked before zero area. See :mod:`planner.planar.outline`.

    Examples
    --------
    >>> p = Part([[0, 0], [0, 10], [10, 10], [10, 0]])
    >>> p.notes
    ['vertices were clockwise; reoriented to counter-clockwise']
    >>> p.vertices[0].tolist(), p.normals[0].tolist()
    ([10.0, 0.0], [1.0, 0.0])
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
        curves: float | None = None,
        boundary: Sequence[Feature] | None = None,
        holes: Sequence | None = None,
        original: Original | None = None,
    ) -> None:
        v, cleaning = clean_outline(vertices)
        if original is not None and signed_area(original.points) < 0:
            original = original.reversed()  # counter-clockwise, as the outline
        all_notes = [*notes, *cleaning]
        v.setflags(write=False)
        if boundary is not None:
            feats, owner = list(boundary), _nearest_feature(v, list(boundary))
        elif curves is not None:
            feats, owner = fit_features(v, float(curves))
            arcs = sum(f.kind == "arc" for f in feats)
            if arcs:
                all_notes.append(
                    f"{arcs} circular arc(s) fitted within {float(curves):.3g} {units}; "
                    f"{len(feats) - arcs} line(s)"
                )
        else:
            feats, owner = line_features(v)
        owner.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "units", str(units))
        object.__setattr__(self, "notes", all_notes)
        object.__setattr__(self, "_boundary", tuple(feats))
        object.__setattr__(self, "_owner", owner)
        object.__setattr__(self, "_original", original)
        object.__setattr__(self, "_cache", {})
        kept = []
        for h in holes or ():
            h = np.array(h, dtype=float)
            h.setflags(write=False)
            kept.append(h)
        # Loops inside the outline, for pictures only: a probe from outside never meets
        # them, so nothing is planned on them (and a plan file does not keep them).
        object.__setattr__(self, "holes", tuple(kept))
        if original is not None:
            dev = feature_deviations(self)
            if dev.any():
                self.notes.append(
                    f"{int((dev > 0).sum())} feature(s) deviate from the drawing by up to "
                    f"{float(dev.max()):.3g} {units}: "
                    f"{_DEVIATION_NOTE}"
                )

    @property
    def original(self) -> Original | None:
        """The drawing's own geometry the features were fitted to, or None (the polygon
        and its features are the part)."""
        return self._original  # type: ignore[attr-defined]

    # -- boundary features ------------------------------------------------------------
    @property
    def boundary(self) -> tuple[Feature, ...]:
        """The exact boundary: lines and circular arcs in order (:mod:`planner.planar.features`).

        Examples
        --------
        >>> [f.kind for f in Part([[0, 0], [1, 0], [0, 1]]).boundary]
        ['line', 'line', 'line']
        """
        return self._boundary  # type: ignore[attr-defined]

    @property
    def edge_feature(self) -> np.ndarray:
        """The boundary feature each polygon edge belongs to, shape (N,)."""
        return self._owner  # type: ignore[attr-defined]

    @property
    def has_arcs(self) -> bool:
        """True when some boundary feature is a circular arc."""
        return any(f.kind == "arc" for f in self.boundary)

    @property
    def line_edges(self) -> np.ndarray:
        """Indices of the polygon edges that are exact (line features), shape (M,)."""
        kinds = np.array([f.kind == "line" for f in self.boundary], bool)
        return np.flatnonzero(kinds[self.edge_feature])

    def fine_vertices(self, sagitta: float) -> np.ndarray:
        """The outline with every arc resampled on its circle, chords sagging <= ``sagitta``.

        What a simulation should mesh so that its beams read the exact boundary: a
        fitted arc's own polygon vertices lie up to the fit tolerance off its circle,
        which is a large fraction of eps on a drawing flattened to chords. So inside an
        arc only points of the circle are used; a junction vertex between two features
        is kept (lines stay exact), joined to each arc by a radial step onto its circle
        (at the arc's end angle, outside the open arc that carries probes). Without
        arcs this is :attr:`vertices`.

        Examples
        --------
        >>> t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        >>> disc = Part(np.column_stack([np.cos(t), np.sin(t)]) * 10, curves=0.05)
        >>> fine = disc.fine_vertices(1e-4)
        >>> len(fine) > 200, bool(np.allclose(np.hypot(*fine.T), 10))
        (True, True)
        """
        if self.original is not None:
            if feature_deviations(self).any():  # the features are not the drawing
                return self._original_vertices(sagitta)
        if not self.has_arcs:
            return self.vertices
        out: list[np.ndarray] = []
        v, n, owner = self.vertices, self.n_edges, self.edge_feature
        for e in range(n):
            f = self.boundary[owner[e]]
            junction = owner[e - 1] != owner[e]
            if f.kind != "arc":
                out.append(v[e][None])
                continue
            c = np.asarray(f.center)
            a0 = math.atan2(*(v[e] - c)[::-1])
            a1 = math.atan2(*(v[(e + 1) % n] - c)[::-1])
            if junction:
                out.append(v[e][None])  # the corner shared with the previous feature
            # The circle from this vertex's angle (its radial projection) to the next's.
            turn = (a1 - a0) % (2 * math.pi)
            if not f.convex:  # a concave arc is traversed clockwise
                turn -= 2 * math.pi
            if not junction or abs(math.hypot(*(v[e] - c)) - f.radius) > 1e-12 * self.radius:
                out.append(f.point(a0)[None])
            step = 2.0 * math.acos(max(-1.0, 1.0 - sagitta / f.radius))
            k = math.ceil(abs(turn) / max(step, 1e-9))
            if k > 1:
                out.append(f.point(a0 + turn * np.arange(1, k) / k))
            if owner[(e + 1) % n] != owner[e]:
                # The arc's last point on its circle, then the junction vertex (next edge).
                b = f.point(a0 + turn)
                if np.hypot(*(b - v[(e + 1) % n])) > 1e-12 * self.radius:
                    out.append(b[None])
        return np.vstack(out)

    def _original_vertices(self, sagitta: float) -> np.ndarray:
        """The drawing's own outline: its curves as flattened, its circles resampled."""
        o = self.original
        out: list[np.ndarray] = []
        for k in range(len(o.points)):
            out.append(o.points[k][None])
            if o.kinds[k] != 1:
                continue
            (cx, cy, r), a, b = o.circles[k], o.points[k], o.points[(k + 1) % len(o.points)]
            a0 = math.atan2(a[1] - cy, a[0] - cx)
            turn = (math.atan2(b[1] - cy, b[0] - cx) - a0 + math.pi) % (2 * math.pi) - math.pi
            step = 2.0 * math.acos(max(-1.0, 1.0 - sagitta / r))
            m = math.ceil(abs(turn) / max(step, 1e-9))
            if m > 1:
                t = a0 + turn * np.arange(1, m) / m
                out.append(np.column_stack([np.cos(t), np.sin(t)]) * r + [cx, cy])
        return np.vstack(out)

    @property
    def boundary_slack(self) -> float:
        """Largest distance between the polygon and the exact boundary (0 without arcs)."""

        def compute() -> float:
            worst = 0.0
            for k, f in enumerate(self.boundary):
                if f.kind != "arc":
                    continue
                edges = np.flatnonzero(self.edge_feature == k)
                a, b = self.vertices[edges], self.vertices[(edges + 1) % self.n_edges]
                c = np.asarray(f.center)
                dev = np.abs(np.hypot(*(a - c).T) - f.radius).max()
                half = np.hypot(*(b - a).T) / 2.0
                sag = f.radius - np.sqrt(np.maximum(f.radius**2 - half**2, 0.0))
                worst = max(worst, float(dev + sag.max()))
            return worst

        return self._cached("slack", compute)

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
        return self._cached("area", lambda: signed_area(self.vertices))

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
        """Outward unit normal of each edge (the tangent turned clockwise, as CCW).

        Examples
        --------
        >>> Part([[0, 0], [2, 0], [0, 2]]).normals.round(6).tolist()
        [[0.0, -1.0], [0.707107, 0.707107], [-1.0, 0.0]]
        """
        # Adding 0.0 turns the -0.0 of an axis-aligned edge into 0.0 (prints the same).
        return self._cached(
            "normals", lambda: np.stack([self.tangents[:, 1], -self.tangents[:, 0]], 1) + 0.0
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
        """The ``part`` object of the ``probe-plan/1`` JSON schema.

        A part whose features deviate from its drawing also stores the drawing's own
        geometry (``original``: what a simulation meshes and what the probes' bounds
        were measured on); other parts' objects are as before.
        """
        out = {
            "name": self.name,
            "units": self.units,
            "vertices": self.vertices.tolist(),
            "boundary": [f.to_dict() for f in self.boundary],
            "centroid": self.centroid.tolist(),
            "radius": self.radius,
        }
        o = self.original
        if o is not None and feature_deviations(self).any():
            out["original"] = {
                "points": o.points.tolist(),
                "kinds": o.kinds.tolist(),
                # NaN is not JSON: a straight or curve segment's circle is null.
                "circles": [
                    None if k != 1 else c.tolist() for k, c in zip(o.kinds, o.circles, strict=True)
                ],
                "tolerance": o.tolerance,
            }
        return out

    def converted(self, units: str) -> Part:
        """The same part with its coordinates expressed in ``units``.

        Raises
        ------
        PartError
            This part's unit or ``units`` is not a known length unit.

        Examples
        --------
        >>> p = Part([[0, 0], [25.4, 0], [0, 50.8]], units="mm").converted("in")
        >>> p.units, p.vertices.tolist()
        ('in', [[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
        """
        if canonical_unit(self.units) is None:
            raise PartError(
                f"{self.name}: its units {self.units!r:.40} are not a known length unit, "
                "so it cannot be converted"
            )
        target = canonical_unit(units)
        if target is None:
            raise PartError(f"unknown length unit {units!r:.40}")
        if target == canonical_unit(self.units):
            return self
        factor = convert(1.0, self.units, target)
        note = f"converted from {self.units} to {target} (x {factor:.10g})"
        feats = [_scaled(f, factor) for f in self.boundary]
        o = self.original
        original = None
        if o is not None:
            circles = o.circles * factor  # centres and radii scale alike (NaN stays NaN)
            original = Original(o.points * factor, o.kinds, circles, o.tolerance * factor)
        # The deviation note is worded again, in the new unit.
        notes = [n for n in self.notes if _DEVIATION_NOTE not in n]
        return Part(
            self.vertices * factor,
            self.name,
            target,
            [*notes, note],
            boundary=feats,
            original=original,
            holes=[h * factor for h in self.holes],
        )

    def __repr__(self) -> str:
        return f"Part({self.name!r}, {self.n_edges} edges, R={self.radius:.4g} {self.units})"

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def from_file(
        cls,
        path: str | Path,
        chord_tolerance: float | None = None,
        units: str | None = None,
        layout: str | None = None,
        loop: int | None = None,
    ) -> Part:
        """Load a part by file suffix (the readers of :mod:`planner.io.registry`).

        Parameters
        ----------
        path : str or Path
            ``.json`` (``{"name", "units", "vertices"}`` or GeoJSON), ``.geojson``,
            ``.wkt``, ``.dxf`` or ``.svg``.
        chord_tolerance : float, optional
            For DXF and SVG: the largest distance between an arc and its polygonization,
            in the drawing's units (default :data:`DXF_CHORD_TOLERANCE` mm converted).
        units : str, optional
            The unit the part should be in: a file that declares its units is
            converted into it; one that does not is read as being in it. Without it,
            undeclared JSON, GeoJSON and WKT are millimetres, and the notes say so.
        layout : str, optional
            For DXF: the layout to read (default model space, else the paper-space
            layout holding geometry).
        loop : int, optional
            For DXF and SVG: which outline to take, numbered by area from 1 (the
            largest, the default).

        Raises
        ------
        PartError
            One line naming the file and the problem: missing or unreadable file,
            unknown suffix, malformed content, or no usable outline in it.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> f = pathlib.Path(tempfile.mkdtemp()) / "wedge.json"
        >>> _ = f.write_text('{"units": "in", "vertices": [[0, 0], [1, 0], [0, 1]]}')
        >>> p = Part.from_file(f, units="mm")  # declared inches, converted
        >>> p.name, p.units, round(p.area, 2)
        ('wedge', 'mm', 322.58)
        >>> Part.from_file(f.with_suffix(".stl"))  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        planner.errors.PartError: .../wedge.stl: not a part file (unknown part file type ...)
        """
        drawing = registry.read(
            path, "part", units=units, chord_tolerance=chord_tolerance, layout=layout, loop=loop
        )
        try:
            part = cls.from_drawing(drawing)
            return part if units is None else part.converted(units)
        except PartError as exc:  # the outline itself (a crossing, no area): name the file
            raise PartError(f"{show_path(Path(path))}: {exc}") from None

    @classmethod
    def from_drawing(cls, drawing: Drawing) -> Part:
        """The part of an outline a reader returned (:class:`planner.io.records.Drawing`).

        Examples
        --------
        >>> d = Drawing(np.array([[0.0, 0], [3, 0], [0, 4]]), "tri", "mm", ("read by hand",))
        >>> p = Part.from_drawing(d)
        >>> p.name, p.area, p.notes
        ('tri', 6.0, ['read by hand'])
        """
        return cls(
            drawing.vertices,
            name=drawing.name,
            units=drawing.units,
            notes=drawing.notes,
            curves=drawing.curves,
            holes=drawing.holes,
            original=drawing.original,
        )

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
        vertices, label = shapes.outline(name)
        return cls(vertices, name=label)

    @classmethod
    def resolve(
        cls, spec: str, units: str | None = None, layout: str | None = None, loop: int | None = None
    ) -> Part:
        """A part from a command-line spec: an existing file path, else a built-in name.

        Parameters
        ----------
        spec : str
            A path (anything with a part-file suffix, a ``/``, or that exists), or a
            built-in name such as ``triangle``, ``gear:N`` or ``random:N:SEED``.
        units : str, optional
            Convert the part into this unit (built-ins are in millimetres); for a file
            without declared units, the unit its numbers are in.
        layout, loop : optional
            A drawing's layout and outline (:meth:`from_file`); refused for a built-in.

        Raises
        ------
        PartError
            An unreadable or invalid file, or a malformed or unknown built-in name.

        Examples
        --------
        >>> Part.resolve("gear:x")
        Traceback (most recent call last):
        ...
        planner.errors.PartError: built-in 'gear:x': N must be a decimal integer, got 'x'
        """
        if not isinstance(spec, str):
            raise PartError(f"a part spec must be a string, got {type(spec).__name__}")
        path = Path(spec)
        try:
            exists = path.exists()
        except (OSError, ValueError):  # a NUL byte, or a name too long for the OS
            exists = False
        if path.suffix and (exists or "/" in spec or path.suffix.lower() in registry.PART_SUFFIXES):
            return cls.from_file(path, units=units, layout=layout, loop=loop)
        if layout is not None or loop is not None:
            which = "layout" if layout is not None else "loop"
            raise PartError(f"{which} applies to drawings (.dxf, .svg), not to built-in {spec!r}")
        part = cls.builtin(spec)
        return part if units is None else part.converted(units)


_DEVIATION_NOTE = "probes on them are certified with it added to eps"


def original_from_dict(data: object) -> Original:
    """The drawing's geometry of a plan file's ``part.original`` (see :meth:`Part.to_dict`).

    Raises
    ------
    PartError
        Not the object :meth:`Part.to_dict` writes.

    Examples
    --------
    >>> o = original_from_dict({"points": [[0, 0], [1, 0], [0, 1]], "kinds": [0, 0, 0],
    ...                         "circles": [None, None, None], "tolerance": 1e-5})
    >>> o.points.shape, o.tolerance
    ((3, 2), 1e-05)
    """
    bad = PartError("part.original must hold points, kinds, circles and a tolerance")
    if not isinstance(data, dict):
        raise bad
    try:
        points = np.asarray(data["points"], float).reshape(-1, 2)
        kinds = np.asarray(data["kinds"], int).ravel()
        circles = np.array(
            [[np.nan] * 3 if c is None else [float(x) for x in c] for c in data["circles"]]
        ).reshape(-1, 3)
        tolerance = float(data["tolerance"])
    except (KeyError, TypeError, ValueError):
        raise bad from None
    n = len(points)
    ok = n >= 3 and len(kinds) == n and len(circles) == n and np.isfinite(points).all()
    ok = ok and bool(np.isin(kinds, (0, 1, 2)).all()) and math.isfinite(tolerance)
    ok = ok and tolerance >= 0 and bool(np.isfinite(circles[kinds == 1]).all())
    if not ok:
        raise bad
    return Original(points, kinds, circles, tolerance)


def _scaled(f: Feature, factor: float) -> Feature:
    if f.kind == "line":
        return Line(
            (f.start[0] * factor, f.start[1] * factor), (f.end[0] * factor, f.end[1] * factor)
        )
    c = (f.center[0] * factor, f.center[1] * factor)
    return Arc(c, f.radius * factor, f.start_angle, f.end_angle, f.convex)


def _nearest_feature(v: np.ndarray, feats: list[Feature]) -> np.ndarray:
    """The feature nearest each edge's midpoint (a plan file's boundary onto its polygon)."""
    if not feats:
        raise PartError("the boundary has no features")
    mid = (v + np.roll(v, -1, axis=0)) / 2.0
    dist = np.empty((len(mid), len(feats)))
    for k, f in enumerate(feats):
        if f.kind == "line":
            a, b = np.asarray(f.start), np.asarray(f.end)
            ab = b - a
            t = np.clip((mid - a) @ ab / max(float(ab @ ab), 1e-300), 0.0, 1.0)
            dist[:, k] = np.hypot(*(mid - a - t[:, None] * ab).T)
        else:
            rel = mid - np.asarray(f.center)
            on = f.contains_angle(np.arctan2(rel[:, 1], rel[:, 0]))
            radial = np.abs(np.hypot(*rel.T) - f.radius)
            ends = np.minimum(
                np.hypot(*(mid - f.point(f.start_angle)).T),
                np.hypot(*(mid - f.point(f.end_angle)).T),
            )
            dist[:, k] = np.where(on, radial, ends)
    return np.argmin(dist, axis=1)


def builtin_names() -> list[str]:
    """Names accepted by :meth:`Part.builtin` (``gear:N`` and ``random:N:SEED`` as patterns).

    Examples
    --------
    >>> builtin_names()[:2]
    ['triangle', 'rectangle']
    """
    return shapes.names()
