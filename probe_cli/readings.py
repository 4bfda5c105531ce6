"""Readings files in, located poses out: the CSV of ``probe locate``.

A readings file has a header ``r0, r1, ...`` (one column per probe of the plan, in any
order: columns are matched by name) and one row per part seen; an empty cell or ``nan``
is a missing reading, ``inf`` a beam that saw nothing. It is parsed by numpy's C reader
(:func:`numpy.loadtxt`); only when that refuses the file is it read again cell by cell,
to name the first bad row and column in one line (rows are counted from 1 after the
header, blank lines skipped, and the file's line is given too).

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> f = Path(tempfile.mkdtemp()) / "readings.csv"
>>> _ = f.write_text("r1,r0\\n2.5,1\\n,inf\\n")
>>> read_readings(f, 2).tolist()
[[1.0, 2.5], [inf, nan]]
>>> _ = f.write_text("r0,r1\\n1,2\\n3,x\\n")
>>> read_readings(f, 2)
Traceback (most recent call last):
...
probe_cli.errors.CliError: .../readings.csv: row 2, column r1 (line 3): 'x' is not a number
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from probe_cli.errors import CliError

__all__ = ["probe_columns", "read_readings", "located_csv", "located_table"]

# An empty (or blank) cell: after a comma up to the next comma or the line's end, or
# before the first comma of a line.
_EMPTY_CELL = re.compile(r"(?<=,)[ \t]*(?=,|\r?$)|^[ \t]*(?=,)", re.MULTILINE)


def probe_columns(count: int) -> list[str]:
    """The column names of a plan's readings: ``r0 ... r{count-1}``.

    Examples
    --------
    >>> probe_columns(3)
    ['r0', 'r1', 'r2']
    """
    return [f"r{i}" for i in range(count)]


def read_readings(path: str | Path, count: int) -> np.ndarray:
    """The readings of a CSV file as an (n, count) array, columns in the plan's order.

    Parameters
    ----------
    path : str or Path
    count : int
        The plan's probes (readings per row).

    Raises
    ------
    CliError
        One line: no such file, not text, empty, no rows, columns that do not match the
        plan's (naming the missing and extra ones), or a cell that is not a number
        (naming its row and column).

    Examples
    --------
    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "r.csv"
    >>> _ = f.write_text("r0,r1,r3\\n1,2,3\\n")
    >>> read_readings(f, 3)
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: .../r.csv: columns do not match the plan's 3 probes \
(r0 ... r2): missing r2; extra r3
    """
    text = _read_text(path)
    head, _, body = text.partition("\n")
    names = [c.strip().strip('"') for c in head.split(",")]
    order = _column_order(path, names, count)
    if not body.strip():
        raise CliError(f"{path}: no rows of readings after the header")
    R = _parse(body)
    if R is None:
        R = _parse(_EMPTY_CELL.sub("nan", body))  # empty cells: missing readings
    if R is None or R.shape[1] != len(names):
        _raise_bad_cell(path, body, names)
        raise CliError(f"{path}: cannot read the readings as numbers")  # pragma: no cover
    return R[:, order]


def _read_text(path: str | Path) -> str:
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise CliError(f"{path}: no such file") from None
    except OSError as exc:
        raise CliError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise CliError(
            f"{path}: not a text file (expected CSV with a header r0, r1, ...)"
        ) from None
    if not text.strip():
        raise CliError(f"{path}: empty file (expected a header r0, r1, ... and a row per part)")
    return text.lstrip("\r\n")


def _column_order(path, names: list[str], count: int) -> list[int]:
    """Where each of the plan's columns is in the file (one line naming any mismatch)."""
    expected = probe_columns(count)
    seen: set[str] = set()
    twice = [n for n in names if n in seen or seen.add(n)]
    missing = [n for n in expected if n not in seen]
    extra = [n or "(unnamed)" for n in names if n not in set(expected)]
    if missing or extra or twice:
        what = []
        if missing:
            what.append("missing " + ", ".join(missing))
        if extra:
            what.append("extra " + ", ".join(extra))
        if twice:
            what.append("repeated " + ", ".join(dict.fromkeys(twice)))
        span = f"{expected[0]} ... {expected[-1]}" if count > 1 else expected[0]
        raise CliError(
            f"{path}: columns do not match the plan's {count} probes ({span}): " + "; ".join(what)
        )
    return [names.index(n) for n in expected]


