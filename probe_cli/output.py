"""Writing results: JSON to a file or stdout, and the plan table."""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import TextIO

from planner.kinds import PLANAR, kind_of
from planner.planar.strategy import Strategy
from probe_cli.errors import CliError

__all__ = [
    "write_text",
    "report_stream",
    "plan_table",
    "plan_notes",
    "held_row",
    "note_lines",
    "strict_json",
    "method_label",
    "length_decimals",
    "check_outputs_spare_inputs",
    "check_output_paths",
]


def report_stream(json_dest: str | None) -> TextIO:
    """Where human-readable output goes: stderr when the JSON goes to stdout.

    Parameters
    ----------
    json_dest : str or None
        The ``--json`` destination: a path, ``-`` for stdout, or None.

    Returns
    -------
    file object
        ``sys.stderr`` for ``-`` (so ``--json - | jq`` reads JSON only), else
        ``sys.stdout``.

    Examples
    --------
    >>> import sys
    >>> report_stream("-") is sys.stderr, report_stream("plan.json") is sys.stdout
    (True, True)
    >>> report_stream(None) is sys.stdout
    True
    """
    return sys.stderr if json_dest == "-" else sys.stdout


def write_text(text: str, dest: str | None) -> None:
    """Write ``text`` (plus a newline) to ``dest``: a path, ``-`` for stdout, or None.

    Parameters
    ----------
    text : str
    dest : str or None
        A path (its directories are created), ``-`` for stdout, or None to write
        nothing.

    Raises
    ------
    CliError
        The file cannot be written (one line naming it and why).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> write_text('{"a": 1}', "-")
    {"a": 1}
    >>> write_text("ignored", None)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp, "out", "plan.json")
    ...     write_text("{}", str(path))
    ...     path.read_text().splitlines()
    ['{}']
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_text("{}", tmp)  # a directory, not a file
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: cannot write ...: Is a directory
    """
    if dest is None:
        return
    if dest == "-":
        sys.stdout.write(text + "\n")
        return
    path = Path(dest)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n", encoding="utf-8")
    except OSError as exc:
        raise CliError(f"cannot write {dest}: {exc.strerror}") from None


#: Options naming a file a command writes, and those naming a file it reads.
_OUTPUTS = ("json", "dxf", "plot")
_INPUTS = ("part", "plan")


def check_output_paths(args) -> None:
    """Check every output path before any work, and name the file a plot really gets.

    A missing folder was reported only after the whole plan had run, a directory given
    as ``--plot`` was written beside it as ``DIR.png``, and ``--plot noext`` wrote
    ``noext.png`` while saying ``noext`` (found by a new user's review). A plot path
    without a suffix gets ``.png`` here, so what is said is what is written.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line; options it lacks are skipped. ``args.plot`` may be
        rewritten to the file the plot will be.

    Raises
    ------
    CliError
        One line: the option names a directory, or a file in a folder that does not
        exist; ``--out`` names a file.

    Examples
    --------
    >>> import argparse, tempfile
    >>> d = tempfile.mkdtemp()
    >>> args = argparse.Namespace(plot=d + "/noext", json="-")
    >>> check_output_paths(args)
    >>> args.plot.endswith("/noext.png")
    True
    >>> check_output_paths(argparse.Namespace(plot=d))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --plot ... is a directory: give a file name
    >>> check_output_paths(argparse.Namespace(json=d + "/no/such/p.json"))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --json .../no/such/p.json: there is no folder .../no/such
    """
    for option in _OUTPUTS:
        dest = getattr(args, option, None)
        if not isinstance(dest, str) or dest == "-":
            continue
        path = Path(dest)
        if path.is_dir():
            raise CliError(f"--{option} {dest} is a directory: give a file name")
        if not path.parent.is_dir():
            raise CliError(f"--{option} {dest}: there is no folder {path.parent}")
        if option == "plot" and not path.suffix:
            args.plot = str(path.with_suffix(".png"))  # what matplotlib writes
    out = getattr(args, "out", None)
    if isinstance(out, str) and Path(out).exists() and not Path(out).is_dir():
        raise CliError(f"--out {out} is a file: give a folder for the run's files")


