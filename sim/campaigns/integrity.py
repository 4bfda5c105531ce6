"""Rows on disk that cannot be forged into a pass: re-derived from their seeds, chained
by a digest.

A resumed campaign counts the rows already in ``trials.csv`` instead of running them
again, so each is held to what it can be re-derived from (found by review: three edits
turned a correct exit 1 into exit 0):

- its **true pose** from its trial's seed (trial i draws its pose first from child i of
  ``SeedSequence(seed)``; poses uniform in the sigma-ball only: a settled pose needs
  the physics run again);
- its **error** from its own pose columns, ``||(est - true)||_m`` in the weighted metric;
- its bound, for a trial that read every probe: the plan's (a raised bound is refused);
- its ``ratio`` and ``violation`` flags from its error and bounds (the world's verdict);
- its **place**: row k of the file is trial k (rows are appended in trial order);
- the **digest**: ``campaign.json`` (``probe-campaign/2``) holds the row count and the
  SHA-256 of the rows' bytes as written (header excluded), with checkpoints after each
  appended chunk, so a deleted, reordered or edited row is refused, naming it (or the
  chunk it is in).

Write order, and the states a resume accepts: a chunk's rows are appended to
``trials.csv`` and flushed, then ``campaign.json`` is replaced (atomically) by one whose
digest covers them. A kill between the two leaves rows the digest does not cover: a
resume cuts them (and a torn last line) off and runs those trials again. Every other
state (fewer rows than recorded, or rows that do not hash to the digest) is refused.

A ``campaign.json`` of version 1 (no ``schema``: written before digests) cannot say
whether rows were deleted: its rows are still re-derived (poses, errors, flags, places),
the digest starts from them, and the summary counts them as ``unverified_rows``.

What no file check can catch: an estimate forged together with a digest recomputed to
match (SHA-256 here is not keyed; only running the trial again tells its estimate).

Examples
--------
>>> d = RowDigest()
>>> d.update(b"0,0.1\\r\\n"); d.rows, d.hexdigest()[:12]
(1, 'dfacfaf80cac')
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.core.displacement import norm_values
from sim.campaigns.rows import TrialBlock
from sim.campaigns.seeding import spawned_generators
from sim.campaigns.trial import error_weights, plan_poses
from sim.errors import SimError

__all__ = [
    "CAMPAIGN_SCHEMA",
    "simulate_kill",
    "RowDigest",
    "RowChecks",
    "read_campaign",
    "verify_prefix",
]

#: The ``campaign.json`` this code writes; files without ``schema`` are version 1.
CAMPAIGN_SCHEMA = "probe-campaign/2"
#: Keys of ``campaign.json`` that record the rows, not the settings.
LEDGER_KEYS = ("schema", "rows", "digest", "checkpoints", "unverified_rows")
_READ = 1 << 20


@dataclass
class RowDigest:
    """SHA-256 over the rows' bytes, in file order, and how many rows it covers.

    ``checkpoints`` are ``[rows, hexdigest]`` after each update (one per appended chunk):
    where a digest stops matching tells which chunk holds the edit.

    Examples
    --------
    >>> d = RowDigest()
    >>> d.update(b"0,0.1\\r\\n1,0.2\\r\\n")
    >>> d.rows, d.checkpoints[0][0], d.ledger()["schema"]
    (2, 2, 'probe-campaign/2')
    """

    rows: int = 0
    checkpoints: list = field(default_factory=list)
    unverified_rows: int = 0

    def __post_init__(self) -> None:
        self._h = hashlib.sha256()

    def update(self, data: bytes) -> None:
        """Count the complete rows of ``data`` (each ending in a line end)."""
        self._h.update(data)
        self.rows += data.count(b"\n")
        self.checkpoints.append([self.rows, self.hexdigest()])

    def hexdigest(self) -> str:
        """The digest of the rows so far."""
        return self._h.hexdigest()

    def ledger(self) -> dict:
        """The keys ``campaign.json`` records of the rows."""
        return {
            "schema": CAMPAIGN_SCHEMA,
            "rows": self.rows,
            "digest": self.hexdigest(),
            "checkpoints": [list(c) for c in self.checkpoints],
            "unverified_rows": self.unverified_rows,
        }


def read_campaign(path: Path) -> dict | None:
    """``campaign.json`` as a dict (None when absent); its version checked.

    Raises
    ------
    SimError
        Unreadable, not an object, of an unknown schema, or its row record malformed.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "campaign.json"
    >>> read_campaign(path) is None
    True
    >>> _ = path.write_text('{"seed": 0}')  # version 1: settings only
    >>> read_campaign(path)
    {'seed': 0}
    >>> _ = path.write_text('{"schema": "probe-campaign/2", "rows": -1}')
    >>> read_campaign(path)
    Traceback (most recent call last):
    ...
    sim.errors.SimError: ...campaign.json: its row record (rows, digest) is malformed: use ...
    """
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        raise SimError(f"{path}: cannot read campaign.json: use another --out") from None
    if not isinstance(data, dict):
        raise SimError(f"{path} is not a campaign.json: use another --out")
    schema = data.get("schema")
    if schema is None:
        return data  # version 1: settings only, no digest
    if schema != CAMPAIGN_SCHEMA:
        raise SimError(
            f"{path} has schema {schema!r:.40}, not {CAMPAIGN_SCHEMA}: use another --out"
        )
    rows, digest, marks = data.get("rows"), data.get("digest"), data.get("checkpoints")
    ok = (
        isinstance(rows, int)
        and not isinstance(rows, bool)
        and rows >= 0
        and isinstance(digest, str)
        and isinstance(marks, list)
        and all(
            isinstance(c, list) and len(c) == 2 and isinstance(c[0], int) and isinstance(c[1], str)
            for c in marks
        )
        and isinstance(data.get("unverified_rows", 0), int)
    )
    if not ok:
        raise SimError(f"{path}: its row record (rows, digest) is malformed: use another --out")
    return data


def verify_prefix(
    f, header_end: int, end: int, record: dict | None, path: Path
) -> tuple[int, RowDigest]:
    """Check the rows of an open ``trials.csv`` against ``campaign.json``'s record.

    Parameters
    ----------
    f : binary file
        Open for reading.
    header_end : int
        Byte offset after the header line.
    end : int
        Byte offset after the last complete line.
    record : dict or None
        ``campaign.json`` (:func:`read_campaign`); version 1 or None: nothing to check.
    path : Path
        For the messages.

    Returns
    -------
    keep, digest, problem : int, RowDigest, str or None
        Bytes to keep (the rows the record covers; rows after them were never recorded
        and are cut), the digest of the kept rows, to continue from, and what is wrong
        (fewer rows than recorded, or rows that do not hash to the record: one line
        naming the rows), raised by the caller once the rows themselves were checked (a
        row that re-derives wrongly is named exactly).

    Examples
    --------
    Two rows recorded, a third appended before a kill (not recorded: cut):

    >>> import io
    >>> d = RowDigest()
    >>> d.update(b"r0\\r\\nr1\\r\\n")
    >>> f = io.BytesIO(b"h\\r\\nr0\\r\\nr1\\r\\nr2\\r\\n")
    >>> keep, digest, problem = verify_prefix(f, 3, 15, d.ledger(), Path("trials.csv"))
    >>> keep, digest.rows, problem
    (11, 2, None)
    >>> f = io.BytesIO(b"h\\r\\nr0\\r\\nrX\\r\\n")
    >>> verify_prefix(f, 3, 11, d.ledger(), Path("trials.csv"))[2]
    "trials.csv: rows 1-2 (trials 0-1) do not hash to campaign.json's digest: ..."
    """
    versioned = record is not None and record.get("schema") == CAMPAIGN_SCHEMA
    marks = {int(r): str(h) for r, h in record.get("checkpoints", [])} if versioned else {}
    want = int(record["rows"]) if versioned else None
    if versioned:
        marks[want] = str(record["digest"])
    digest = RowDigest(unverified_rows=int((record or {}).get("unverified_rows", 0)))
    f.seek(header_end)
    pos, last_ok, problem = header_end, 0, None
    while pos < end and (want is None or digest.rows < want):
        line = f.readline()
        pos += len(line)
        digest._h.update(line)
        digest.rows += 1
        r = digest.rows
        if r in marks and problem is None:
            if digest.hexdigest() != marks[r]:
                problem = (
                    f"{path}: rows {last_ok + 1}-{r} (trials {last_ok}-{r - 1}) do not hash "
                    "to campaign.json's digest: a row was edited, deleted or moved; use "
                    "another --out"
                )
            else:
                digest.checkpoints.append([r, marks[r]])
                last_ok = r
    if want is not None and digest.rows < want and problem is None:
        problem = (
            f"{path} holds {digest.rows} rows where campaign.json records {want}: rows "
            "were deleted; use another --out"
        )
    if not versioned:
        # Rows from before the digest: re-derived, but their deletion cannot be ruled out.
        digest.unverified_rows = digest.rows
        if digest.rows:
            digest.checkpoints.append([digest.rows, digest.hexdigest()])
    return pos, digest, problem


class RowChecks:
    """What each row on disk is held to, re-derived (see the module docstring).

    Parameters
    ----------
    strategy : plan or world
        Its ``sigma``, ``norm`` and ``part.radius``; its pose space from its kind.
    space : PoseSpace
    seed : int
        The campaign's seed.
    pose : str
        ``"uniform"``: true poses re-derived from the seeds; else only errors and flags.
    flags : callable
        The world's verdict on a block (``ratio``, ``violation``).
    full_bound : float, optional
        The bound a trial that read every probe is held to (``gamma_certified`` of the
        rows with ``missing == 0``; a row that raised its own bound is refused).

    Examples
    --------
    >>> from planner import Part, plan
    >>> from sim.campaigns.rows import derived_flags
    >>> from sim.campaigns.trial import TrialRunner
    >>> from sim.physics.beams import NoiseModel
    >>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
    >>> runner = TrialRunner(s, NoiseModel(s.eps), engine="model")
    >>> block = runner.run_block([0, 1], spawned_generators(5, [0, 1]))
    >>> checks = RowChecks(s, runner.space, 5, "uniform", derived_flags, s.gamma_certified)
    >>> checks.first_bad(block, 0) is None
    True
    >>> block["x_true"][1] += 0.001
    >>> checks.first_bad(block, 0)
    (1, 'true pose is not the one its seed draws')
    """

    def __init__(
        self, strategy, space, seed: int, pose: str, flags, full_bound: float | None = None
    ) -> None:
        self.full_bound = full_bound
        self.strategy = strategy
        self.sigma = float(strategy.sigma)
        self.radius = float(strategy.part.radius)
        self.norm = strategy.norm
        self.space = space
        self.seed = int(seed)
        self.uniform = pose == "uniform"
        self.flags = flags
        # Over the planned coordinates: 0 on those a --dofs plan holds.
        self.weights = error_weights(strategy, space)
        self.names = space.coordinates

    def first_bad(self, block: TrialBlock, first_row: int) -> tuple[int, str] | None:
        """The first row of ``block`` (row ``first_row`` of the file's data) not what it
        re-derives to, and what differs; None when all are."""
        n = len(block)
        if n == 0:
            return None
        t = block["trial"]
        place = t != np.arange(first_row, first_row + n)
        true = np.column_stack([block[f"{c}_true"] for c in self.names])
        est = np.column_stack([block[f"{c}_est"] for c in self.names])
        checks = [
            (place, "is not in its place (row k is trial k): a row before it was deleted or moved")
        ]
        if self.uniform:
            rngs = spawned_generators(self.seed, t.tolist())
            drawn = plan_poses(rngs, self.strategy, self.space)
            off = ~np.isclose(true, drawn, rtol=1e-12, atol=1e-12 * self.radius).all(axis=1)
            checks.append((off, "true pose is not the one its seed draws"))
        with np.errstate(invalid="ignore"):
            error = norm_values((est - true) * self.weights, self.norm)
        bad_error = ~np.isclose(block["error"], error, rtol=1e-12, atol=0.0, equal_nan=True)
        checks.append((bad_error, "error is not what its pose columns give"))
        if self.full_bound is not None:
            full = block["missing"] == 0
            wrong = ~np.isclose(block["gamma_certified"], self.full_bound, rtol=1e-12, atol=0.0)
            checks.append(
                (
                    full & wrong,
                    "gamma_certified is not the plan's bound for a trial that read every probe",
                )
            )
        ratio, violation = self.flags(block)
        checks.append(
            (block["violation"] != violation, "violation flag disagrees with error/gamma_certified")
        )
        bad_ratio = ~np.isclose(block["ratio"], ratio, rtol=1e-12, atol=0.0, equal_nan=True)
        checks.append((bad_ratio, "ratio disagrees with error/gamma"))
        bad = np.zeros(n, bool)
        for mask, _ in checks:
            bad |= mask
        if not bad.any():
            return None
        i = int(np.argmax(bad))
        return i, next(what for mask, what in checks if mask[i])


def simulate_kill(out: str | Path, nbytes: int) -> None:
    """Leave ``out`` as a campaign killed when ``trials.csv`` held ``nbytes`` bytes.

    The file is cut there and ``campaign.json`` rewound to the last checkpoint the cut
    covers: what a kill -9 at that byte leaves, since rows reach the file before the
    record that covers them (tests cut a finished campaign to check resumption).

    Examples
    --------
    >>> import tempfile
    >>> from planner import Part, plan
    >>> from sim.campaigns.campaign import run_campaign
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> out = Path(tempfile.mkdtemp())
    >>> _ = run_campaign(s, 6, out, seed=1, progress=False, chunk=2)
    >>> simulate_kill(out, (out / "trials.csv").stat().st_size - 5)
    >>> json.loads((out / "campaign.json").read_text())["rows"]
    4
    >>> run_campaign(s, 6, out, seed=1, progress=False)["trials"]
    6
    """
    out = Path(out)
    csv_path, json_path = out / "trials.csv", out / "campaign.json"
    text = csv_path.read_bytes()[:nbytes]
    csv_path.write_bytes(text)
    lines = text.split(b"\n")
    rows = max(0, len(lines) - 2)  # complete data rows (header and a torn tail excluded)
    record = json.loads(json_path.read_text())
    marks = [c for c in record.get("checkpoints", []) if c[0] <= rows]
    record["rows"], record["digest"] = (marks[-1][0], marks[-1][1]) if marks else (0, _EMPTY)
    record["checkpoints"] = marks
    json_path.write_text(json.dumps(record, indent=1) + "\n")


_EMPTY = hashlib.sha256().hexdigest()
