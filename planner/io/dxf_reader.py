"""Read an outline from a DXF drawing as CAD programs export it.

The reading is tolerant, in this order: ezdxf in recover mode (which repairs most
structural damage); when even that refuses the file, trimesh's reader
(``trimesh.load_path``), which accepts drawings ezdxf rejects, such as an LWPOLYLINE
without its subclass marker. Block references (INSERT) are expanded with their
transforms, nested blocks, scaling, rotation and mirroring included (ezdxf's
``virtual_entities``). LINE, ARC, CIRCLE, ELLIPSE, SPLINE, LWPOLYLINE and POLYLINE
(with bulges) are flattened within a chord tolerance.

Pieces are joined into loops where their ends meet within a tolerance relative to the
drawing's size (:data:`JOIN_TOLERANCE` of its bounding-box diagonal, stated in a note),
by a graph of end clusters (scipy's KD-tree, networkx's Eulerian circuits) rather than
by hand-written chaining. An entity drawn twice (the same geometry either direction,
within the join tolerance: common in CAD exports) is dropped first, with a note, since
its copy would make every end it touches a branch. The largest loop is the part; loops
inside it are holes (reported: a probe from outside never meets them); other loops are
reported too. A drawing that does not close is refused naming what is wrong: the gap
between the nearest unjoined ends, or where three or more ends meet.

Units come from ``$INSUNITS`` (every code mapped, :data:`planner.core.units.INSUNITS`),
then ``$MEASUREMENT``; a drawing that declares neither needs ``units``.

This module returns a :class:`~planner.io.records.Drawing` (it sits below the part
classes, in :mod:`planner.io.registry`); :func:`planner.io.dxf.load_dxf` and
:meth:`planner.planar.part.Part.from_file` turn it into a part.

Examples
--------
>>> import tempfile, pathlib, ezdxf
>>> doc = ezdxf.new(units=4)
>>> _ = doc.modelspace().add_lwpolyline([(0, 0), (30, 0), (30, 20), (0, 20)], close=True)
>>> path = pathlib.Path(tempfile.mkdtemp()) / "plate.dxf"
>>> doc.saveas(path)
>>> drawing = read_dxf(path)
>>> len(drawing.vertices), drawing.units, drawing.curves
(4, 'mm', 0.01)
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from planner.core.units import canonical_unit, convert, dxf_units
from planner.defaults import DXF_CHORD_TOLERANCE
from planner.errors import MissingUnitsError, PartError
from planner.io.records import Drawing, Original
from planner.messages import one_line
from planner.planar.outline import MAX_COORDINATE, as_vertex_array, signed_area

__all__ = [
    "read_dxf",
    "join_loops",
    "drawing_from_pieces",
    "JOIN_TOLERANCE",
    "DXF_KINDS",
    "ORIGINAL_FLATTENING",
    "OriginalPiece",
]

#: Ends closer than this fraction of the drawing's bounding-box diagonal are joined.
JOIN_TOLERANCE = 1e-5
#: The entity types that can carry an outline.
DXF_KINDS = ("LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "ELLIPSE", "SPLINE")
#: Largest extent / chord tolerance of one entity: a full circle then flattens to about
#: pi sqrt(1e10 / 2) ~ 2e5 chords, not to a hang.
_MAX_DXF_SPAN = 1e10
#: The drawing's own curves (SPLINE, ELLIPSE) are flattened this many times finer than
#: the chord tolerance for :class:`~planner.io.records.Original`: 1e-5 mm at the
#: defaults, 4e-4 of the default eps (the fitted arcs are measured against it).
ORIGINAL_FLATTENING = 1e-3
#: Deepest block nesting followed (a block that inserts itself would never end).
_MAX_DEPTH = 16


def read_dxf(
    path: Path,
    units: str | None = None,
    chord_tolerance: float | None = None,
    layout: str | None = None,
    loop: int | None = None,
    original: bool = True,
) -> Drawing:
    """The outline of a DXF drawing (model space, block references expanded).

    A drawing whose model space is empty (SolidWorks prints its views in paper space)
    is read from the paper-space layout that holds geometry, with a note naming it;
    ``layout`` names one (``"Model"`` for model space).

    Parameters
    ----------
    path : Path
        The drawing.
    units : str, optional
        The unit of a drawing that declares none; a declared unit is kept (the caller
        converts).
    chord_tolerance : float, optional
        Largest distance between an arc (or bulge, circle, spline) and its chords, in
        the drawing's units; default :data:`~planner.defaults.DXF_CHORD_TOLERANCE` mm.
    layout : str, optional
        The layout to read, by name (case-insensitive): default model space, else the
        first layout in tab order that holds geometry.
    loop : int, optional
        Which outline to take, 1 for the largest (the default; see
        :func:`drawing_from_pieces`).
    original : bool
        Also keep the drawing's own geometry (:attr:`Drawing.original`, its curves
        flattened :data:`ORIGINAL_FLATTENING` times finer); False for a reading that is
        itself the fine one.

    Raises
    ------
    PartError
        Without the file name (the registry adds it): unreadable by both readers, no
        geometry, no units, a bad chord tolerance, out-of-range coordinates, no closed
        loop, an unknown layout or loop.

    Examples
    --------
    A 30 x 20 mm plate with a bore (the hole is noted and ignored):

    >>> import tempfile, ezdxf
    >>> d = Path(tempfile.mkdtemp())
    >>> doc = ezdxf.new(units=4)  # $INSUNITS 4: millimetres
    >>> _ = doc.modelspace().add_lwpolyline([(0, 0), (30, 0), (30, 20), (0, 20)], close=True)
    >>> _ = doc.modelspace().add_circle((15, 10), 3)
    >>> doc.saveas(d / "plate.dxf")
    >>> drawing = read_dxf(d / "plate.dxf")
    >>> drawing.name, drawing.units, drawing.notes[-1]
    ('plate', 'mm', '1 hole(s) ignored: a probe from outside never meets a hole')
    """
    doc = _read_ezdxf(path)
    where: list[str] = []
    if doc is not None:
        # Geometry first: an empty drawing is "no geometry", not a question of units.
        space, where = _layout(doc, layout)
        declared = dxf_units(doc.header.get("$INSUNITS", 0), doc.header.get("$MEASUREMENT"))
        file_units = _units(declared, units)
        tol = _tolerance(chord_tolerance, file_units)
        pieces, originals = _ezdxf_pieces(space, tol, original)
        reader = "ezdxf (recover mode)"
    else:
        path2d, reason = _read_trimesh(path)
        if path2d is None:
            raise PartError(f"not a readable DXF file ({reason})")
        if layout is not None:
            raise PartError("layout: only a drawing ezdxf reads has its layouts told apart")
        file_units = _units(canonical_unit(path2d.units or ""), units)
        tol = _tolerance(chord_tolerance, file_units)
        pieces, originals = _trimesh_pieces(path2d, tol)
        originals = originals if original else None
        reader = "trimesh (ezdxf refused the file)"
    if not pieces:
        raise PartError("no geometry: no LINE, ARC, CIRCLE or polyline entities to read")
    drawing = drawing_from_pieces(pieces, path.stem, file_units, tol, reader, originals, loop=loop)
    return replace(drawing, notes=(*drawing.notes, *where)) if where else drawing


#: The entity types worth a layout's reading (the outline's, and blocks holding them).
_GEOMETRY = (*DXF_KINDS, "INSERT")


def _has_geometry(space) -> bool:
    return any(e.dxftype() in _GEOMETRY for e in space)


def _layout(doc, name: str | None):
    """The layout to read (model space unless it is empty) and the notes saying which.

    Raises PartError for an unknown ``name`` (listing the layouts) and for a drawing
    whose every layout is empty ("no geometry").
    """
    model = doc.modelspace()
    papers = [doc.paperspace(n) for n in doc.layouts.names_in_taborder() if n != model.name]
    names = [model.name, *(p.name for p in papers)]
    if name is not None:
        by_name = {n.lower(): space for n, space in zip(names, [model, *papers], strict=True)}
        space = by_name.get(str(name).lower())
        if space is None:
            listed = ", ".join(repr(n) for n in names)
            raise PartError(f"no layout {str(name)!r:.60} in the drawing (layouts: {listed})")
        return space, [f"read from layout {space.name!r} (layout=NAME)"]
    if _has_geometry(model):
        return model, []
    full = [p for p in papers if _has_geometry(p)]
    if not full:
        raise PartError(
            "no geometry: model space and every layout are empty (no LINE, ARC, CIRCLE "
            "or polyline entities)"
        )
    notes = [f"model space is empty: read from paper-space layout {full[0].name!r}"]
    if len(full) > 1:
        others = ", ".join(repr(p.name) for p in full[1:])
        which = "layout {} holds" if len(full) == 2 else "layouts {} hold"
        notes.append(f"{which.format(others)} geometry too: layout=NAME reads another")
    return full[0], notes


def _units(declared: str | None, requested: str | None) -> str:
    """The unit of the drawing's numbers: declared, else the requested one."""
    if requested is not None and canonical_unit(requested) is None:
        raise PartError(f"unknown length unit {requested!r:.40}")
    if declared is not None:
        return declared
    if requested is None:
        raise MissingUnitsError("the drawing declares no units ($INSUNITS 0 and no $MEASUREMENT)")
    return canonical_unit(requested)  # type: ignore[return-value]


