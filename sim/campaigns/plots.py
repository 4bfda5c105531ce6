"""Campaign plots, drawn with matplotlib's object API (no pyplot state, nothing left open).

Examples
--------
>>> fig, ax = new_figure((3.0, 2.0))
>>> type(fig).__name__, len(fig.axes)
('Figure', 1)
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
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
    """A figure and its axes, not registered with pyplot (so nothing needs closing).

    Parameters
    ----------
    figsize : (float, float)
        Width and height in inches (drawn at 110 dpi).

    Returns
    -------
    fig : matplotlib.figure.Figure
    ax : matplotlib.axes.Axes

    Examples
    --------
    >>> fig, ax = new_figure((4.0, 3.0))
    >>> fig.get_size_inches().tolist(), float(fig.dpi), ax in fig.axes
    ([4.0, 3.0], 110.0, True)
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=110)
    return fig, fig.subplots()


_PLOT_COLUMNS = ("trial", "ratio", "x_est", "y_est", "theta_est", "x_true", "y_true", "theta_true")
_HIST_BINS = 60


def _column_blocks(rows) -> Iterator[dict[str, np.ndarray]]:
    """The plotted columns of trial rows, block by block: streamed from a file's
    :class:`sim.campaigns.records.TrialRows`, whole from a block, gathered from a list of dicts."""
    # Spatial rows have no theta: the histogram needs the trial and ratio columns only.
    if hasattr(rows, "blocks"):
        for b in rows.blocks():
            yield {k: np.asarray(b[k]) for k in _PLOT_COLUMNS if k in b.columns}
    elif len(rows):
        yield {k: np.array([r[k] for r in rows], float) for k in _PLOT_COLUMNS if k in rows[0]}


