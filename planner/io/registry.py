"""Every file a part is read from, by suffix: one registry for drawings and meshes.

As trimesh keeps its loaders in one suffix table, each suffix here names the reader of
its format and the kind of part it holds: a planar ``"part"`` (a
:class:`~planner.io.records.Drawing`, built by :meth:`planner.planar.part.Part.from_file`)
or a ``"mesh"`` (a :class:`~planner.io.records.MeshData`, built by
:meth:`planner.spatial.mesh.Mesh.from_file`). The readers only parse and check; they
never build a part, so the part classes import this module and not the other way round.
:func:`read` is the one door: unknown suffix, missing file and unknown unit are refused
here, with one message each, and every reader's refusal is prefixed with the file name.

Examples
--------
>>> PART_SUFFIXES
('.json', '.geojson', '.wkt', '.dxf', '.svg')
>>> MESH_SUFFIXES
('.stl', '.obj', '.ply', '.off', '.glb')
>>> SOLID_SUFFIXES
('.step', '.stp')
>>> FORMATS[".dxf"].kind, FORMATS[".stl"].kind
('part', 'mesh')
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from planner.core.units import canonical_unit
from planner.errors import ParameterAdvice, PartError
from planner.io import sniff
from planner.io.dxf_reader import read_dxf
from planner.io.meshes import MESH_SUFFIXES as _MESH
from planner.io.meshes import read_mesh
from planner.io.records import Drawing, MeshData
from planner.io.step import STEP_SUFFIXES, read_step
from planner.io.svg import SVG_SUFFIX, read_svg
from planner.io.text import TEXT_SUFFIXES, read_text
from planner.messages import one_line, show_path

__all__ = ["Format", "FORMATS", "KINDS", "PART_SUFFIXES", "MESH_SUFFIXES", "SOLID_SUFFIXES", "read"]

#: The kinds of part a file can hold, and the noun a message uses for each.
KINDS = {"part": "part", "mesh": "mesh", "solid": "STEP solid"}


@dataclass(frozen=True)
class Format:
    """One file format: its suffix, the kind of part it holds and its reader.

    Parameters
    ----------
    suffix : str
        Lower case, with the dot.
    kind : {"part", "mesh", "solid"}
        A planar outline, a triangle mesh or a STEP solid.
    reader : callable
        ``reader(path, units=None, chord_tolerance=None)`` returning a
        :class:`~planner.io.records.Drawing` or :class:`~planner.io.records.MeshData`,
        raising :class:`~planner.errors.PartError` without the file name.

    Examples
    --------
    >>> FORMATS[".wkt"].reader.__name__
    'read_text'
    """

    suffix: str
    kind: str
    reader: Callable[..., Drawing | MeshData]
    #: Reading options beyond units and chord tolerance this reader takes (a drawing's
    #: ``layout``, its ``loop``).
    options: tuple[str, ...] = ()
    #: What a message calls a file of this format ("DXF").
    label: str = ""


_LABELS = {".geojson": "GeoJSON"}

#: Suffix -> format, in the order messages list them.
FORMATS: dict[str, Format] = {
    f.suffix: f
    for f in (
        *(Format(s, "part", read_text, label=_LABELS.get(s, "")) for s in TEXT_SUFFIXES),
        Format(".dxf", "part", read_dxf, ("layout", "loop")),
        Format(SVG_SUFFIX, "part", read_svg, ("loop",)),
        *(Format(s, "mesh", read_mesh) for s in _MESH),
        # A STEP solid is a spatial part too: exact faces and their tessellation.
        *(Format(s, "solid", read_step, ("solid", "deflection")) for s in STEP_SUFFIXES),
    )
}


def _suffixes(kind: str) -> tuple[str, ...]:
    return tuple(s for s, f in FORMATS.items() if f.kind == kind)


#: The suffixes of planar part files and of mesh files, in the registry's order.
PART_SUFFIXES = _suffixes("part")
MESH_SUFFIXES = _suffixes("mesh")
#: The suffixes of STEP solids (:class:`planner.brep.part.BrepPart`).
SOLID_SUFFIXES = _suffixes("solid")


def read(
    path: str | Path,
    kind: str,
    units: str | None = None,
    chord_tolerance: float | None = None,
    **options,
) -> Drawing | MeshData:
    """Read the file at ``path`` with the reader its suffix names, for a part of ``kind``.

    Parameters
    ----------
    path : str or Path
    kind : {"part", "mesh", "solid"}
        What the caller builds; a suffix of the other kind is refused by name.
    units : str, optional
        Passed to the reader, after checking that it is a known length unit.
    chord_tolerance : float, optional
        Passed to the reader (drawings with curves use it).
    **options
        Reading options of some formats, passed on when not None: ``layout`` (DXF),
        ``loop`` (DXF and SVG), a STEP file's ``solid`` and ``deflection``; refused by
        name for a format that has none.

    Raises
    ------
    PartError
        One line starting with the file: an unknown suffix (listing the suffixes this
        kind is read from), a path that is unusable, missing or not a regular file, an
        unknown unit, or the reader's own refusal.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "p.wkt").write_text("POLYGON ((0 0, 3 0, 0 4, 0 0))")
    >>> read(d / "p.wkt", "part").name
    'p'
    >>> read(d / "p.wkt", "mesh")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    planner.errors.PartError: .../p.wkt: not a mesh file (unknown mesh file type '.wkt'; ...)
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {tuple(KINDS)}, got {kind!r}")
    path = Path(path)
    show = show_path(path)
    suffix = path.suffix.lower()
    fmt = FORMATS.get(suffix)
    if fmt is None or fmt.kind != kind:
        noun = KINDS[kind]
        other = f"; {suffix} is a {KINDS[fmt.kind]} file" if fmt is not None else ""
        raise PartError(
            f"{show}: not a {noun} file (unknown {noun} file type {suffix!r}; use "
            f"{', '.join(_suffixes(kind))}{other})"
        )
    try:
        exists, regular = path.exists(), path.is_file()
    except (OSError, ValueError) as exc:  # permissions, OS-specific name limits
        raise PartError(f"{show}: not a usable path ({one_line(exc)})") from None
    if not exists:
        raise PartError(f"{show}: no such file")
    if not regular:
        raise PartError(f"{show}: not a regular file")
    if units is not None and canonical_unit(units) is None:
        raise PartError(f"{show}: unknown length unit {units!r:.40}")
    given = {k: v for k, v in options.items() if v is not None}
    for option in given:
        if option not in fmt.options:
            takers = [s for s, f in FORMATS.items() if option in f.options]
            raise PartError(f"{show}: {option} applies to {', '.join(takers)} files only")
    foreign = sniff.foreign_content(path, suffix)
    if foreign:
        name = fmt.label or suffix.lstrip(".").upper()
        article = "an" if name[0] in "AEFHILMNORSX" else "a"  # as the letters are said
        raise PartError(f"{show}: not {article} {name} file ({foreign})")
    try:
        return fmt.reader(path, units=units, chord_tolerance=chord_tolerance, **given)
    except ParameterAdvice as exc:  # keep its fields: the caller phrases the advice
        raise exc.located(show) from None
    except PartError as exc:
        raise PartError(f"{show}: {exc}") from None