def _tolerance(value: object, file_units: str) -> float:
    if value is None:
        return convert(DXF_CHORD_TOLERANCE, "mm", file_units)
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        raise PartError(f"chord tolerance must be a number, got {type(value).__name__}")
    tol = float(value)
    if not (math.isfinite(tol) and 0 < tol <= MAX_COORDINATE):
        raise PartError(f"chord tolerance must be a positive finite number, got {tol:g}")
    return tol


def _read_ezdxf(path: Path):
    """The document in ezdxf's recover mode, or None when it refuses the file."""
    import ezdxf
    from ezdxf import recover

    try:
        doc, _auditor = recover.readfile(str(path))
    except OSError as exc:
        raise PartError(f"cannot read ({one_line(exc, 120)})") from None
    except (ezdxf.DXFError, UnicodeDecodeError, ValueError, TypeError, IndexError, KeyError):
        return None
    return doc


def _read_trimesh(path: Path):
    """trimesh's Path2D of the drawing, or (None, the reason it failed)."""
    import trimesh

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load_path(str(path))
    except Exception as exc:  # noqa: BLE001 - any failure of the fallback reader is "unreadable"
        return None, one_line(exc, 120) or type(exc).__name__
    if not hasattr(loaded, "entities") or not len(loaded.entities):
        return None, "no entities"
    return loaded, ""


