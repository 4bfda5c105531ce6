"""``trials.csv``: writing rows as they are produced, reading them back, resuming.

The file is append-only, one row per trial, in trial order, each row ending in
``\\r\\n`` (what ``csv.DictWriter`` wrote, so older files resume unchanged). A row
counts only once its line end is on disk: a run killed mid-row leaves a torn last line,
which :class:`TrialLog` cuts off before appending, and whose trial is run again.

Resuming is refused, in one line naming the setting, when the directory holds trials
of another plan or settings (:func:`check_resume`).

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> from sim.campaigns.trial import TrialBlock
>>> path = Path(tempfile.mkdtemp()) / "trials.csv"
>>> with TrialLog(path, trials=3) as log:
...     log.todo().tolist()
[0, 1, 2]
>>> with path.open("ab") as f:  # one finished row, then one torn by a kill
...     _ = f.write(format_rows(TrialBlock.empty()).encode())
...     _ = f.write(b"0,0.1,0,0,0.1,0,0,0,1,0,True,1.1,False,False,0,0\\r\\n1,0.2,0,0")
>>> [r["trial"] for r in read_trials(path)]
[0]
>>> with TrialLog(path, trials=3) as log:
...     log.todo().tolist(), len(log.scanned)
([1, 2], 1)
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.core.pose import PLANAR_POSE, PoseSpace
from sim.campaigns.integrity import RowDigest, verify_prefix
from sim.campaigns.rows import (
    BOOL_FIELDS,
    CSV_FIELDS,
    INT_FIELDS,
    POSES,
    TrialBlock,
    derived_flags,
    trial_fields,
)
from sim.errors import SimError
from sim.worlds import world_for

__all__ = [
    "Chunk",
    "TrialLog",
    "format_rows",
    "read_block",
    "read_trials",
    "TrialRows",
    "campaign_settings",
    "check_resume",
    "write_atomic",
    "LINE_END",
    "HEADER",
    "header_for",
]

LINE_END = "\r\n"
_BOOLS = {"True": True, "False": False}
HEADER = ",".join(CSV_FIELDS) + LINE_END


def header_for(fields: list[str]) -> str:
    """The header line of a ``trials.csv`` with these columns.

    Examples
    --------
    >>> header_for(["trial", "error"])
    'trial,error\\r\\n'
    >>> header_for(CSV_FIELDS) == HEADER
    True
    """
    return ",".join(fields) + LINE_END


#: The layouts a ``trials.csv`` may have, by header: one per pose space of a kind.
_LAYOUTS = {header_for(trial_fields(p)).rstrip("\r\n"): trial_fields(p) for p in POSES}
_LAYOUT_POSES = {header_for(trial_fields(p)).rstrip("\r\n"): p for p in POSES}
#: Rows parsed per batch while scanning a file (bounds the scan's memory).
_SCAN_BATCH = 4096
#: Trials looked at per step when listing those still to run (8 bytes each, at most).
_TODO_WINDOW = 1 << 16
#: Seconds between fsyncs while appending (rows are flushed to the OS after every chunk).
_FSYNC_INTERVAL_S = 10.0


@dataclass
class Chunk:
    """A chunk of finished trials: its columns and the same rows as ``trials.csv`` text.

    What a worker sends back (:func:`sim.campaigns.executors.run_chunk`): the parent appends
    ``text`` to the file and counts ``block`` into the summary, formatting nothing.

    Examples
    --------
    >>> import numpy as np
    >>> block = TrialBlock({k: np.arange(2) for k in CSV_FIELDS})
    >>> chunk = Chunk(block, format_rows(block))
    >>> len(chunk.block), chunk.text.count(LINE_END)
    (2, 2)
    """

    block: TrialBlock
    text: str


def format_rows(block: TrialBlock) -> str:
    """The rows of ``block`` as ``trials.csv`` text (``repr`` of each value, as csv does).

    Examples
    --------
    >>> import numpy as np
    >>> cols = {k: np.zeros(1) for k in CSV_FIELDS}
    >>> cols.update(trial=[7], error=[0.125], consistent=[True])
    >>> format_rows(TrialBlock(cols))
    '7,0.0,0.0,0.0,0.0,0.0,0.0,0.125,0.0,0.0,True,0.0,False,False,0,0.0\\r\\n'
    >>> format_rows(TrialBlock.empty())
    ''
    """
    # Column by column: one map(repr) per column, then one join per row.
    cols = [list(map(repr, block[k].tolist())) for k in block.fields]
    if not cols[0]:
        return ""
    return LINE_END.join(map(",".join, zip(*cols, strict=True))) + LINE_END


def _parse_value(key: str, value: str):
    if key in INT_FIELDS:
        return int(value)
    if key in BOOL_FIELDS:
        if value not in ("True", "False"):
            raise ValueError(value)
        return value == "True"
    return float(value)


def _parse_lines(
    lines: list[str], first_line: int, path: Path, fields: list[str] = CSV_FIELDS
) -> TrialBlock:
    """Complete data lines to a block; a malformed one is a :class:`SimError` naming it.

    Columns are converted by numpy at once; any line it cannot convert sends the batch
    through :func:`_parse_slowly`, line by line, to name the first bad one.
    """
    if not lines:
        return TrialBlock({k: np.zeros(0) for k in fields}, fields)
    rows = [line.rstrip("\r").split(",") for line in lines]
    if all(len(r) == len(fields) for r in rows):
        cols = dict(zip(fields, zip(*rows, strict=True), strict=True))
        try:
            out = {}
            for k in fields:
                # float() and int() per value: the slow path's own conversions.
                if k in BOOL_FIELDS:
                    out[k] = np.array([_BOOLS[v] for v in cols[k]], bool)
                elif k in INT_FIELDS:
                    out[k] = np.array(list(map(int, cols[k])), np.int64)
                else:
                    out[k] = np.fromiter(map(float, cols[k]), float, len(rows))
            return TrialBlock(out, fields)
        except (KeyError, ValueError):
            pass
    return _parse_slowly(lines, first_line, path, fields)


def _parse_slowly(
    lines: list[str], first_line: int, path: Path, fields: list[str] = CSV_FIELDS
) -> TrialBlock:
    rows = []
    for n, line in enumerate(lines, first_line):
        values = line.rstrip("\r").split(",")
        try:
            if len(values) != len(fields):
                raise ValueError(f"{len(values)} fields")
            rows.append([_parse_value(k, v) for k, v in zip(fields, values, strict=True)])
        except ValueError:
            raise SimError(f"{path} line {n} is not a trials.csv row: use another --out") from None
    return TrialBlock(dict(zip(fields, zip(*rows, strict=True), strict=True)), fields)


def _complete_size(f) -> int:
    """Bytes up to and including the last line end (a torn last line excluded)."""
    size = f.seek(0, os.SEEK_END)
    pos = size
    while pos > 0:
        step = min(65536, pos)
        f.seek(pos - step)
        buf = f.read(step)
        k = buf.rfind(b"\n")
        if k >= 0:
            return pos - step + k + 1
        pos -= step
    return 0


def _disagreement(block: TrialBlock, flags: Callable = derived_flags) -> tuple[int, str] | None:
    """The first row whose ``violation`` or ``ratio`` is not what its own error, gamma
    and gamma_certified give (``flags``: :func:`sim.campaigns.trial.derived_flags`, or a world's
    own verdict), and what disagrees."""
    ratio, violation = flags(block)
    # Exact in practice (floats are written by repr and read back bit for bit); the
    # tolerance only spares a division rounded another way.
    bad_ratio = ~np.isclose(block["ratio"], ratio, rtol=1e-12, atol=0.0, equal_nan=True)
    bad_violation = block["violation"] != violation
    bad = bad_violation | bad_ratio
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    if bad_violation[i]:
        return i, "violation flag disagrees with error/gamma_certified"
    return i, "ratio disagrees with error/gamma"


def _blocks(
    path: Path,
    limit: int | None,
    expected: list[str] | None = None,
    verify: bool = False,
    flags: Callable = derived_flags,
    checks=None,
) -> Iterator[TrialBlock]:
    """Blocks of the complete rows of ``path`` with trial < ``limit``, in file order.

    The columns are those of the file's header (planar or spatial); ``expected`` refuses
    any other layout. ``verify`` refuses rows whose stored flags disagree with their
    numbers (:func:`_disagreement`), among those with trial < ``limit``; ``checks`` (a
    :class:`sim.campaigns.integrity.RowChecks`) holds every row to what it re-derives to.
    """
    with path.open("rb") as f:
        end = _complete_size(f)
        f.seek(0)
        header = f.readline() if end else b""
        if f.tell() > end:
            return  # only a torn header
        fields = _LAYOUTS.get(header.decode("utf-8", "replace").rstrip("\r\n"))
        if fields is None or (expected is not None and fields != expected):
            raise SimError(f"{path} has other columns than trials.csv: use another --out")
        line_no = 2
        while f.tell() < end:
            lines = []
            while f.tell() < end and len(lines) < _SCAN_BATCH:
                lines.append(f.readline().decode("utf-8", "replace").rstrip("\n"))
            block = _parse_lines(lines, line_no, path, fields)
            line_no += len(lines)
            t = block["trial"]
            keep = (t >= 0) & (t < (limit if limit is not None else np.inf))
            if checks is not None:  # every row, in its place (row k is trial k)
                keep = np.ones(len(block), bool)
                found = checks.first_bad(block, line_no - len(lines) - 2)
            else:
                found = _disagreement(block.take(keep), flags) if verify else None
            if found is not None:
                i, what = found
                line = line_no - len(lines) + int(np.flatnonzero(keep)[i])
                raise SimError(
                    f"{path} line {line} (trial {int(block['trial'][keep][i])}): {what}: "
                    "the file was edited or damaged; use another --out"
                )
            yield block.take(keep)


def read_block(path: str | Path, limit: int | None = None) -> TrialBlock:
    """The complete rows of a ``trials.csv`` as one block (trials < ``limit`` only).

    A missing file is an empty block; a torn last line is left out.

    Raises
    ------
    SimError
        Other columns, or a malformed row before the last line.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "trials.csv"
    >>> len(read_block(path))  # no file yet
    0
    >>> block = TrialBlock({k: np.arange(3) for k in CSV_FIELDS})
    >>> _ = path.write_text(HEADER + format_rows(block) + "3,0.1")  # a torn last line
    >>> read_block(path)["trial"].tolist(), read_block(path, limit=2)["trial"].tolist()
    ([0, 1, 2], [0, 1])
    >>> _ = path.write_text("trial,error\\r\\n0,0.1\\r\\n")
    >>> read_block(path)
    Traceback (most recent call last):
    ...
    sim.errors.SimError: ... has other columns than trials.csv: use another --out
    """
    path = Path(path)
    if not path.exists():
        return TrialBlock.empty()
    blocks = list(_blocks(path, limit))
    if not blocks:
        return TrialBlock.empty(_file_pose(path))
    f = blocks[0].fields
    return TrialBlock({k: np.concatenate([b[k] for b in blocks]) for k in f}, f)


def _file_pose(path: Path) -> PoseSpace:
    """The pose space of a ``trials.csv`` by its header (planar when it has none yet)."""
    with path.open("rb") as fh:
        line = fh.readline().decode("utf-8", "replace").rstrip("\r\n")
    return _LAYOUT_POSES.get(line, PLANAR_POSE)


def read_trials(path: str | Path, limit: int | None = None) -> TrialRows:
    """Rows of a ``trials.csv`` as dicts of Python values, in file order.

    Parameters
    ----------
    path : str or Path
    limit : int, optional
        Keep trials ``0 .. limit - 1`` only (what a campaign of ``limit`` trials reports).

    Returns
    -------
    TrialRows
        A sequence of dicts that reads the file when it is used: iterating it, or
        :meth:`TrialRows.blocks`, streams the file in bounded blocks; ``len`` and
        indexing read it once into columns.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "trials.csv"
    >>> block = TrialBlock({k: np.arange(3) for k in CSV_FIELDS})
    >>> _ = path.write_text(HEADER + format_rows(block))
    >>> rows = read_trials(path, limit=2)
    >>> len(rows), [r["trial"] for r in rows], rows[1]["error"], rows[0]["violation"]
    (2, [0, 1], 1.0, False)
    """
    return TrialRows(path=Path(path), limit=limit)


class TrialRows(Sequence):
    """Trials as a read-only sequence of ``{column: value}`` dicts.

    A list of dicts costs about a kilobyte per trial. These rows are either a
    :class:`sim.campaigns.trial.TrialBlock` in memory (16 numbers a trial) or a ``trials.csv``
    read on use: :meth:`blocks` and iteration stream it in blocks of a few thousand
    rows (memory flat in the trial count); ``len`` and indexing load it once, as
    columns. A dict is built when a row is asked for, and the rows compare equal to a
    list of the same dicts.

    Parameters
    ----------
    block : TrialBlock, optional
    path : Path, optional
        A ``trials.csv`` to read instead (rows with trial < ``limit``).
    limit : int, optional

    Examples
    --------
    >>> import numpy as np
    >>> from sim.campaigns.trial import CSV_FIELDS, TrialBlock
    >>> rows = TrialRows(TrialBlock({k: np.arange(2) for k in CSV_FIELDS}))
    >>> len(rows), rows[1]["trial"], rows[-1]["consistent"], [r["error"] for r in rows]
    (2, 1, True, [0.0, 1.0])
    """

    def __init__(
        self, block: TrialBlock | None = None, path: Path | None = None, limit: int | None = None
    ) -> None:
        if (block is None) == (path is None):
            raise ValueError("TrialRows takes a block or a path")
        self._block = block
        self.path = path
        self.limit = limit

    @property
    def block(self) -> TrialBlock:
        """Every row as one block (read from the file on first use)."""
        if self._block is None:
            self._block = read_block(self.path, self.limit)
        return self._block

    def blocks(self) -> Iterator[TrialBlock]:
        """The rows in blocks, streamed from the file unless they are in memory."""
        if self._block is not None:
            yield self._block
        elif self.path.exists():
            yield from _blocks(self.path, self.limit)

    def __len__(self) -> int:
        return len(self.block)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return TrialRows(self.block.take(np.arange(len(self))[i]))
        n = len(self)
        j = i + n if i < 0 else i
        if not 0 <= j < n:
            raise IndexError(i)
        return {k: self.block[k][j].item() for k in self.block.fields}

    def __iter__(self) -> Iterator[dict]:
        for b in self.blocks():
            cols = [b[k].tolist() for k in b.fields]
            yield from (dict(zip(b.fields, vals, strict=True)) for vals in zip(*cols, strict=True))

    def __eq__(self, other) -> bool:
        if isinstance(other, TrialRows | list | tuple):
            return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]


class TrialLog:
    """An append-only ``trials.csv`` for a campaign of ``trials`` trials.

    Opening it cuts a torn last line, writes the header into a new file, and scans the
    rows on disk once: the first row of each trial < ``trials`` goes, block by block, to
    ``on_scan`` when given (a summary counting them: memory flat in the rows on disk),
    into :attr:`scanned` otherwise; :meth:`todo` gives the trials still to run.
    :meth:`append` writes and flushes a chunk's rows; the file is fsynced every few
    seconds and on close.

    Parameters
    ----------
    path : Path
    trials : int
    fields : list of str
        The columns (:func:`sim.campaigns.rows.trial_fields` of the plan's pose space; by default
        the planar ones, :data:`sim.campaigns.rows.CSV_FIELDS`); a file with
        other columns is refused.
    on_scan : callable, optional
        Takes each block of rows found on disk; :attr:`scanned` is then empty.
    flags : callable, optional
        The ``ratio`` and ``violation`` a block's numbers imply, which the rows on disk
        are held to: :func:`sim.campaigns.trial.derived_flags`, or a world's verdict (a conveyor's
        counts an inconsistent trial too: :meth:`sim.physics.conveyor.ConveyorWorld.trial_flags`).

    Raises
    ------
    SimError
        The file has other columns or a malformed row, a row whose ``violation`` or
        ``ratio`` disagrees with its numbers (an edited or damaged file), or it cannot
        be written.

    Examples
    --------
    A campaign of 4 trials that wrote trials 0 and 1, then was started again:

    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "trials.csv"
    >>> done = TrialBlock({k: np.arange(2) for k in CSV_FIELDS})
    >>> done["gamma"][:], done["ratio"][:], done["violation"][:] = 1.0, [0.0, 1.0], False
    >>> with TrialLog(path, trials=4) as log:
    ...     log.append(Chunk(done, format_rows(done)))
    ...     log.remaining()
    2
    >>> seen = []
    >>> with TrialLog(path, trials=4, on_scan=seen.append) as log:
    ...     log.todo().tolist(), sum(map(len, seen)), len(log.scanned)
    ([2, 3], 2, 0)
    >>> path.read_text().splitlines()[0] == HEADER.rstrip()
    True

    A row whose flag says within the bound while its error is above it is refused:

    >>> bad = done.take([1])
    >>> bad["error"][:] = 9.0
    >>> with path.open("a") as f:
    ...     _ = f.write(format_rows(bad))
    >>> TrialLog(path, trials=4)
    Traceback (most recent call last):
    ...
    sim.errors.SimError: ... line 4 (trial 1): violation flag disagrees with ...
    """

    def __init__(
        self,
        path: str | Path,
        trials: int,
        fields: list[str] = CSV_FIELDS,
        on_scan: Callable[[TrialBlock], None] | None = None,
        flags: Callable | None = None,
        checks=None,
        record: dict | None = None,
        on_append: Callable[[RowDigest], None] | None = None,
    ) -> None:
        self.path = Path(path)
        self._on_append = on_append
        self.trials = int(trials)
        self.fields = list(fields)
        self.done = np.zeros(self.trials, bool)
        kept = []
        try:
            self._f = self.path.open("ab+")
        except OSError as exc:
            raise SimError(f"cannot write {self.path}: {exc.strerror}") from None
        try:
            end = _complete_size(self._f)
            self._f.truncate(end)
            if end == 0:
                self._f.write(header_for(self.fields).encode())
                self._f.flush()
                end = self._f.tell()
            # The rows campaign.json's digest covers (sim.campaigns.integrity); rows
            # after them were appended by a run killed before it recorded them: cut.
            self._f.seek(0)
            header_end = len(self._f.readline())
            keep, self.digest, problem = verify_prefix(self._f, header_end, end, record, self.path)
            self._f.truncate(keep)
            self._f.seek(0, os.SEEK_END)
            if checks is not None and self.digest.rows > self.trials:
                raise SimError(
                    f"{self.path} holds {self.digest.rows} trials: a summary of "
                    f"--trials {self.trials} would contradict it; ask for "
                    f"{self.digest.rows} or more, or use another --out"
                )
            # Rows on disk are counted, not re-run: their verdicts must be their numbers'.
            verdict = flags or derived_flags
            scan = _blocks(self.path, self.trials, self.fields, True, verdict, checks)
            for block in scan:
                idx = block["trial"]
                first = ~self.done[idx] & _first_of(idx)
                self.done[idx[first]] = True
                if on_scan is None:
                    kept.append(block.take(first))
                else:
                    on_scan(block.take(first))
            if problem is not None:  # rows that each re-derive, yet not the recorded ones
                raise SimError(problem)
        except BaseException:
            self._f.close()
            raise
        f = self.fields
        self.scanned = (
            TrialBlock({k: np.concatenate([b[k] for b in kept]) for k in f}, f)
            if kept
            else TrialBlock({k: np.zeros(0) for k in f}, f)
        )
        self._synced = time.monotonic()

    def todo(self) -> np.ndarray:
        """Trials not yet on disk, ascending."""
        return np.flatnonzero(~self.done)

    def remaining(self) -> int:
        """How many trials are not yet on disk."""
        return self.trials - int(np.count_nonzero(self.done))

    def todo_chunks(self, size: int) -> Iterator[np.ndarray]:
        """:meth:`todo` in arrays of ``size`` trials (the last one shorter), found window
        by window as they are asked for: memory is a few chunks', where :meth:`todo` of
        10^8 trials is 800 MB. Rows appended meanwhile are of trials already yielded.

        Examples
        --------
        >>> import tempfile
        >>> log = TrialLog(Path(tempfile.mkdtemp()) / "trials.csv", trials=5)
        >>> [c.tolist() for c in log.todo_chunks(2)]
        [[0, 1], [2, 3], [4]]
        >>> log.close()
        """
        size = max(1, int(size))
        window = max(size, _TODO_WINDOW)
        pending = np.zeros(0, np.int64)
        for lo in range(0, self.trials, window):
            found = lo + np.flatnonzero(~self.done[lo : lo + window])
            pending = np.concatenate([pending, found])
            while len(pending) >= size:
                yield pending[:size]
                pending = pending[size:]
        if len(pending):
            yield pending

    def append(self, chunk: Chunk) -> None:
        """Write a chunk's rows and flush them to the OS."""
        data = chunk.text.encode()
        self._f.write(data)
        self._f.flush()
        self.done[chunk.block["trial"]] = True
        self.digest.update(data)
        if self._on_append is not None:
            # Rows first, then the digest that covers them (sim.campaigns.integrity): on
            # disk before campaign.json says so, so no crash leaves fewer rows than it.
            os.fsync(self._f.fileno())
            self._synced = time.monotonic()
            self._on_append(self.digest)
        elif time.monotonic() - self._synced > _FSYNC_INTERVAL_S:
            os.fsync(self._f.fileno())
            self._synced = time.monotonic()

    def close(self) -> None:
        """Flush, fsync and close (calling it again is harmless)."""
        if not self._f.closed:
            self._f.flush()
            os.fsync(self._f.fileno())
            self._f.close()

    def __enter__(self) -> TrialLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _first_of(idx: np.ndarray) -> np.ndarray:
    """Mask of the first occurrence of each value in ``idx``."""
    first = np.zeros(len(idx), bool)
    first[np.unique(idx, return_index=True)[1]] = True
    return first


