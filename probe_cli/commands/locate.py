"""``probe locate``: readings in, poses out, with their certified bounds.

``probe locate PLAN READINGS.csv [--out OUT.csv]`` reads a plan of any kind (planar,
spatial, a conveyor layout, or a global plan with a prior) and a readings file (a header
``r0, r1, ...``, one column per probe of the plan, one row per part seen: see
:mod:`probe_cli.readings`), runs :func:`planner.locate`, and writes one row per part:
the pose (the kind's coordinates: the displacement from nominal, rotate about the
centroid then translate, in the part's units), ``bound`` (the certified error bound of
the probes read), ``consistent``, ``identified``, ``hypotheses`` and, for catalogues,
``part``. Without ``--out`` the CSV goes to stdout, or a table when stdout is a terminal.

Exit codes: 0 every row identified (and so consistent); 1 some row is not; 2 bad input
(one line naming the file, and the row and column of a bad cell); 130 interrupted
(nothing written: ``--out`` is written through a temporary file renamed into place,
stdout in one write once every row is located).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path

from tqdm import tqdm

from planner.estimation.locate import Located, locate
from planner.kinds import load_plan
from probe_cli.errors import EXIT_OK, EXIT_VIOLATION, CliError, raise_if_interrupted
from probe_cli.parsing import new_parser
from probe_cli.readings import located_csv, located_table, read_readings

__all__ = ["NAME", "HELP", "DESCRIPTION", "KINDS", "build", "run"]

NAME = "locate"
HELP = "turn beam readings into poses with their certified bounds"
DESCRIPTION = (
    "Locate parts from beam readings: READINGS.csv has a header r0, r1, ... (one column per "
    "probe of PLAN, in its order) and a row per part seen; an empty cell or nan is a missing "
    "reading, inf a beam that saw nothing. Writes a row per part: the pose (displacement "
    "from nominal), its certified bound, consistent, identified, hypotheses. Exit 0 when "
    "every row is identified, 1 otherwise, 2 for bad input."
)
#: One parser: the plan file says its kind.
KINDS = (None,)
#: Rows located at once: memory stays bounded, and a bar shows progress on a terminal.
CHUNK_ROWS = 50_000


def build(kind: None = None) -> argparse.ArgumentParser:
    """The ``locate`` parser.

    Examples
    --------
    >>> args = build().parse_args(["plan.json", "readings.csv", "--out", "poses.csv"])
    >>> args.plan, args.readings, args.out_csv
    ('plan.json', 'readings.csv', 'poses.csv')
    """
    p = new_parser(NAME, kind, DESCRIPTION)
    p.add_argument("plan", metavar="PLAN", help="a plan file of any kind (probe plan --json)")
    p.add_argument("readings", metavar="READINGS.csv", help="one row of readings per part")
    # Not ``out``: that dest names a run's folder for the other commands' checks.
    p.add_argument(
        "--out",
        dest="out_csv",
        metavar="OUT.csv",
        help="write the CSV here; - for stdout (default: stdout, or a table on a terminal)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    """Locate every row of the readings file; see the module docstring.

    Returns
    -------
    int
        0 when every row is identified, 1 otherwise.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from planner import Part, plan
    >>> from planner.kinds import kind_of
    >>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)
    >>> d = Path(tempfile.mkdtemp())
    >>> s.save(d / "plan.json")
    >>> R = kind_of(s).reading_model(s).readings(np.array([[0.2, 0.1, 0.003], [0, 0, 0]]))
    >>> R[1, 0] += 1.0  # a bumped reading: no pose explains it
    >>> rows = "\\n".join(",".join(repr(v) for v in r) for r in R.tolist())
    >>> _ = (d / "r.csv").write_text("r0,r1,r2,r3\\n" + rows + "\\n")
    >>> run(argparse.Namespace(plan=str(d / "plan.json"), readings=str(d / "r.csv"),
    ...                        out_csv=None))
    x,y,theta,bound,consistent,identified,hypotheses
    0.2,0.1,0.003,0.0722434649542,True,True,1
    ...,...,...,0.0722434649542,False,False,0
    1
    """
    plan = load_plan(Path(args.plan))
    out = args.out_csv
    to_stdout = out in (None, "-")
    if not to_stdout:
        _check_out(out, (args.plan, args.readings))
    R = read_readings(args.readings, len(plan.probes))
    raise_if_interrupted()
    found = _locate_in_chunks(plan, R)
    parts = getattr(plan, "parts", None) is not None
    if out is None and sys.stdout.isatty():
        sys.stdout.write(located_table(found, parts) + "\n")
    else:
        text = located_csv(found, parts)
        if to_stdout:
            sys.stdout.write(text)
            sys.stdout.flush()
        else:
            _write_atomic(Path(out), text)
    return EXIT_OK if bool(found.identified.all()) else EXIT_VIOLATION


def _locate_in_chunks(plan, R) -> Located:
    """:func:`planner.locate` chunk by chunk (a row's result does not depend on its chunk),
    with a bar on stderr when it is a terminal and there is more than one chunk."""
    chunks = range(0, len(R), CHUNK_ROWS)
    show = len(chunks) > 1 and sys.stderr.isatty()
    with tqdm(total=len(R), unit="row", desc="locate", leave=False, disable=not show) as bar:
        found = []
        for lo in chunks:
            found.append(locate(plan, R[lo : lo + CHUNK_ROWS]))
            bar.update(len(found[-1]))
    return Located.concatenate(found)


def _check_out(out: str, inputs) -> None:
    """Refuse an --out that is a folder, in no folder, or one of the inputs (one line)."""
    path = Path(out)
    if path.is_dir():
        raise CliError(f"--out {out} is a directory: give a file name")
    if not path.parent.is_dir():
        raise CliError(f"--out {out}: there is no folder {path.parent}")
    for given in inputs:
        with contextlib.suppress(OSError):
            if path.exists() and os.path.samefile(path, given):
                raise CliError(f"--out {out} is the input {given} itself: it would be overwritten")


def _write_atomic(path: Path, text: str) -> None:
    """Write through ``path.tmp`` renamed into place: never half a file, even on Ctrl-C."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise CliError(f"cannot write {path}: {exc.strerror}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