def _entities(container, depth: int = 0):
    """Outline primitives of a layout or block in world coordinates.

    INSERTs are expanded with their transforms and polylines into their LINE and ARC
    pieces (bulges become true arcs), so every curve is sampled on itself below.
    """
    for entity in container:
        kind = entity.dxftype()
        if kind in ("INSERT", "LWPOLYLINE", "POLYLINE"):
            if depth >= _MAX_DEPTH:
                raise PartError(f"blocks nested more than {_MAX_DEPTH} deep (a self-insert?)")
            try:
                virtual = list(entity.virtual_entities())
            except Exception:  # noqa: BLE001 - a broken reference or polyline draws nothing
                continue
            pieces = _entities(virtual, depth + 1)
            if kind == "INSERT":
                yield from pieces
            else:  # a polyline stays one piece: its vertices in order
                yield from _polyline(entity, list(pieces))
        elif kind in DXF_KINDS:
            yield entity


def _polyline(entity, pieces: list):
    """The pieces of a polyline, marked as one chain (a tuple) so they stay in order."""
    yield ("chain", entity, pieces)


def _points(entity, tol: float) -> np.ndarray:
    """Points along one primitive, on the curve itself (sagitta at most ``tol``)."""
    kind = entity.dxftype()
    if kind == "LINE":
        pts = [entity.dxf.start, entity.dxf.end]
    elif kind in ("ARC", "CIRCLE"):
        pts = list(entity.flattening(tol))
    else:  # ELLIPSE, SPLINE
        pts = list(entity.flattening(tol))
    return np.array([(p[0], p[1]) for p in pts], dtype=float)


@dataclass(frozen=True)
class OriginalPiece:
    """One piece's own geometry: its points (the sampled piece's, or finer) and what
    each segment between them is (the ``kinds`` and ``circles`` of
    :class:`~planner.io.records.Original`).

    Examples
    --------
    >>> p = OriginalPiece.straight(np.array([[0.0, 0], [1, 0], [1, 1]]))
    >>> p.kinds.tolist(), p.reversed().points[0].tolist()
    ([0, 0], [1.0, 1.0])
    """

    points: np.ndarray
    kinds: np.ndarray
    circles: np.ndarray

    @classmethod
    def straight(cls, pts: np.ndarray) -> OriginalPiece:
        """A polyline of the drawing itself: every segment exact."""
        return cls(pts, np.zeros(len(pts) - 1, int), np.full((len(pts) - 1, 3), np.nan))

    def reversed(self) -> OriginalPiece:
        return OriginalPiece(self.points[::-1], self.kinds[::-1], self.circles[::-1])