def scatter_subset(ratio: np.ndarray, most: int = MAX_SCATTER) -> np.ndarray:
    """Indices of at most ``most`` trials to draw: evenly spaced, plus the worst ratios.

    A scatter of every trial costs time and memory in proportion to the campaign; the
    largest ratios (the trials that approach the bound) are always kept, and trials
    without a ratio (no estimate) count as the worst.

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
    keyed = np.where(np.isnan(ratio), np.inf, ratio)
    worst = np.argsort(-keyed, kind="stable")[: most // 2]
    spread = np.linspace(0, n - 1, most - len(worst)).round().astype(int)
    return np.unique(np.concatenate([worst, spread]))[:most]


class _Picked:
    """The scatter's trials, gathered in one pass: evenly spaced trial numbers, and the
    worst ratios so far (a bounded set, merged block by block)."""

    def __init__(self, trials: int, most: int) -> None:
        self.most = most
        self.worst = most // 2
        self.spread = np.unique(np.linspace(0, max(trials - 1, 0), most - self.worst).round())
        self.keep: dict[str, np.ndarray] = {k: np.zeros(0) for k in _PLOT_COLUMNS}
        self.spread_rows: list[dict[str, np.ndarray]] = []

    def add(self, cols: dict[str, np.ndarray]) -> None:
        hit = np.isin(cols["trial"], self.spread)
        self.spread_rows.append({k: v[hit] for k, v in cols.items()})
        both = {k: np.concatenate([self.keep[k], cols[k]]) for k in _PLOT_COLUMNS}
        key = np.where(np.isnan(both["ratio"]), np.inf, both["ratio"])
        top = np.argsort(-key, kind="stable")[: self.worst]
        self.keep = {k: v[top] for k, v in both.items()}

    def columns(self) -> dict[str, np.ndarray]:
        parts = [self.keep, *self.spread_rows]
        cols = {k: np.concatenate([p[k] for p in parts]) for k in _PLOT_COLUMNS}
        _, first = np.unique(cols["trial"], return_index=True)
        return {k: v[first] for k, v in cols.items()}


def plot_campaign(rows, summary: dict, out_dir: str | Path, strategy=None) -> list[Path]:
    """Histogram of error / Gamma with both bounds, and the trial errors inside S.

    Only the trials the summary covers (trial < ``summary["trials"]``) are drawn, in
    one pass over the rows, holding a bounded amount whatever their number: the
    histogram (every trial; 60 bins from 0 to the summary's ``max_ratio``) is counted
    block by block, and ``error_in_s.png`` (given the ``strategy``: the errors in
    weighted displacement space, over the projections of S, with the witness marked)
    draws at most :data:`MAX_SCATTER` trials, evenly spaced ones and the worst ratios.

    Parameters
    ----------
    rows : sequence of dict, or TrialRows
        Trial rows (:func:`sim.campaigns.records.read_trials` streams its file).
    summary : dict
        The campaign summary: ``trials``, ``max_ratio``, ``gamma``,
        ``gamma_certified``, ``part`` and ``violations`` are read.
    out_dir : str or Path
        An existing directory.
    strategy : Strategy, optional
        A planar plan: also draw ``error_in_s.png`` (rows then need the ``*_est`` and
        ``*_true`` pose columns).

    Returns
    -------
    list of Path
        The files written: ``ratio_hist.png``, then ``error_in_s.png`` if drawn.

    Examples
    --------
    Four trials (the last without an estimate), summarized without a strategy:

    >>> import tempfile
    >>> rows = [{"trial": i, "ratio": r} for i, r in enumerate([0.2, 0.5, 0.9, float("nan")])]
    >>> summary = {"trials": 4, "max_ratio": 0.9, "gamma": 0.07, "gamma_certified": 0.072,
    ...            "part": "rectangle", "violations": 0}
    >>> with tempfile.TemporaryDirectory() as out:
    ...     paths = plot_campaign(rows, summary, out)
    ...     [(p.name, p.stat().st_size > 0) for p in paths]
    [('ratio_hist.png', True)]
    """
    from planner.planar.plot_polytope import plot_errors_in_polytope

    out = Path(out_dir)
    n = int(summary["trials"])
    top = summary.get("max_ratio")
    edges = np.linspace(0.0, top if top else 1.0, _HIST_BINS + 1)
    counts = np.zeros(_HIST_BINS)
    picked = _Picked(n, MAX_SCATTER)
    # The errors inside S are drawn for planar plans (S of a spatial plan is 6-D).
    scatter = strategy is not None and getattr(strategy, "dim", 2) == 2
    seen = 0
    for cols in _column_blocks(rows):
        keep = cols["trial"] < n
        cols = {k: v[keep] for k, v in cols.items()}
        ratio = cols["ratio"].astype(float)
        counts += np.histogram(ratio[np.isfinite(ratio)], bins=edges)[0]
        if scatter:
            picked.add(cols)
        seen += len(ratio)
    paths = [out / "ratio_hist.png"]
    fig, ax = new_figure((6.5, 4.0))
    ax.hist(edges[:-1], bins=edges, weights=counts, color="#30638e")
    ax.axvline(1.0, color="#edae49", lw=2, label="error = Gamma (first order)")
    certified = summary.get("gamma_certified")
    if certified is not None and summary.get("gamma"):
        ax.axvline(certified / summary["gamma"], color="#d1495b", lw=2, label="certified bound")
    ax.set_xlabel("error / Gamma")
    ax.set_ylabel("trials")
    ax.set_title(f"{summary['part']}: {n} trials, {summary['violations']} violations", fontsize=9)
    ax.legend(fontsize=8)
    fig.savefig(paths[0], bbox_inches="tight")
    dofs = list(getattr(strategy, "dofs", range(3)))
    if scatter and seen and len(dofs) >= 2:  # one planned coordinate: no plane to draw
        cols = picked.columns()
        R = strategy.part.radius
        est = np.stack([cols[f"{k}_est"] for k in ("x", "y", "theta")], axis=1)
        true = np.stack([cols[f"{k}_true"] for k in ("x", "y", "theta")], axis=1)
        errors = ((est.astype(float) - true) * np.array([1.0, 1.0, R]))[:, dofs]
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

    Returns
    -------
    Path
        ``out / "error_vs_gamma_all.png"``.

    Examples
    --------
    >>> import tempfile
    >>> cells = [{"cell": "a", "part": "rectangle", "trials": 3, "violations": 0},
    ...          {"cell": "b", "part": "star", "trials": 2, "violations": 0}]
    >>> trials = {"a": (np.full(3, 0.07), np.array([0.01, 0.03, 0.02])),
    ...           "b": (np.array([0.05, np.inf]), np.array([0.01, 0.2]))}
    >>> with tempfile.TemporaryDirectory() as out:
    ...     path = plot_grid(out, cells, trials)
    ...     path.name, path.exists()
    ('error_vs_gamma_all.png', True)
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
    ax.set_xlabel("Gamma of the probes read")
    ax.set_ylabel("pose error (weighted metric)")
    total = sum(r["trials"] for r in cells)
    bad = sum(r["violations"] for r in cells)
    ax.set_title(f"{len(cells)} campaigns, {total} trials, {bad} violations", fontsize=9)
    ax.legend(fontsize=7, markerscale=1.5)
    path = out / "error_vs_gamma_all.png"
    fig.savefig(path, bbox_inches="tight")
    return path
