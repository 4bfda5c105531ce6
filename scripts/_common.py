"""Helpers shared by the benchmark scripts: tables, JSON output, timing."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

__all__ = ["timed", "print_table", "write_json"]


def timed(fn, *args, **kwargs):
    """(result, seconds) of one call."""
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def print_table(rows: list[dict], columns: list[str]) -> None:
    """Print rows as an aligned text table."""

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return "-" if v is None else str(v)

    widths = {c: max(len(c), *(len(fmt(r.get(c))) for r in rows)) for c in columns}
    print("  ".join(c.rjust(widths[c]) for c in columns))
    for r in rows:
        print("  ".join(fmt(r.get(c)).rjust(widths[c]) for c in columns))


def write_json(path: str | Path, payload: dict) -> None:
    """Write results with the machine they were measured on."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "machine": {
            "python": platform.python_version(),
            "cpu": platform.processor(),
            "cores": os.cpu_count(),
            # Load when the results were written: other work on the machine slows every
            # timing; ratios measured side by side are what to compare across runs.
            "load_average": list(os.getloadavg()),
        },
        **payload,
    }
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(payload, indent=1) + "\n")
    tmp.replace(path)  # atomic: an interrupted run leaves the last complete file