def _circle_of(pts: np.ndarray) -> np.ndarray:
    """Centre and radius of the circle through sampled points of a circle or arc."""
    n = len(pts)
    closed = n > 3 and np.allclose(pts[0], pts[-1], rtol=0, atol=1e-12 * np.ptp(pts).max())
    p, q, r = (pts[0], pts[n // 3], pts[(2 * n) // 3]) if closed else (pts[0], pts[n // 2], pts[-1])
    b, c = q - p, r - p
    d = 2.0 * (b[0] * c[1] - b[1] * c[0])
    if abs(d) <= 1e-300:
        return np.full(3, np.nan)
    bb, cc = b @ b, c @ c
    u = np.array([(c[1] * bb - b[1] * cc) / d, (b[0] * cc - c[0] * bb) / d])
    return np.array([*(p + u), math.hypot(*u)])


def _original(entity, pts: np.ndarray, tol: float) -> OriginalPiece:
    """The drawing's own geometry of a sampled primitive (curves flattened finer)."""
    kind = entity.dxftype()
    if kind == "LINE":
        return OriginalPiece.straight(pts)
    if kind in ("ARC", "CIRCLE"):  # the samples lie on the circle: keep it exactly
        circle = _circle_of(pts)
        k = len(pts) - 1
        return OriginalPiece(pts, np.ones(k, int), np.tile(circle, (k, 1)))
    fine = _points(entity, tol * ORIGINAL_FLATTENING)
    fine[0], fine[-1] = pts[0], pts[-1]  # the same ends, so the loops join alike
    k = len(fine) - 1
    return OriginalPiece(fine, np.full(k, 2, int), np.full((k, 3), np.nan))


def _ezdxf_pieces(space, tol: float, keep: bool = True):
    import ezdxf

    pieces, originals = [], []
    for item in _entities(space):
        parts = item[2] if isinstance(item, tuple) else [item]
        chain, chain_original = [], []
        for entity in parts:
            if isinstance(entity, tuple):
                continue
            where = f"{entity.dxftype()} {entity.dxf.get('handle', '?')}"
            try:
                control = _control(entity)
            except (TypeError, ValueError, AttributeError, IndexError, ezdxf.DXFError):
                continue
            _check(control, where, tol)  # a PartError here is the user's to see
            try:
                pts = _points(entity, tol)
            except (TypeError, ValueError, ArithmeticError, AttributeError, ezdxf.DXFError):
                continue  # a degenerate entity (zero radius, bad spline) draws nothing
            if len(pts) >= 2 and np.isfinite(pts).all():
                try:
                    original = _original(entity, pts, tol) if keep else OriginalPiece.straight(pts)
                except (TypeError, ValueError, ArithmeticError, AttributeError, ezdxf.DXFError):
                    original = OriginalPiece.straight(pts)  # pragma: no cover - flattened once
                if not np.isfinite(original.points).all():
                    original = OriginalPiece.straight(pts)  # pragma: no cover
                chain.append(pts)
                chain_original.append(original)
        if isinstance(item, tuple):
            if chain:  # consecutive pieces of one polyline share their ends
                pieces.append(np.vstack([chain[0]] + [c[1:] for c in chain[1:]]))
                originals.append(_joined(chain_original))
        else:
            pieces += chain
            originals += chain_original
    return pieces, (originals if keep else None)


def _joined(chain: list[OriginalPiece]) -> OriginalPiece:
    """Consecutive pieces of one polyline as one (they share their ends)."""
    return OriginalPiece(
        np.vstack([chain[0].points] + [c.points[1:] for c in chain[1:]]),
        np.concatenate([c.kinds for c in chain]),
        np.vstack([c.circles for c in chain]),
    )


def _control(entity) -> np.ndarray:
    """Defining points of a primitive (checked for range before any flattening)."""
    kind = entity.dxftype()
    d = entity.dxf
    if kind == "LINE":
        pts = [d.start, d.end]
    elif kind in ("ARC", "CIRCLE"):
        c, r = d.center, d.radius
        pts = [(c[0] - r, c[1] - r), (c[0] + r, c[1] + r)]
    elif kind == "ELLIPSE":
        c, m = d.center, d.major_axis
        pts = [(c[0] - m[0], c[1] - m[1]), (c[0] + m[0], c[1] + m[1])]
    else:
        pts = list(entity.control_points) or list(entity.fit_points)
    return np.array([(p[0], p[1]) for p in pts], dtype=float)


def _trimesh_pieces(path2d, tol: float):
    """The pieces trimesh read, and their own geometry where trimesh keeps it (lines and
    arcs; None when the drawing has curves trimesh samples itself, such as splines)."""
    vertices = np.asarray(path2d.vertices, dtype=float)[:, :2]
    _check(vertices, "the drawing", tol)
    pieces, originals = [], []
    for entity in path2d.entities:
        kind = type(entity).__name__
        try:
            if kind == "Arc":
                info = entity.center(path2d.vertices)
                pts = _arc_points(info, entity.closed, tol)
                circle = np.array([*np.asarray(info.center, float)[:2], float(info.radius)])
            else:
                pts = np.asarray(entity.discrete(path2d.vertices, scale=path2d.scale), float)
        except (ValueError, ArithmeticError, IndexError):
            continue
        pts = pts[:, :2]
        if len(pts) >= 2 and np.isfinite(pts).all():
            pieces.append(pts)
            if originals is None:
                continue
            if kind == "Arc":
                k = len(pts) - 1
                originals.append(OriginalPiece(pts, np.ones(k, int), np.tile(circle, (k, 1))))
            elif kind == "Line":
                originals.append(OriginalPiece.straight(pts))
            else:  # a curve trimesh sampled at its own resolution: no finer geometry
                originals = None
    return pieces, originals


def _arc_points(info, closed: bool, tol: float) -> np.ndarray:
    """Points on a trimesh arc, sagitta at most ``tol``."""
    r = float(info.radius)
    a0, a1 = (float(a) for a in info.angles)
    span = 2 * math.pi if closed else float(info.span)
    if not closed and (a1 - a0) % (2 * math.pi) > span + 1e-9:
        a0, a1 = a1, a0  # trimesh gives the pair in the arc's sense
    step = 2 * math.acos(max(-1.0, 1 - tol / r)) if r > tol else math.pi / 2
    n = max(2, math.ceil(span / max(step, 1e-6)) + 1)
    t = a0 + np.linspace(0, span, n)
    return np.column_stack([np.cos(t), np.sin(t)]) * r + np.asarray(info.center, float)[:2]


def _check(control: np.ndarray, where: str, tol: float) -> None:
    try:
        as_vertex_array(control)  # finite and in range before flattening does arithmetic
    except PartError as exc:
        raise PartError(f"{where}: {exc}") from None
    if float(np.ptp(control, axis=0).max()) > _MAX_DXF_SPAN * tol:
        raise PartError(
            f"{where} spans more than {_MAX_DXF_SPAN:g} chord tolerances ({tol:g}): "
            "raise the tolerance"
        )


def _end_clusters(pieces: list[np.ndarray], tolerance: float) -> np.ndarray:
    """The cluster of each end (piece ``i`` has ends ``2 i`` and ``2 i + 1``).

    Pairs within ``tolerance`` by a KD-tree; clusters are their connected components.
    """
    ends = np.vstack([[p[0], p[-1]] for p in pieces])
    # Coincident ends first become one point: an entity copied n times would otherwise
    # give n^2 pairs (20,000 copies of a LINE: 8e8 pairs, out of memory).
    points, inverse = np.unique(ends, axis=0, return_inverse=True)
    pairs = cKDTree(points).query_pairs(tolerance, output_type="ndarray")
    links = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points))
    )
    _, label = connected_components(links, directed=False)
    label = label[inverse.ravel()]
    # Numbered in order of each cluster's first end, as before: the numbers pick where
    # a loop starts, so the vertex order of a part (its edge numbers in a plan) is kept.
    _, first = np.unique(label, return_index=True)
    return np.argsort(np.argsort(first))[label]


