"""Plan files on the command line: read with the library, refusals phrased with flags."""

from __future__ import annotations

from pathlib import Path

from planner.errors import PlanKindError
from planner.kinds import PLANAR, SPATIAL, load_plan
from probe_cli.errors import CliError

__all__ = ["read_probe_plan"]


def read_probe_plan(path: str | Path):
    """A planar or spatial plan file; a conveyor layout is refused with the flag that reads it.

    Examples
    --------
    >>> import tempfile
    >>> from planner import Part
    >>> from planner.conveyor.io import save_conveyor_plan
    >>> from planner.conveyor.plan import plan_conveyor
    >>> layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    >>> path = Path(tempfile.mkdtemp()) / "belt.json"
    >>> save_conveyor_plan(layout, path)
    >>> read_probe_plan(path)
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: .../belt.json: a conveyor layout (schema probe-plan-conveyor/1): \
only 'probe validate --conveyor 30 --plan .../belt.json' reads a stored layout
    """
    try:
        return load_plan(Path(path), kinds=(PLANAR, SPATIAL))
    except PlanKindError as exc:
        belt = exc.details.get("direction_deg")
        angle = f"{belt:g}" if isinstance(belt, int | float) else "DEG"
        # Only validate reads a stored layout (plan and compare plan one afresh), so the
        # advice names that command whichever one was run (found by review).
        raise CliError(
            f"{path}: a conveyor layout (schema {exc.schema}): only "
            f"'probe validate --conveyor {angle} --plan {path}' reads a stored layout"
        ) from None