def _parse(body: str) -> np.ndarray | None:
    """The body by numpy's C reader (None where it refuses: the caller names the cell)."""
    try:
        return np.loadtxt(io.StringIO(body), delimiter=",", comments=None, ndmin=2, dtype=float)
    except ValueError:
        return None


def _raise_bad_cell(path, body: str, names: list[str]) -> None:
    """Raise the one-line error of the first row or cell numpy could not read."""
    row = 0
    for line_no, line in enumerate(body.splitlines(), start=2):
        if not line.strip():
            continue
        row += 1
        cells = line.split(",")
        if len(cells) < len(names):
            raise CliError(
                f"{path}: row {row} (line {line_no}): column {names[len(cells)]} is missing "
                f"({len(cells)} cells for {len(names)} columns)"
            )
        if len(cells) > len(names):
            raise CliError(
                f"{path}: row {row} (line {line_no}): a cell past the last column "
                f"{names[-1]} ({len(cells)} cells for {len(names)} columns)"
            )
        for name, cell in zip(names, cells, strict=True):
            value = cell.strip()
            if value and not _is_number(value):
                shown = value if len(value) <= 40 else value[:37] + "..."
                raise CliError(
                    f"{path}: row {row}, column {name} (line {line_no}): {shown!r} is not a number"
                )


def _is_number(value: str) -> bool:
    # Python's float takes "1_000"; numpy's reader, and so this file format, does not.
    if "_" in value:
        return False
    try:
        float(value)
    except ValueError:
        return False
    return True


def located_csv(found, parts: bool = False) -> str:
    """The CSV text of :func:`planner.locate`'s result: the kind's pose coordinates,
    ``bound, consistent, identified, hypotheses`` and, for catalogues, ``part``.

    Floats are written with 12 significant digits (``inf`` for an unbounded row).

    Examples
    --------
    >>> from planner.estimation.locate import Located
    >>> r = Located(np.array([[0.1, -0.2, 0.003]]), np.array([0.0785]), np.ones(1, bool),
    ...             np.ones(1, bool), np.ones(1, int), np.full(1, None, object))
    >>> print(located_csv(r), end="")
    x,y,theta,bound,consistent,identified,hypotheses
    0.1,-0.2,0.003,0.0785,True,True,1
    """
    names = [*found.coordinates, "bound", "consistent", "identified", "hypotheses"]
    fmt = ",".join(["%.12g"] * (len(found.coordinates) + 1) + ["%s", "%s", "%d"])
    cols = [*found.poses.T, found.bound, found.consistent, found.identified, found.hypotheses]
    if parts:
        names.append("part")
        fmt += ",%s"
        cols.append(np.array(["" if p is None else str(p) for p in found.part.tolist()], object))
    fmt += "\n"
    n = len(found)
    # One %-format over every row at once (C speed): the values row by row.
    values = [v for row in zip(*(c.tolist() for c in cols), strict=True) for v in row]
    return ",".join(names) + "\n" + (fmt * n) % tuple(values)


def located_table(found, parts: bool = False) -> str:
    """A table of :func:`planner.locate`'s result, for a terminal.

    Examples
    --------
    >>> from planner.estimation.locate import Located
    >>> r = Located(np.array([[0.1, -0.2, 0.003]]), np.array([np.inf]), np.ones(1, bool),
    ...             np.zeros(1, bool), np.full(1, 2), np.full(1, None, object))
    >>> print(located_table(r))
    row          x          y      theta      bound consistent identified hypotheses
      1   0.100000  -0.200000   0.003000        inf        yes         no          2
    """
    head = ["row", *(f"{c:>10}" for c in found.coordinates), f"{'bound':>10}"]
    head += ["consistent", "identified", "hypotheses"] + (["part"] if parts else [])
    lines = [" ".join(head)]
    for i in range(len(found)):
        cells = [f"{i + 1:>3}", *(f"{v:10.6f}" for v in found.poses[i])]
        cells.append(f"{found.bound[i]:10.6f}")
        cells.append(f"{'yes' if found.consistent[i] else 'no':>10}")
        cells.append(f"{'yes' if found.identified[i] else 'no':>10}")
        cells.append(f"{int(found.hypotheses[i]):>10}")
        if parts:
            cells.append(str(found.part[i] or ""))
        lines.append(" ".join(cells))
    return "\n".join(lines)