def join_loops(pieces: list[np.ndarray], tolerance: float) -> tuple[list[np.ndarray], int]:
    """Join polyline pieces whose ends meet within ``tolerance`` into closed loops.

    Ends are clustered (pairs within ``tolerance`` by a KD-tree, clusters as connected
    components); pieces are edges of a multigraph on the clusters, and each component
    whose every node has degree 2 is one loop, ordered by its Eulerian circuit.

    Parameters
    ----------
    pieces : list of (k, 2) arrays
        Polylines in any order and direction.
    tolerance : float
        Ends closer than this are the same point.

    Returns
    -------
    loops : list of (m, 2) arrays
        Each loop's vertices without the closing repeat.
    dangling : int
        How many pieces belong to no loop (open chains, branches).

    Examples
    --------
    >>> sq = [np.array([[0.0, 0], [1, 0]]), np.array([[0.0, 1], [1, 1]]),
    ...       np.array([[1.0, 1], [1, 0]]), np.array([[0.0, 0], [0, 1]])]
    >>> loops, dangling = join_loops(sq, 1e-9)
    >>> len(loops), len(loops[0]), dangling
    (1, 4, 0)
    """
    loops, dangling, _ = _join(pieces, tolerance)
    return loops, dangling


def _join(pieces: list[np.ndarray], tolerance: float):
    """:func:`join_loops`, and each loop's circuit: its pieces in order, as (index, forward)."""
    import networkx as nx  # a third of a second at import: only drawings need it

    cluster = _end_clusters(pieces, tolerance)
    graph = nx.MultiGraph()
    for i in range(len(pieces)):
        graph.add_edge(int(cluster[2 * i]), int(cluster[2 * i + 1]), key=i)
    loops, dangling, circuits = [], 0, []
    for nodes in nx.connected_components(graph):
        sub = graph.subgraph(nodes)
        if any(d != 2 for _, d in sub.degree()):
            dangling += sub.number_of_edges()
            continue
        chain, circuit = [], []
        for u, _v, i in nx.eulerian_circuit(sub, keys=True):
            p = pieces[i]
            forward = cluster[2 * i] == u
            seg = p if forward else p[::-1]
            chain.append(seg[:-1])  # the next piece starts where this one ends
            circuit.append((i, bool(forward)))
        loop = np.vstack(chain)
        if len(loop) >= 3:
            loops.append(loop)
            circuits.append(circuit)
        else:
            dangling += sub.number_of_edges()
    return loops, dangling, circuits