def campaign_settings(strategy, noise, seed: int, mode: str, estimator: str, pose: str) -> dict:
    """The settings that change a trial, as written to ``campaign.json``.

    The plan's own settings (probes, sigma, eps, norm) are checked against ``plan.json``.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from sim.physics.beams import NoiseModel
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> c = campaign_settings(s, NoiseModel(s.eps), 0, "swept", "consistent", "uniform")
    >>> sorted(c), c["noise"]["kind"], c["noise"]["eps"] == s.eps
    (['estimator', 'mode', 'noise', 'pose', 'seed'], 'uniform', True)
    """
    settings = {
        "seed": seed,
        "noise": noise.settings(),
        "mode": mode,
        "estimator": estimator,
        "pose": pose,
    }
    # Only another world is named: campaign.json of probe campaigns stays as it was.
    world = getattr(strategy, "world", _PROBE_WORLD)
    if world != _PROBE_WORLD:
        settings["world"] = world
    return settings


#: The world of a campaign whose ``campaign.json`` names none: a probe plan's.
_PROBE_WORLD = "probe"


#: How each setting is named in a refusal.
_NOISE_NAMES = {"kind": "noise", "eps": "noise eps", "bias": "bias", "dropout": "dropout"}


def _differences(old_plan: dict, new_plan: dict, old: dict, new: dict) -> list[str]:
    diff = [k for k in ("sigma", "eps", "norm") if old_plan.get(k) != new_plan[k]]
    if old_plan.get("probes") != new_plan["probes"]:
        diff.append("probes")
    if old.get("world", _PROBE_WORLD) != new.get("world", _PROBE_WORLD):
        diff.append("world")
    for key, value in new.items():
        if key == "world":
            continue
        if key == "noise":
            was = old.get("noise") or {}
            diff += [_NOISE_NAMES[k] for k in value if was.get(k) != value[k]]
        elif old.get(key) != value:
            diff.append(key)
    return diff


