"""The validation campaign every kind of plan runs, its summary table and exit code.

Shared by ``probe validate`` (planar, spatial and conveyor plans alike) and ``probe
demo``: :func:`validate` runs :func:`sim.campaigns.campaign.run_campaign` into a directory and
draws its plots, :func:`exit_code` turns the summary into the exit code
(:mod:`probe_cli.errors`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from probe_cli.errors import (
    EXIT_OK,
    EXIT_UNCERTIFIED,
    EXIT_UNCHECKED,
    EXIT_VIOLATION,
    raise_if_interrupted,
)
from sim.campaigns.campaign import plot_campaign, read_trials, run_campaign
from sim.physics.beams import NoiseModel

__all__ = ["validate", "summary_table", "exit_code"]


def validate(
    s,
    out: Path,
    trials: int,
    seed: int = 0,
    noise: str = "uniform",
    bias: float = 0.0,
    dropout: float = 0.0,
    pose: str = "uniform",
    mode: str = "swept",
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
) -> dict:
    """Run the campaign for ``s`` (planar or spatial, or a conveyor's
    :class:`sim.physics.conveyor.ConveyorWorld`, with ``mode="scan"``) into ``out``, draw its
    plots; returns the summary.

    Examples
    --------
    Four trials of the triangle's plan (most of the time goes to the figures):

    >>> import tempfile
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> out = Path(tempfile.mkdtemp())
    >>> summary = validate(s, out, 4, seed=2)
    >>> summary["trials"], summary["violations"], summary["certified"], exit_code(summary)
    (4, 0, True, 0)
    >>> sorted(p.name for p in out.glob("*.json")), (out / "plan.png").exists()
    (['campaign.json', 'plan.json', 'summary.json'], True)
    """
    raise_if_interrupted()  # one that the imports swallowed: see there
    summary = run_campaign(
        s,
        trials,
        out,
        seed,
        NoiseModel(s.eps, noise, bias, dropout),
        mode,
        workers=workers,
        progress=sys.stderr.isatty(),
        executor=executor,
        address=address,
        pose=pose,
    )
    s.plot(out / "plan.png")
    plot_campaign(read_trials(out / "trials.csv", limit=trials), summary, out, strategy=s)
    return summary


_TABLE_KEYS = (
    "part",
    "probes",
    "held_note",
    "gamma",
    "gamma_certified",
    "trials",
    "violations",
    "outside_noise_model",
    "inconsistent",
    "unbounded",
    "max_ratio",
    "max_certified_ratio",
    "max_bound_ratio",
    "median_ratio",
    "p99_ratio",
    "trials_per_s",
    "ratio_note",
    "tessellation_note",
)


#: The summary's lengths (in the part's units); the ratios are pure numbers.
_LENGTH_KEYS = ("gamma", "gamma_certified")


def summary_table(summary: dict, units: str = "") -> str:
    """The validation summary as aligned ``key  value`` lines (keys it has).

    Floats are shown to 4 significant digits and None as ``none``, lengths with
    ``units``; ``max_bound_ratio`` is left out of a certified plan's table (it is then
    ``max_certified_ratio``), and ``ratio_note`` where the ratios have values.

    Examples
    --------
    >>> summary = {"part": "triangle", "probes": 5, "gamma": 0.0671531, "trials": 100,
    ...            "violations": 0, "max_ratio": 0.29961, "max_certified_ratio": 0.2958,
    ...            "max_bound_ratio": 0.2958, "certified": True, "trials_per_s": None}
    >>> print(summary_table(summary, "mm"))
                    part  triangle
                  probes  5
                   gamma  0.06715 mm
                  trials  100
              violations  0
               max_ratio  0.2996
     max_certified_ratio  0.2958
            trials_per_s  none
    """
    lines = []
    for k in _TABLE_KEYS:
        if k not in summary or (k == "max_bound_ratio" and summary.get("certified")):
            continue
        if k == "ratio_note" and summary[k] is None:
            continue
        v = summary[k]
        text = "none" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
        if units and k in _LENGTH_KEYS and v is not None:
            text += f" {units}"
        lines.append(f"{k:>20}  {text}")
    if summary.get("unverified_rows"):
        # A campaign.json from before digests (sim.campaigns.integrity): said, not hidden.
        lines.append(
            f"{'unverified_rows':>20}  {summary['unverified_rows']} (re-derived from their "
            "seeds, but written before campaign.json kept a digest: a deleted row cannot "
            "be ruled out)"
        )
    return "\n".join(lines)


def exit_code(summary: dict) -> int:
    """0 all within the certified bound, 1 a violation, 3 no finite certificate, 4 no
    trial checked.

    A trial that read fewer probes than the pose has coordinates is held to no bound
    (``unbounded``): the others' verdict stands (0 or 1), but a campaign of such trials
    alone checked nothing and is no pass (:data:`probe_cli.errors.EXIT_UNCHECKED`). A plan
    without a certificate says so first (3), whatever its trials read.

    Examples
    --------
    >>> exit_code({"violations": 0, "certified": True})
    0
    >>> exit_code({"violations": 2, "certified": True}), exit_code({"violations": 2})
    (1, 1)
    >>> exit_code({"violations": 0, "certified": False})  # held to Gamma, and no violation
    3
    >>> ok = {"violations": 0, "certified": True, "trials": 200}
    >>> exit_code({**ok, "unbounded": 199}), exit_code({**ok, "unbounded": 200})
    (0, 4)
    """
    if summary["violations"]:
        return EXIT_VIOLATION
    if summary.get("certified") is False:
        return EXIT_UNCERTIFIED
    if summary.get("trials") and summary.get("unbounded") == summary["trials"]:
        return EXIT_UNCHECKED
    return EXIT_OK