def _drop_duplicates(pieces: list[np.ndarray], tolerance: float) -> tuple[list, int]:
    """The pieces without those drawn again, and how many were dropped (see :func:`_kept`)."""
    kept = _kept(pieces, tolerance)
    return [pieces[k] for k in kept], len(pieces) - len(kept)


def _kept(pieces: list[np.ndarray], tolerance: float) -> list[int]:
    """The pieces without those drawn again (either direction, within ``tolerance``).

    CAD exports often hold an entity twice (AutoCAD has OVERKILL for it); the copy adds
    no geometry but gives its ends a third and fourth neighbour, so the loop joining
    would see a branch and refuse the outline. Two pieces are the same when their ends
    are in the same clusters (or both are closed) and each lies within ``tolerance`` of
    the other everywhere, not only at the vertices (a bowtie has a square's vertices).
    The first of each group of copies is kept; returns the indices of the pieces kept.
    """
    if len(pieces) < 2:
        return list(range(len(pieces)))
    # Copies have bounding boxes within the tolerance of each other: a cheap first cut.
    # Equal boxes are grouped before the KD-tree counts neighbours, so n copies of one
    # entity cost n tests, not n^2 (20,000 copied squares took 85 s that way).
    boxes = np.array([np.concatenate([p.min(axis=0), p.max(axis=0)]) for p in pieces])
    unique, inverse, counts = np.unique(boxes, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    tree = cKDTree(unique)
    near = tree.query_ball_point(unique, tolerance, p=np.inf, return_length=True)
    crowded = np.flatnonzero((counts[inverse] > 1) | (near[inverse] > 1))
    if not crowded.size:
        return list(range(len(pieces)))
    order = np.argsort(inverse, kind="stable")
    members = np.split(order, np.cumsum(counts)[:-1])  # the pieces of each unique box
    ends = _end_clusters(pieces, tolerance).reshape(-1, 2)
    dropped: set[int] = set()
    for i in crowded.tolist():
        if i in dropped:
            continue  # its copies were compared with the piece it copies: n copies, n tests
        boxes_near = tree.query_ball_point(unique[inverse[i]], tolerance, p=np.inf)
        partners = np.concatenate([members[k] for k in boxes_near]).tolist()
        closed = ends[i, 0] == ends[i, 1]
        line = None
        for j in partners:
            if j <= i or j in dropped:
                continue
            # Open pieces: the same two end clusters, either way round. Closed pieces may
            # start anywhere on their loop, so their ends say nothing.
            if closed != (ends[j, 0] == ends[j, 1]):
                continue
            if not closed and sorted(ends[i]) != sorted(ends[j]):
                continue
            a, b = pieces[i], pieces[j]
            if a.shape == b.shape and (np.array_equal(a, b) or np.array_equal(a, b[::-1])):
                dropped.add(j)  # the usual copy, point for point: no geometry needed
                continue
            line = shapely.LineString(a) if line is None else line
            other = shapely.LineString(b)
            # Vertex-to-line distances first (never above the true ones: a sound
            # rejection), then the buffers, exact along the edges too.
            if shapely.hausdorff_distance(line, other) > tolerance:
                continue
            if line.buffer(tolerance).covers(other) and other.buffer(tolerance).covers(line):
                dropped.add(j)
    return [k for k in range(len(pieces)) if k not in dropped]


def _why_no_loop(pieces: list[np.ndarray], tolerance: float, units: str) -> str:
    """What keeps the pieces from closing, for the message: gaps, then branches."""
    cluster = _end_clusters(pieces, tolerance)
    ends = np.vstack([[p[0], p[-1]] for p in pieces])
    degree = np.bincount(cluster)  # a closed piece puts both its ends in one cluster
    why = []
    lone = np.flatnonzero(degree[cluster] == 1)
    if lone.size:
        # The gap to close is between two ends that meet nothing; with one such end (the
        # rest branch), the nearest end of another cluster (its own holds only itself).
        among = ends[lone] if lone.size > 1 else ends
        dist, idx = cKDTree(among).query(ends[lone], k=2)
        k = int(np.argmin(dist[:, 1]))
        gap, other = float(dist[k, 1]), among[idx[k, 1]]
        why.append(
            f"{_count(lone.size, 'end')} meet{'s' if lone.size == 1 else ''} no other end, "
            f"the nearest unjoined ends {gap:.3g} {units} apart: {_point(ends[lone[k]])} "
            f"and {_point(other)}"
        )
    branch = np.flatnonzero(degree > 2)
    if branch.size:
        c = int(branch[np.argmax(degree[branch])])
        at = ends[int(np.flatnonzero(cluster == c)[0])]
        lead = "" if lone.size else "every end meets another, but "
        more = f" ({_count(branch.size, 'such point')})" if branch.size > 1 else ""
        why.append(
            f"{lead}{int(degree[c])} ends meet at {_point(at)}{more}: a branch, or a piece "
            "drawn over part of another"
        )
    if not why:  # every end meets exactly one other: the loops are too short
        why.append("the pieces close only into loops of fewer than 3 points")
    return "; ".join(why)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _point(p: np.ndarray) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g})"


