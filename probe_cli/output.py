"""Writing results: JSON to a file or stdout, and the plan table."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

from planner.strategy import Strategy
from probe_cli.errors import CliError

__all__ = ["write_text", "report_stream", "plan_table"]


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


def _pt(v) -> str:
    return "(" + ", ".join(f"{float(c):.4f}" for c in v) + ")"


def _over(s: Strategy) -> str:
    if len(s.dofs) == 3:
        return ""
    return " over " + ", ".join(("x", "y", "theta")[d] for d in s.dofs)


def plan_table(s: Strategy) -> str:
    """The summary table ``probe plan`` prints.

    Examples
    --------
    >>> from planner import Part, plan
    >>> print(plan_table(plan(Part.builtin("rectangle"))).splitlines()[0])
            part  rectangle (4 edges, R = 23.58 mm)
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
    rows += [
        ("count", str(s.count)),
        ("lower bound", lb),
        ("method", s.method),
        ("time", f"{s.elapsed_s:.3f} s"),
    ]
    lines = [f"{k:>12}  {v}" for k, v in rows]
    lines.append("")
    lines.append(
        f"{'#':>3} {'edge':>5} {'feature':>11} {'start':>22} {'direction':>18} {'contact':>22}"
    )
    for i, p in enumerate(s.probes):
        k = p.feature if p.feature >= 0 else int(s.part.edge_feature[p.edge])
        feat = f"{s.part.boundary[k].kind} {k}"
        lines.append(
            f"{i:>3} {p.edge:>5} {feat:>11} {_pt(p.start):>22} {_pt(p.direction):>18} "
            f"{_pt(p.contact):>22}"
        )
    return "\n".join(lines)
