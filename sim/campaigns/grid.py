"""Multi-part Monte Carlo: a grid of parts x (sigma, eps, noise, method), one campaign each.

A YAML (or dict) configuration names the grid; every cell runs as its own resumable
campaign in ``OUT/<cell>/``, so an interrupted grid picks up where it stopped. The
grid writes ``campaigns.csv`` (one summary row per cell), ``grid.json`` and a plot of
error against Gamma across parts.

Example configuration::

    out: runs/mc
    seed: 0
    trials: 500
    workers: 2
    parts: [l-bracket, t-slot, star, "random:60:3"]
    sigma: [0.3, 0.5]
    eps: [0.025]
    noise: [uniform, gaussian]
    method: [auto]
    mode: swept
    pose: uniform
"""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import yaml

from planner.planar.part import Part
from planner.planar.strategy import plan
from sim.campaigns.campaign import run_campaign
from sim.campaigns.plots import plot_grid as _plot_grid
from sim.campaigns.records import read_block
from sim.defaults import EXECUTORS, POSE_MODES
from sim.errors import SimError
from sim.physics.beams import MODES, NOISE_KINDS, NoiseModel

__all__ = ["load_config", "run_grid", "plot_grid", "DEFAULTS"]

DEFAULTS = {
    "out": "runs/mc",
    "seed": 0,
    "trials": 500,
    "workers": 1,
    "parts": ["l-bracket"],
    "sigma": [0.5],
    "eps": [0.025],
    "noise": ["uniform"],
    "method": ["auto"],
    "mode": "swept",
    "pose": "uniform",
    "executor": "local",
    "address": None,
}
_LISTS = ("parts", "sigma", "eps", "noise", "method")


def load_config(source: str | Path | dict) -> dict:
    """Read and check a grid configuration (YAML file or dict), filling defaults.

    Parameters
    ----------
    source : str, Path or dict
        A YAML file's path, or the settings themselves.

    Returns
    -------
    dict
        Every key of :data:`DEFAULTS`, the list-valued ones as lists.

    Raises
    ------
    SimError
        Unknown keys, or values of the wrong kind, named in one line.

    Examples
    --------
    >>> cfg = load_config({"parts": "star", "sigma": [0.3, 0.5], "trials": 100})
    >>> cfg["parts"], cfg["sigma"], cfg["trials"], cfg["noise"]
    (['star'], [0.3, 0.5], 100, ['uniform'])
    >>> load_config({"trails": 100})
    Traceback (most recent call last):
    ...
    sim.errors.SimError: unknown setting(s) trails; known: out, seed, trials, ...
    >>> load_config({"noise": "pink"})
    Traceback (most recent call last):
    ...
    sim.errors.SimError: noise must be among uniform, gaussian, none, adversarial, got 'pink'
    """
    if isinstance(source, dict):
        data = dict(source)
    else:
        path = Path(source)
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        except OSError as exc:
            raise SimError(f"{path}: cannot read ({exc.strerror})") from None
        except yaml.YAMLError as exc:
            raise SimError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
        if not isinstance(data, dict):
            raise SimError(f"{path}: expected a mapping of settings")
    unknown = sorted(set(data) - set(DEFAULTS))
    if unknown:
        raise SimError(f"unknown setting(s) {', '.join(unknown)}; known: {', '.join(DEFAULTS)}")
    cfg = {**DEFAULTS, **data}
    for key in _LISTS:
        if not isinstance(cfg[key], list):
            cfg[key] = [cfg[key]]
        if not cfg[key]:
            raise SimError(f"{key} must not be empty")
    for key in ("trials", "workers", "seed"):
        if not isinstance(cfg[key], int) or cfg[key] < (0 if key == "seed" else 1):
            raise SimError(
                f"{key} must be a {'non-negative' if key == 'seed' else 'positive'} integer"
            )
    for n in cfg["noise"]:
        if n not in NOISE_KINDS:
            raise SimError(f"noise must be among {', '.join(NOISE_KINDS)}, got {n!r}")
    for key, allowed in (("mode", MODES), ("pose", POSE_MODES), ("executor", EXECUTORS)):
        if cfg[key] not in allowed:
            raise SimError(f"{key} must be one of {', '.join(allowed)}, got {cfg[key]!r}")
    return cfg