def _loop_area(loop: np.ndarray) -> float:
    """The area a loop encloses, also when it crosses itself (its signed area may cancel).

    A bowtie's two lobes cancel in the signed area: counted as degenerate, the outline
    was refused as "no closed loop encloses any area" instead of by its crossing.
    """
    area = abs(signed_area(loop))
    polygon = shapely.Polygon(loop - loop[0])  # relative: exact for far-off drawings
    if polygon.is_valid:
        return area
    return float(shapely.make_valid(polygon).area)


#: Outlines whose areas differ by less than this fraction are tied for the largest.
TIE_TOLERANCE = 1e-3


def _chosen_outline(loops: list, areas: list, loop: int | None, units: str):
    """The index of the outline to take, and the notes that say which and why.

    The outlines are the loops inside no other loop, numbered 1, 2, ... by area (largest
    first; equal areas by their lowest-left point, so the numbers do not depend on the
    order the file lists its entities).
    """
    polygons = [shapely.Polygon(lp) for lp in loops]
    outside = [
        k
        for k, lp in enumerate(loops)
        if not any(
            j != k and polygons[j].is_valid and areas[j] > areas[k]
            and polygons[j].contains(shapely.Point(lp[0]))
            for j in range(len(loops))
        )
    ]  # fmt: skip
    order = sorted(outside, key=lambda k: (-areas[k], *loops[k].min(axis=0).tolist()))
    top = areas[order[0]]
    tied = [k for k in order if areas[k] >= (1 - TIE_TOLERANCE) * top]
    if loop is None:
        choice = 1
    elif isinstance(loop, bool) or not isinstance(loop, numbers.Integral) or loop < 1:
        raise PartError(f"loop must be a positive integer, got {loop!r:.40}")
    else:
        choice = int(loop)
    if choice > len(order):
        raise PartError(
            f"loop {choice} asked for, but the drawing has {_count(len(order), 'outline')}"
        )
    best = order[choice - 1]

    def at(k: int) -> str:
        return f"loop {order.index(k) + 1} at {_point(loops[k].min(axis=0))}"

    notes = []
    if len(tied) > 1:
        named = ", ".join(at(k) for k in tied)
        notes.append(
            f"{len(tied)} outlines tied for the largest area ({top:.4g} {units}^2): {named}; "
            f"loop {choice} taken (loop=N picks another)"
        )
    elif loop is not None:
        notes.append(
            f"outline: loop {choice} of {len(order)} taken ({areas[best]:.4g} {units}^2, "
            f"lowest-left point {_point(loops[best].min(axis=0))})"
        )
    return best, notes


