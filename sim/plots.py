"""Campaign plots, drawn with matplotlib's object API (no pyplot state, nothing left open).

Examples
--------
>>> fig, ax = new_figure((3.0, 2.0))
>>> type(fig).__name__, len(fig.axes)
('Figure', 1)
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "new_figure",
    "plot_campaign",
    "plot_grid",
    "scatter_subset",
    "PART_COLORS",
    "MAX_SCATTER",
]

#: At most this many trials are drawn in the errors-in-S scatter.
MAX_SCATTER = 20_000
#: Colours cycled over parts.
PART_COLORS = ("#d1495b", "#00798c", "#edae49", "#30638e", "#66a182", "#8d5a97")


def new_figure(figsize: tuple[float, float] = (6.5, 4.0)):
    """A figure and its axes, not registered with pyplot (so nothing needs closing)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=110)
    return fig, fig.subplots()


def _columns(rows, names: Sequence[str]) -> dict[str, np.ndarray]:
    """Columns of trial rows: a :class:`sim.records.TrialRows` (or anything with a
    ``block``) gives its arrays directly, a list of dicts is gathered."""
    block = getattr(rows, "block", None)
    if block is not None:
        return {k: np.asarray(block[k]) for k in names}
    return {k: np.array([r[k] for r in rows], float) for k in names}


def scatter_subset(ratio: np.ndarray, most: int = MAX_SCATTER) -> np.ndarray:
    """Indices of at most ``most`` trials to draw: evenly spaced, plus the worst ratios.

    A scatter of every trial costs time and memory in proportion to the campaign; the
    largest ratios (the trials that approach the bound) are always kept.

    Examples
    --------
    >>> scatter_subset(np.array([0.1, 0.9, 0.2, 0.3, 0.8]), most=3).tolist()  # worst: 1
    [0, 1, 4]
    >>> scatter_subset(np.arange(3.0)).tolist()
    [0, 1, 2]
    """
    n = len(ratio)
    if n <= most:
        return np.arange(n)
    keyed = np.where(np.isnan(ratio), np.inf, ratio)  # NaN: no estimate, always shown
    worst = np.argsort(-keyed, kind="stable")[: most // 2]
    spread = np.linspace(0, n - 1, most - len(worst)).round().astype(int)
    return np.unique(np.concatenate([worst, spread]))[:most]


def plot_campaign(rows, summary: dict, out_dir: str | Path, strategy=None) -> list[Path]:
    """Histogram of error / Gamma with both bounds, and the trial errors inside S.

    Only the trials the summary covers (trial < ``summary["trials"]``) are drawn.
    Writes ``ratio_hist.png`` (every trial) and, given the ``strategy``,
    ``error_in_s.png`` (the errors in weighted displacement space, over the projections
    of S, with the witness marked; at most :data:`MAX_SCATTER` trials, the worst
    ratios among them, see :func:`scatter_subset`) into ``out_dir``.

    Parameters
    ----------
    rows : sequence of dict, or TrialRows
        Trial rows (:func:`sim.records.read_trials`); columns are read directly when
        the rows hold them.
    """
    from planner.plot_polytope import plot_errors_in_polytope

    out = Path(out_dir)
    names = ("trial", "ratio", "x_est", "y_est", "theta_est", "x_true", "y_true", "theta_true")
    cols = _columns(rows, names) if len(rows) else {k: np.zeros(0) for k in names}
    keep = cols["trial"] < summary["trials"]
    cols = {k: v[keep] for k, v in cols.items()}
    ratio = cols["ratio"].astype(float)
    paths = [out / "ratio_hist.png"]
    fig, ax = new_figure((6.5, 4.0))
    ax.hist(ratio[np.isfinite(ratio)], bins=60, color="#30638e")
    ax.axvline(1.0, color="#edae49", lw=2, label="error = Gamma (first order)")
    certified = summary.get("gamma_certified")
    if certified is not None and summary.get("gamma"):
        ax.axvline(certified / summary["gamma"], color="#d1495b", lw=2, label="certified bound")
    ax.set_xlabel("error / Gamma")
    ax.set_ylabel("trials")
    ax.set_title(
        f"{summary['part']}: {summary['trials']} trials, {summary['violations']} violations",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    fig.savefig(paths[0], bbox_inches="tight")
    if strategy is not None and len(ratio):
        R = strategy.part.radius
        pick = scatter_subset(ratio)
        est = np.stack([cols[f"{k}_est"][pick] for k in ("x", "y", "theta")], axis=1)
        true = np.stack([cols[f"{k}_true"][pick] for k in ("x", "y", "theta")], axis=1)
        errors = (est.astype(float) - true) * np.array([1.0, 1.0, R])
        paths.append(out / "error_in_s.png")
        plot_errors_in_polytope(strategy, errors, paths[-1], witness=strategy.witness())
    return paths


def plot_grid(out: str | Path, cells: Sequence[dict], trials: dict[str, tuple]) -> Path:
    """Error against Gamma for every trial of every grid cell, coloured by part.

    Parameters
    ----------
    out : str or Path
        Where ``error_vs_gamma_all.png`` goes.
    cells : sequence of dict
        Grid rows with ``cell``, ``part``, ``trials`` and ``violations``.
    trials : dict
        ``cell -> (gamma, error)`` arrays of its trials.
    """
    out = Path(out)
    fig, ax = new_figure((6.5, 5.0))
    parts = sorted({r["part"] for r in cells})
    colors = {p: PART_COLORS[i % len(PART_COLORS)] for i, p in enumerate(parts)}
    top = 0.0
    for r in cells:
        g, e = trials[r["cell"]]
        ax.scatter(g, e, s=3, alpha=0.35, color=colors[r["part"]])
        finite = g[np.isfinite(g)]
        if finite.size:
            top = max(top, float(finite.max()))
    for p in parts:
        ax.scatter([], [], s=12, color=colors[p], label=p)
    ax.plot([0, top * 1.05], [0, top * 1.05], color="#33404f", lw=1.5, label="error = Gamma")
    ax.set_xlabel("Gamma at the estimate")
    ax.set_ylabel("pose error (weighted metric)")
    total = sum(r["trials"] for r in cells)
    bad = sum(r["violations"] for r in cells)
    ax.set_title(f"{len(cells)} campaigns, {total} trials, {bad} violations", fontsize=9)
    ax.legend(fontsize=7, markerscale=1.5)
    path = out / "error_vs_gamma_all.png"
    fig.savefig(path, bbox_inches="tight")
    return path