def check_outputs_spare_inputs(args) -> None:
    """Refuse an output file that is one of the command's input files.

    ``probe plan part.json --json part.json`` replaced the part with its plan, and
    ``--dxf`` onto the drawing replaced the drawing (found by review; a data loss with
    exit 0). Paths are compared as files (:func:`os.path.samefile`), so another
    spelling of the same file is caught too.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line; options it lacks are skipped.

    Raises
    ------
    CliError
        One line naming the option and the input it would overwrite.

    Examples
    --------
    >>> import argparse, os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     part = os.path.join(tmp, "sq.json")
    ...     _ = open(part, "w").write("{}")
    ...     check_outputs_spare_inputs(argparse.Namespace(part=part, json="-"))
    ...     again = os.path.join(tmp, ".", "sq.json")
    ...     check_outputs_spare_inputs(argparse.Namespace(part=part, json=again))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --json .../sq.json is the part file itself: it would be overwritten
    """
    inputs = []
    for name in _INPUTS:
        value = getattr(args, name, None)
        if isinstance(value, str) and os.path.isfile(value):
            inputs.append((name, value))
    for option in _OUTPUTS:
        dest = getattr(args, option, None)
        if not isinstance(dest, str) or dest == "-" or not os.path.exists(dest):
            continue
        for name, value in inputs:
            try:
                same = os.path.samefile(dest, value)
            except OSError:
                continue
            if same:
                raise CliError(
                    f"--{option} {dest} is the {name} file itself: it would be overwritten"
                )


def _pt(v, decimals: int = 4) -> str:
    return "(" + ", ".join(f"{float(c):.{decimals}f}" for c in v) + ")"


def length_decimals(radius: float) -> int:
    """Decimals that print a length of a part of radius R to about 1e-5 R.

    Fixed decimals printed a metre mesh's probe starts to the millimetre (issue 24);
    a millimetre part keeps the 4 decimals it always had.

    Examples
    --------
    >>> length_decimals(25.0), length_decimals(0.05), length_decimals(2500.0)
    (4, 7, 2)
    """
    if not (math.isfinite(radius) and radius > 0):
        return 4
    return max(0, 5 - math.floor(math.log10(radius)))


def _over(s: Strategy) -> str:
    if len(s.dofs) == s.POSE.dim:  # every coordinate planned: nothing to say
        return ""
    return " over " + ", ".join(s.DOF_NAMES[d] for d in s.dofs)


def held_row(s) -> list[tuple[str, str]]:
    """The ``held`` row of a ``--dofs`` plan's table (none for a plan of every coordinate):
    which coordinates the bound does not estimate, and how it holds them.

    Examples
    --------
    >>> from planner import Part, plan
    >>> held_row(plan(Part.builtin("l-bracket"), dofs="xy"))
    [('held', 'theta: assumed known (the bound is for theta at nominal)')]
    >>> held_row(plan(Part.builtin("l-bracket")))
    []
    """
    held = tuple(getattr(s, "held", ()))
    if not held:
        return []
    names = ", ".join(s.DOF_NAMES[j] for j in held)
    if s.held_as == "unobservable":
        return [
            ("held", f"{names}: not observable (no reading moves with it; bound holds for any)")
        ]
    return [("held", f"{names}: assumed known (the bound is for {names} at nominal)")]


def plan_notes(s) -> list[str]:
    """The notes of a plan (planar or spatial) a text report prints.

    What reading the part ignored or assumed, and how the solver ran, but not the
    certificate's own when the report's ``certified`` row already says it, nor
    ``auto``'s per-method bookkeeping ("auto: bg gave cost 3 in 0.0037 s": in the JSON,
    noise in a report).

    Parameters
    ----------
    s : Strategy or SpatialStrategy

    Returns
    -------
    list of str

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part([[0, 0], [10, 0], [10, 10], [5, 5], [0, 10]]), method="greedy")
    >>> s.notes[-1].startswith("certified"), plan_notes(s) == s.notes[:-1]
    (True, True)
    >>> any(n.startswith("auto: ") for n in plan(Part.builtin("t-slot")).notes)
    True
    >>> plan_notes(plan(Part.builtin("t-slot")))
    ['exact proved optimal the cover bg found']
    """
    shown = s.certified or kind_of(s) is PLANAR  # the planar table prints either note
    return [
        str(n)
        for n in s.notes
        if not (shown and n == s.certificate.note) and not str(n).startswith("auto: ")
    ]


def method_label(s) -> str:
    """The method a plan's report names: ``auto (bg)`` when auto returned bg's cover.

    ``auto`` runs bg, greedy and (when small enough) exact and keeps the best; the plan
    records the winner's name. Named alone, ``--method bg`` giving another count looked
    like a contradiction (issue 24).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> method_label(SimpleNamespace(method="bg", notes=["auto: bg gave cost 3 in 0.04 s"]))
    'auto (bg)'
    >>> method_label(SimpleNamespace(method="greedy", notes=[]))
    'greedy'
    """
    ran_auto = any(str(n).startswith("auto: ") for n in getattr(s, "notes", ()) or ())
    return f"auto ({s.method})" if ran_auto else str(s.method)