def drawing_from_pieces(
    pieces: list[np.ndarray],
    name: str,
    units: str,
    tol: float,
    reader: str,
    originals: list[OriginalPiece] | None = None,
    loop: int | None = None,
) -> Drawing:
    """The outline from drawing pieces: loops joined, the largest the outline, holes noted.

    Also used for SVG (:mod:`planner.io.svg`); :func:`planner.io.dxf.outline_from_pieces`
    is the same as a part. ``tol`` is the chord tolerance the pieces
    were sampled with; smooth chains within it become arc features.

    Parameters
    ----------
    pieces : list of (k, 2) arrays
        Sampled polylines in any order and direction.
    name, units : str
        The part's name and the unit of the coordinates.
    tol : float
        The chord tolerance the pieces were sampled with (in ``units``).
    reader : str
        Which reader produced the pieces, for the notes.
    originals : list of OriginalPiece, optional
        Each piece's own geometry (same ends): the outline's
        :class:`~planner.io.records.Original` is joined from them, in the loop's order.
    loop : int, optional
        Which outline to take: the closed loops inside no other, numbered from 1 by
        area, largest first (ties by their lowest-left point). Default 1; outlines tied
        for the largest area (a drawing of several equal views) are named in a note.

    Returns
    -------
    Drawing
        The largest loop, its notes saying how it was read and what was ignored.

    Raises
    ------
    PartError
        No closed loop (naming the nearest gap between unjoined ends, or where three
        or more ends meet), or none enclosing area; the outline crossing itself.

    Examples
    --------
    >>> pieces = [np.array([[0.0, 0], [2, 0]]), np.array([[0.0, 2], [0, 0]]),
    ...           np.array([[2.0, 0], [2, 2], [0, 2]])]
    >>> d = drawing_from_pieces(pieces, "square", "mm", 0.01, "hand")
    >>> len(d.vertices), d.notes[0]
    (4, 'read by hand; units mm')
    >>> drawing_from_pieces(pieces[:2], "open", "mm", 0.01, "hand")
    Traceback (most recent call last):
    ...
    planner.errors.PartError: no closed loop: 2 pieces do not join end to end ...
    """
    allpts = np.vstack(pieces)
    size = float(np.hypot(*np.ptp(allpts, axis=0))) or 1.0
    join = JOIN_TOLERANCE * size
    kept = _kept(pieces, join)
    copies = len(pieces) - len(kept)
    pieces = [pieces[k] for k in kept]
    originals = None if originals is None else [originals[k] for k in kept]
    copied = f"{copies} duplicate entit{'y' if copies == 1 else 'ies'} dropped"
    loops, dangling, circuits = _join(pieces, join)
    if not loops:
        also = f" ({copied})" if copies else ""
        raise PartError(
            f"no closed loop: {len(pieces)} pieces{also} do not join end to end into an "
            f"outline ({_why_no_loop(pieces, join, units)}; joined within {join:.3g} {units})"
        )
    # Zero-area loops (a polyline drawn back over itself) bound nothing; a loop that
    # crosses itself does bound area and is refused by name if it is the outline.
    areas = [_loop_area(lp) for lp in loops]
    flat = [a for a in areas if a <= join * size]
    circuits = [c for c, a in zip(circuits, areas, strict=True) if a > join * size]
    loops = [lp for lp, a in zip(loops, areas, strict=True) if a > join * size]
    areas = [a for a in areas if a > join * size]
    if not loops:
        raise PartError(f"no closed loop encloses any area ({len(flat)} degenerate loop(s))")
    best, told = _chosen_outline(loops, areas, loop, units)
    outer = shapely.Polygon(loops[best])
    inside = [
        k
        for k, lp in enumerate(loops)
        if k != best and outer.is_valid and outer.contains(shapely.Point(lp[0]))
    ]
    others = len(loops) - 1 - len(inside)
    notes = [
        f"read by {reader}; units {units}",
        f"curves flattened to a chord tolerance of {tol:.3g} {units}",
        f"loops joined where ends meet within {join:.3g} {units} "
        f"({JOIN_TOLERANCE:g} of the drawing's size)",
    ]
    notes += told
    if copies:
        notes.append(f"{copied}: the same geometry drawn again, either direction")
    if inside:
        notes.append(f"{len(inside)} hole(s) ignored: a probe from outside never meets a hole")
    if others:
        notes.append(f"{others} other closed loop(s) outside the outline ignored")
    if flat:
        notes.append(f"{len(flat)} degenerate loop(s) enclosing no area ignored")
    if dangling:
        notes.append(f"{dangling} piece(s) in no closed loop ignored")
    # Smooth chains (flattened arcs, splines, chords of a curve) become arc features.
    original = None if originals is None else _original_loop(originals, circuits[best], tol)
    holes = tuple(loops[k] for k in inside)  # drawn in plots; probes never meet them
    return Drawing(
        loops[best], name, units, tuple(notes), curves=tol, holes=holes, original=original
    )


def _original_loop(originals: list[OriginalPiece], circuit: list, tol: float) -> Original:
    """The outline loop of the drawing's own geometry: its pieces in the circuit's order."""
    parts = [originals[i] if forward else originals[i].reversed() for i, forward in circuit]
    return Original(
        np.vstack([p.points[:-1] for p in parts]),
        np.concatenate([p.kinds for p in parts]),
        np.vstack([p.circles for p in parts]),
        tol * ORIGINAL_FLATTENING,
    )
