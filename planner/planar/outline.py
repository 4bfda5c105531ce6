"""Outline validation: from user input to a clean, simple, counter-clockwise vertex array.

Every check that can fail on user input runs here, in an order that keeps numpy quiet
and the message precise: types and shape first, then finiteness and range (before any
arithmetic, so huge coordinates cannot overflow into a wrong "zero area"), then
cleaning, crossings, and only then the area (a symmetric bowtie has zero signed area
but is self-intersecting). Each failure is a one-line :class:`~planner.errors.PartError`.

Examples
--------
>>> from planner.planar.outline import clean_outline
>>> v, notes = clean_outline([[0, 0], [0, 10], [10, 10], [10, 0], [0, 0]])
>>> v.tolist()
[[10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 0.0]]
>>> notes
['vertices were clockwise; reoriented to counter-clockwise']
>>> clean_outline([[0, 0], [2, 2], [2, 0], [0, 2]])
Traceback (most recent call last):
...
planner.errors.PartError: self-intersection: edge 0 (vertex 0 to 1) crosses edge 2 ... at (1, 1)
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
import shapely

from planner.errors import PartError

__all__ = ["MAX_COORDINATE", "as_vertex_array", "clean_outline", "signed_area"]

#: Largest coordinate magnitude accepted. The geometry multiplies coordinates pairwise
#: and sums the products; 1e100 leaves a factor 1e100 of headroom below float overflow
#: while admitting any physical unit.
MAX_COORDINATE = 1e100


def _format_point(p: np.ndarray) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g})"


def _short(value: object, limit: int = 40) -> str:
    """A one-line repr of user input, cut to ``limit`` characters for messages."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def signed_area(v: np.ndarray) -> float:
    """Shoelace area of an (N, 2) outline: positive when counter-clockwise.

    Computed relative to the first vertex: in absolute coordinates the products grow
    with the distance from the origin and cancel, so a 10 x 5 outline at 1e8 read 48 and
    at 1e9 "no area"; the differences of nearby coordinates are exact.

    Examples
    --------
    >>> signed_area(np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]]))
    1.0
    >>> signed_area(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]]) + 1e9)
    50.0
    """
    d = v - v[:1]  # v[:1], not v[0]: an empty array stays empty (area 0)
    x, y = d[:, 0], d[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _is_number(c: object) -> bool:
    # bool is an int subclass, but True as a coordinate is a mistake, not 1.0.
    return isinstance(c, numbers.Real) and not isinstance(c, (bool, np.bool_))


def _pairs_to_array(vertices: object) -> np.ndarray:
    """Check a sequence of [x, y] pairs item by item; numpy would accept "1" and True."""
    if isinstance(vertices, (str, bytes)) or not isinstance(vertices, Sequence):
        raise PartError(
            f"vertices must be a list of [x, y] pairs of numbers, got {type(vertices).__name__}"
        )
    # Fast path for what JSON gives: lists of plain int/float pairs (type() is exact, so
    # bool, a subclass of int, falls through to the item-by-item check and its message).
    if all(type(p) in (list, tuple) and len(p) == 2 for p in vertices):
        flat = [c for p in vertices for c in p]
        if set(map(type, flat)) <= {int, float}:
            try:
                return np.array(flat, dtype=float).reshape(-1, 2)
            except OverflowError:
                pass  # an int beyond float range: the loop below names the vertex
    out = np.empty((len(vertices), 2))
    for i, p in enumerate(vertices):
        if isinstance(p, np.ndarray):
            p = p.tolist()
        if isinstance(p, (str, bytes)) or not isinstance(p, Sequence) or len(p) != 2:
            raise PartError(
                f"vertices must be an N x 2 array of numbers: vertex {i} is {_short(p)}"
            )
        if not (_is_number(p[0]) and _is_number(p[1])):
            raise PartError(f"vertex {i} must be a pair of numbers, got {_short(p)}")
        try:
            out[i] = float(p[0]), float(p[1])
        except OverflowError:  # a Python int beyond float range
            raise PartError(f"vertex {i} is out of range: {_short(p)}") from None
    return out


def as_vertex_array(vertices: object) -> np.ndarray:
    """Vertices as a float (N, 2) array, finite and in range, checked before any arithmetic.

    Parameters
    ----------
    vertices : array_like
        ``[x, y]`` pairs of real numbers, or a numeric (N, 2) array.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        A new float array (N may be below 3: counting is the caller's business).

    Raises
    ------
    PartError
        Naming the first vertex that is not a pair of numbers, not finite, or beyond
        :data:`MAX_COORDINATE`.

    Examples
    --------
    >>> as_vertex_array([(0, 1), (2, 3)]).tolist()
    [[0.0, 1.0], [2.0, 3.0]]
    >>> as_vertex_array([[0, 0], [1e308, 0]])
    Traceback (most recent call last):
    ...
    planner.errors.PartError: vertex 1 is out of range: [1e+308, 0.0] (coordinates must be ...)
    """
    if isinstance(vertices, np.ndarray) and vertices.dtype.kind in "iuf":
        v = vertices.astype(float)
        if v.ndim != 2 or v.shape[1] != 2:
            raise PartError(f"vertices must be an N x 2 array, got shape {v.shape}")
    elif isinstance(vertices, np.ndarray) and vertices.dtype.kind != "O":
        raise PartError(f"vertices must be numbers, got an array of {vertices.dtype}")
    else:
        v = _pairs_to_array(vertices.tolist() if isinstance(vertices, np.ndarray) else vertices)
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if bad.size:
        raise PartError(f"vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    big = np.flatnonzero((np.abs(v) > MAX_COORDINATE).any(axis=1))
    if big.size:
        raise PartError(
            f"vertex {big[0]} is out of range: {v[big[0]].tolist()} "
            f"(coordinates must be within +-{MAX_COORDINATE:g})"
        )
    return v


def _clean(v: np.ndarray, notes: list[str]) -> np.ndarray:
    """Drop the closing repeat, merge duplicate and collinear vertices (orientation kept)."""
    if len(v) < 3:
        raise PartError(f"a part needs at least 3 vertices, got {len(v)}")
    scale = float(np.ptp(v, axis=0).max()) or 1.0
    if len(v) > 3 and np.allclose(v[0], v[-1], rtol=0, atol=1e-12 * scale):
        v = v[:-1]
    # Consecutive duplicates (cyclically).
    step = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    dup = step <= 1e-12 * scale
    if dup.any():
        notes.append(f"merged {int(dup.sum())} duplicate consecutive vertices")
        # Every step zero means one point repeated: one distinct vertex, not none.
        v = v[~dup] if not dup.all() else v[:1]
    if len(v) < 3:
        raise PartError(f"a part needs at least 3 distinct vertices, got {len(v)}")
    # All on one line: "zero area" says it better than the doubling back found below.
    d = v - v[0]
    far = d[int(np.argmax(np.abs(d).sum(axis=1)))]
    if (np.abs(d[:, 0] * far[1] - d[:, 1] * far[0]) <= 1e-12 * scale * scale).all():
        raise PartError("zero area: all vertices are collinear")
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
    return v


def _check_simple(v: np.ndarray) -> None:
    """Raise PartError naming a repeated vertex or two crossing edges (O(n log n))."""
    n = len(v)
    if n == 3:
        return
    # A vertex visited twice (not consecutively: those were merged) pinches the outline.
    order = np.lexsort((v[:, 1], v[:, 0]))
    same = np.flatnonzero((v[order[1:]] == v[order[:-1]]).all(axis=1))
    if same.size:
        a, b = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        raise PartError(
            f"self-intersection: vertices {a} and {b} are the same point {_format_point(v[a])}"
        )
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


def _orient(v: np.ndarray, notes: list[str]) -> np.ndarray:
    """Reject a (simple) sliver with no area; return the outline counter-clockwise."""
    scale = float(np.ptp(v, axis=0).max())
    area = signed_area(v)
    if abs(area) <= 1e-12 * scale * scale:
        raise PartError("zero area: the outline encloses no area")
    if area < 0:
        notes.append("vertices were clockwise; reoriented to counter-clockwise")
        v = v[::-1].copy()
    return v


def clean_outline(vertices: object) -> tuple[np.ndarray, list[str]]:
    """Validate an outline and return it cleaned, with notes on what cleaning did.

    Parameters
    ----------
    vertices : array_like, shape (N, 2)
        A sequence of ``[x, y]`` pairs of real numbers (not strings or booleans), or a
        numeric array; either orientation, optionally closed.

    Returns
    -------
    vertices : numpy.ndarray, shape (M, 2)
        Counter-clockwise, without the closing repeat, duplicate or collinear vertices.
    notes : list of str
        What was merged or reoriented.

    Raises
    ------
    PartError
        Wrong types or shape, non-finite or out-of-range coordinates, fewer than 3
        distinct vertices, a repeated vertex or crossing edges, or zero area.

    Examples
    --------
    >>> v, notes = clean_outline([[0, 0], [5, 0], [10, 0], [10, 10], [10, 10], [0, 10]])
    >>> v.tolist()
    [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
    >>> notes
    ['merged 1 duplicate consecutive vertices', 'merged 1 collinear vertices']
    >>> clean_outline([[0, 0], [1, 1], [2, 2]])
    Traceback (most recent call last):
    ...
    planner.errors.PartError: zero area: all vertices are collinear
    """
    notes: list[str] = []
    v = _clean(as_vertex_array(vertices), notes)
    # Crossings before the area test: a symmetric bowtie has zero signed area.
    _check_simple(v)
    return _orient(v, notes), notes