def strict_json(value):
    """``value`` with every non-finite float as None: strict JSON (RFC 8259 has no inf).

    An infinite Gamma (a layout or selection that leaves the pose unbounded) is written
    as ``null``; the tables print it as ``inf``.

    Examples
    --------
    >>> strict_json({"gamma": float("inf"), "rows": [1.5, float("nan")], "ok": True})
    {'gamma': None, 'rows': [1.5, None], 'ok': True}
    """
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def note_lines(notes) -> list[str]:
    """One ``note  TEXT`` line per note, for the end of a text report.

    Parameters
    ----------
    notes : iterable of str

    Returns
    -------
    list of str
        Empty without notes; else a blank line (the report's tables end there), then
        the notes.

    Examples
    --------
    >>> note_lines(["1 hole(s) ignored"])
    ['', 'note  1 hole(s) ignored']
    >>> note_lines([])
    []
    >>> note_lines(["layouts 'B' hold geometry too: layout=NAME reads another"])[1]
    "note  layouts 'B' hold geometry too: --layout NAME reads another"
    """
    lines = [f"note  {_as_flags(n)}" for n in notes]
    return ["", *lines] if lines else []


#: Reading options a part's notes name by parameter (``layout=NAME``), as flags here.
_NOTE_FLAGS = {"layout=NAME": "--layout NAME", "loop=N": "--loop N"}


def _as_flags(note: str) -> str:
    """A note's library parameter spelt as this command line's option."""
    for parameter, flag in _NOTE_FLAGS.items():
        note = note.replace(parameter, flag)
    return note


def plan_table(s: Strategy) -> str:
    """The summary table ``probe plan`` prints, then the plan's notes (:func:`plan_notes`).

    The notes come after the probe table, so the table keeps its fixed format; they say
    what a plan cannot show, above all what reading the part lost or assumed (holes and
    other loops ignored, units assumed, a fallback reader).

    Examples
    --------
    >>> from planner import Part, plan
    >>> text = plan_table(plan(Part.builtin("rectangle"), method="greedy"))
    >>> print(text.splitlines()[0])
            part  rectangle (4 edges, R = 23.58 mm)
    >>> p = Part.resolve("triangle").converted("in")
    >>> print(plan_table(plan(p, 0.02, 0.001, method="greedy")).splitlines()[-1])
    note  converted from mm to in (x 0.03937007874)
    """
    units = s.part.units
    lb = "-" if s.lower_bound is None else str(s.lower_bound)
    rows = [
        ("part", f"{s.part.name} ({s.part.n_edges} edges, R = {s.part.radius:.4g} {units})"),
        ("sigma, eps", f"{s.sigma:.6g} {units}, {s.eps:.6g} {units} ({s.norm}-norm)"),
        ("probes", f"{s.count} of {s.n_candidates} candidates"),
        ("Gamma", f"{s.gamma:.6g} {units}" + _over(s)),
        ("Gamma_all", f"{s.gamma_all:.6g} {units}"),
    ]
    if s.certified:
        ratio = s.gamma_certified / s.gamma
        rows.append(("certified", f"{s.gamma_certified:.6g} {units} ({ratio:.4f} Gamma)"))
    else:
        rows.append(("certified", s.certificate.note))
    rows += held_row(s)
    rows += [
        ("count", str(s.count)),
        ("lower bound", lb),
        ("method", method_label(s)),
        ("time", f"{s.elapsed_s:.3f} s"),
    ]
    lines = [f"{k:>12}  {v}" for k, v in rows]
    lines.append("")
    lines.append(
        f"{'#':>3} {'edge':>5} {'feature':>11} {'start':>22} {'direction':>18} {'contact':>22}"
    )
    places = length_decimals(s.part.radius)  # lengths to ~1e-5 R, in any unit
    for i, p in enumerate(s.probes):
        k = p.feature if p.feature >= 0 else int(s.part.edge_feature[p.edge])
        feat = f"{s.part.boundary[k].kind} {k}"
        lines.append(
            f"{i:>3} {p.edge:>5} {feat:>11} {_pt(p.start, places):>22} {_pt(p.direction):>18} "
            f"{_pt(p.contact, places):>22}"
        )
    return "\n".join(lines + note_lines(plan_notes(s)))