def _cell_name(part: str, sigma, eps, noise, method) -> str:
    safe = part.replace(":", "-").replace("/", "_")
    return f"{safe}_s{sigma:g}_e{eps:g}_{noise}_{method}"


def run_grid(config: dict, progress: bool = True) -> list[dict]:
    """Run (or resume) every cell; return one summary row per cell.

    Parameters
    ----------
    config : dict
        Settings as :func:`load_config` takes them (checked again here).
    progress : bool
        Print a line per cell (and the campaigns' progress).

    Returns
    -------
    list of dict
        Per cell: its name, part, settings, plan size and Gamma, and the campaign's
        trial counts and ratio statistics (what ``campaigns.csv`` holds).

    Examples
    --------
    A grid of one cell and two trials (a real campaign, kept tiny):

    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as out:
    ...     rows = run_grid({"out": out, "trials": 2, "parts": ["rectangle"],
    ...                      "method": ["greedy"]}, progress=False)
    ...     files = sorted(os.listdir(out))
    >>> files
    ['campaigns.csv', 'error_vs_gamma_all.png', 'grid.json',
     'rectangle_s0.5_e0.025_uniform_greedy']
    >>> row = rows[0]
    >>> row["probes"], row["trials"], row["violations"], row["max_ratio"] <= 1.0
    (4, 2, 0, True)
    """
    cfg = load_config(config)
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    cells = list(
        itertools.product(cfg["parts"], cfg["sigma"], cfg["eps"], cfg["noise"], cfg["method"])
    )
    for k, (part_spec, sigma, eps, noise, method) in enumerate(cells):
        part = Part.resolve(part_spec)
        cell = _cell_name(part_spec, sigma, eps, noise, method)
        if progress:
            print(f"[{k + 1}/{len(cells)}] {cell}", flush=True)
        strategy = plan(part, sigma=sigma, eps=eps, method=method, seed=cfg["seed"])
        summary = run_campaign(
            strategy,
            cfg["trials"],
            out / cell,
            seed=cfg["seed"],
            noise=NoiseModel(eps, noise),
            mode=cfg["mode"],
            workers=cfg["workers"],
            progress=progress,
            executor=cfg["executor"],
            address=cfg["address"],
            pose=cfg["pose"],
        )
        rows.append(
            {
                "cell": cell,
                "part": part.name,
                "edges": part.n_edges,
                "sigma": sigma,
                "eps": eps,
                "noise": noise,
                "method": strategy.method,
                "probes": strategy.count,
                "gamma": strategy.gamma,
                **{
                    k: summary[k]
                    for k in (
                        "trials",
                        "violations",
                        "inconsistent",
                        "max_ratio",
                        "median_ratio",
                        "p99_ratio",
                        "trials_per_s",
                    )
                },
            }
        )
    with (out / "campaigns.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "grid.json").write_text(json.dumps({"config": cfg, "cells": rows}, indent=1) + "\n")
    plot_grid(out, rows)
    return rows


def plot_grid(out: Path, rows: list[dict]) -> Path:
    """Error against Gamma for every trial of every cell, coloured by part.

    Parameters
    ----------
    out : Path
        The grid's directory: cell ``c``'s trials are read from ``out/c/trials.csv``.
    rows : list of dict
        :func:`run_grid`'s rows (``cell``, ``part``, ``trials``, ``violations``).

    Returns
    -------
    Path
        ``out / "error_vs_gamma_all.png"``.

    Examples
    --------
    A cell whose campaign has not written a trial yet is drawn empty, not refused:

    >>> import tempfile
    >>> rows = [{"cell": "star_s0.5", "part": "star", "trials": 0, "violations": 0}]
    >>> with tempfile.TemporaryDirectory() as out:
    ...     plot_grid(out, rows).name
    'error_vs_gamma_all.png'
    """
    out = Path(out)
    trials = {}
    for r in rows:
        block = read_block(out / r["cell"] / "trials.csv", r["trials"])
        trials[r["cell"]] = (block["gamma"], block["error"])
    return _plot_grid(out, rows, trials)