def check_resume(out: Path, strategy, settings: dict) -> None:
    """Refuse to append to trials of another plan or other settings.

    Raises
    ------
    SimError
        One line naming every differing setting (probes, sigma, eps, norm, world, seed,
        noise, noise eps, bias, dropout, mode, estimator, pose).

    Examples
    --------
    A directory holding 3 trials of the triangle's plan at seed 0 takes more trials of
    the same campaign, and refuses another seed and mode:

    >>> import tempfile
    >>> from planner import Part, plan
    >>> from sim.physics.beams import NoiseModel
    >>> from sim.campaigns.campaign import run_campaign
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> out = Path(tempfile.mkdtemp())
    >>> _ = run_campaign(s, 3, out, seed=0, progress=False)
    >>> noise = NoiseModel(s.eps)
    >>> check_resume(out, s, campaign_settings(s, noise, 0, "swept", "consistent", "uniform"))
    >>> check_resume(out, s, campaign_settings(s, noise, 1, "binary", "consistent", "uniform"))
    Traceback (most recent call last):
    ...
    sim.errors.SimError: ... holds trials with other seed, mode: use another --out
    """
    csv_path = out / "trials.csv"
    header = header_for(trial_fields(world_for(strategy).kind.pose))
    if not csv_path.exists() or csv_path.stat().st_size <= len(header):
        return
    plan_path, settings_path = out / "plan.json", out / "campaign.json"
    if not (plan_path.exists() and settings_path.exists()):
        raise SimError(
            f"{out} holds trials.csv without plan.json and campaign.json: use another --out"
        )
    try:
        old_plan = json.loads(plan_path.read_text())
        old = json.loads(settings_path.read_text())
    except (OSError, ValueError):
        raise SimError(
            f"{out}: cannot read plan.json or campaign.json: use another --out"
        ) from None
    diff = _differences(old_plan, json.loads(strategy.to_json()), old, settings)
    if "probes" in diff and len(diff) == 1:
        raise SimError(f"{out} holds trials of a different plan: use another --out")
    if diff:
        raise SimError(f"{out} holds trials with other {', '.join(diff)}: use another --out")


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file (never half a file).

    The text goes to ``path.tmp`` first, which then replaces ``path`` in one rename: a
    reader (or a campaign killed meanwhile) sees the old file or the new, never a part.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> write_atomic(folder / "summary.json", '{"trials": 3}\\n')
    >>> (folder / "summary.json").read_text(), sorted(p.name for p in folder.iterdir())
    ('{"trials": 3}\\n', ['summary.json'])
    """
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
