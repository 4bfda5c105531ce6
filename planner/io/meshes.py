"""Read triangle meshes (STL, OBJ, PLY, OFF, GLB) through trimesh.

Duplicate vertices are merged (STL stores each triangle's corners apart); nothing else
is repaired, so a broken file is refused with the reason. A reader returns a
:class:`~planner.io.records.MeshData`; :meth:`planner.spatial.mesh.Mesh.from_file`
checks and builds the mesh (through :mod:`planner.io.registry`).

Examples
--------
>>> import tempfile, pathlib, trimesh
>>> f = pathlib.Path(tempfile.mkdtemp()) / "box.stl"
>>> _ = trimesh.creation.box((10, 20, 30)).export(f)
>>> data = read_mesh(f)
>>> data.vertices.shape, data.faces.shape, data.units
((8, 3), (12, 3), None)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.errors import PartError
from planner.io.records import MeshData

__all__ = ["read_mesh", "MESH_SUFFIXES"]

#: File suffixes a mesh part can be read from (lower case, with the dot).
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb")


def read_mesh(
    path: Path, units: str | None = None, chord_tolerance: float | None = None
) -> MeshData:
    """The triangles of a mesh file, duplicate vertices merged.

    Parameters
    ----------
    path : Path
        An existing ``.stl``, ``.obj``, ``.ply``, ``.off`` or ``.glb`` file.
    units, chord_tolerance : optional
        Unused: the caller applies ``units`` (the readers share one signature).

    Returns
    -------
    MeshData
        Vertices, faces and the unit the file declares (None when it declares none).

    Raises
    ------
    PartError
        Without the file name (the registry adds it): a truncated or foreign STL, a file
        trimesh cannot read, no triangles, or coordinates that are not finite.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "short.stl"
    >>> _ = f.write_bytes(b"\\0" * 90)
    >>> read_mesh(f)
    Traceback (most recent call last):
    ...
    planner.errors.PartError: not a valid binary STL: its header counts 0 triangles (84 bytes), ...
    """
    # trimesh costs about half a second to import; a planar-only run (every `import
    # planner`) reaches this module through the registry and never reads a mesh.
    import trimesh

    suffix = path.suffix.lower()
    if suffix == ".stl":
        problem = _stl_problem(path)
        if problem:
            raise PartError(problem)
    try:
        tm = trimesh.load(str(path), force="mesh", process=False)
    except ModuleNotFoundError:
        # trimesh reaches for an optional text decoder when a file parses as nothing
        # (found by review: "No module named 'charset_normalizer'" sent users to pip).
        raise PartError(f"not a readable {suffix[1:].upper()} file") from None
    except Exception as exc:  # trimesh raises many types for malformed files
        raise PartError(f"cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
        raise PartError("the file holds no triangles")
    if not np.isfinite(np.asarray(tm.vertices, float)).all():
        # Before merging: trimesh's vertex grouping casts NaN to int with a warning.
        raise PartError("a vertex coordinate is not a finite number")
    tm.merge_vertices()
    return MeshData(
        np.asarray(tm.vertices, float),
        np.asarray(tm.faces, np.int64),
        getattr(tm, "units", None),
    )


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
