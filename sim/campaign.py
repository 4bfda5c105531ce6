"""Monte Carlo campaigns: many trials, resumable, seeded per trial, summarized and plotted.

Trial i draws from ``np.random.SeedSequence(seed).spawn(trials)[i]``, so results do not
depend on the number of workers or the order trials finish in. Rows are appended to
``trials.csv`` as they are produced; a campaign interrupted and started again with the
same arguments skips the trials already on disk and ends with the same results as an
uninterrupted one.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from planner.strategy import Strategy
from sim.beams import NoiseModel
from sim.trial import CSV_FIELDS, TrialRunner

__all__ = [
    "run_campaign",
    "summarize",
    "read_trials",
    "plot_campaign",
    "SUMMARY_SCHEMA",
    "EXECUTORS",
]

SUMMARY_SCHEMA = "probe-validate/1"

_worker: TrialRunner | None = None


def _runner(init: tuple) -> TrialRunner:
    plan_json, noise, mode, estimator, pose = init
    return TrialRunner(
        Strategy.from_json(plan_json), NoiseModel(**dict(noise)), mode, estimator, pose=pose
    )


def _init_worker(*init) -> None:
    global _worker
    _worker = _runner(init)


def _run_chunk(args) -> list[dict]:
    seed, total, indices = args
    return _rows(_worker, seed, total, indices)


def _rows(runner: TrialRunner, seed: int, total: int, indices) -> list[dict]:
    seqs = np.random.SeedSequence(seed).spawn(total)
    records = runner.run_many(indices, [np.random.default_rng(seqs[i]) for i in indices])
    return [r.row() for r in records]


# One runner per plan in each Dask worker process, built on first use.
_dask_runners: dict[int, TrialRunner] = {}


def _dask_chunk(init: tuple, args) -> list[dict]:
    key = hash(init)
    if key not in _dask_runners:
        _dask_runners[key] = _runner(init)
    return _rows(_dask_runners[key], *args)


EXECUTORS = ("local", "dask")


@contextlib.contextmanager
def _executor(kind: str, workers: int, address: str | None, init: tuple):
    """Yield ``run(chunks) -> iterator of row lists`` for the chosen executor."""
    if kind == "local":
        if workers == 1:
            _init_worker(*init)
            yield lambda chunks: map(_run_chunk, chunks)
            return
        pool = ProcessPoolExecutor(workers, initializer=_init_worker, initargs=init)
        try:
            yield lambda chunks: pool.map(_run_chunk, chunks)
        finally:
            pool.shutdown(cancel_futures=True)
        return
    if kind != "dask":
        raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ValueError(
            "the dask executor needs dask.distributed: pip install 'probe-testbed[dask]'"
        ) from None
    cluster = None
    try:
        if address:
            client = Client(address, timeout="5s")
        else:
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise ValueError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:

        def run(chunks):
            futures = client.map(_dask_chunk, [init] * len(chunks), chunks, pure=False)
            for fut in as_completed(futures):
                yield fut.result()

        yield run
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def read_trials(path: Path) -> list[dict]:
    """Rows of a ``trials.csv`` with numeric fields parsed; a torn last line is dropped."""
    if not path.exists():
        return []
    rows = []
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            try:
                parsed = {k: _parse(k, v) for k, v in row.items()}
            except (TypeError, ValueError):
                continue  # a line cut by an interruption
            if None in row.values():
                continue
            rows.append(parsed)
    return rows


def _parse(key: str, value: str):
    if key in ("trial", "missing"):
        return int(value)
    if key in ("consistent", "violation"):
        if value not in ("True", "False"):
            raise ValueError(value)
        return value == "True"
    return float(value)


def run_campaign(
    strategy: Strategy,
    trials: int,
    out_dir: str | Path,
    seed: int = 0,
    noise: NoiseModel | None = None,
    mode: str = "swept",
    estimator: str = "consistent",
    workers: int = 1,
    progress: bool = True,
    chunk: int = 50,
    executor: str = "local",
    address: str | None = None,
    pose: str = "uniform",
) -> dict:
    """Run (or resume) a campaign and write ``plan.json``, ``trials.csv``, ``summary.json``.

    Parameters
    ----------
    strategy : Strategy
    trials : int
    out_dir : str or Path
    seed : int
        Trial i uses ``SeedSequence(seed).spawn(trials)[i]``.
    noise : NoiseModel, optional
        Default: uniform in [-eps, eps].
    mode : {"swept", "binary"}
    estimator : str
    workers : int
        Processes (local pool, or the Dask LocalCluster's workers).
    progress : bool
        Show a tqdm bar.
    chunk : int
        Trials per task.
    executor : {"local", "dask"}
    address : str, optional
        A Dask scheduler address; without it the Dask executor starts a LocalCluster.
    pose : {"uniform", "settle"}
        How true poses are drawn (see :class:`sim.trial.TrialRunner`).

    Returns
    -------
    dict
        The ``probe-validate/1`` summary.
    """
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    noise = noise or NoiseModel(strategy.eps)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create output directory {out}: {exc.strerror}") from None
    plan_json = strategy.to_json()
    plan_path = out / "plan.json"
    csv_path = out / "trials.csv"
    settings = {
        "seed": seed,
        "noise": noise.__dict__,
        "mode": mode,
        "estimator": estimator,
        "pose": pose,
    }
    settings_path = out / "campaign.json"
    if csv_path.exists():
        # Resuming: the trials on disk must come from the same plan and settings, or the
        # CSV would silently mix two campaigns.
        if plan_path.exists():
            old = json.loads(plan_path.read_text())
            if old.get("probes") != json.loads(plan_json)["probes"]:
                raise ValueError(f"{out} holds trials of a different plan: use another --out")
        if settings_path.exists():
            old = json.loads(settings_path.read_text())
            changed = sorted(k for k in settings if old.get(k) != settings[k])
            if changed:
                raise ValueError(
                    f"{out} holds trials with other {', '.join(changed)}: use another --out"
                )
    plan_path.write_text(plan_json + "\n")
    settings_path.write_text(json.dumps(settings, indent=1) + "\n")
    done = {r["trial"] for r in read_trials(csv_path)}
    todo = [i for i in range(trials) if i not in done]
    _rewrite_clean(csv_path)
    t0 = time.perf_counter()
    new = 0
    chunks = [(seed, trials, todo[i : i + chunk]) for i in range(0, len(todo), chunk)]
    bar = _progress(len(todo), progress)
    with csv_path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        if f.tell() == 0:
            writer.writeheader()
        init = (plan_json, tuple(sorted(noise.__dict__.items())), mode, estimator, pose)
        try:
            with _executor(executor, workers, address, init) as run:
                for rows in run(chunks):
                    writer.writerows(rows)
                    f.flush()
                    os.fsync(f.fileno())
                    new += len(rows)
                    bar.update(len(rows))
        finally:
            bar.close()
    elapsed = time.perf_counter() - t0
    rows = sorted(read_trials(csv_path), key=lambda r: r["trial"])
    summary = summarize(
        strategy, rows, seed, noise, mode, new / elapsed if new and elapsed > 0 else None
    )
    summary["pose"] = pose
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def _rewrite_clean(path: Path) -> None:
    """Drop a torn last line left by an interruption, so appends stay parseable."""
    if not path.exists():
        return
    text = path.read_text()
    if text and not text.endswith("\n"):
        path.write_text(text[: text.rfind("\n") + 1])


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress(total: int, enabled: bool):
    if not enabled or total == 0:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, unit="trial", desc="trials", leave=False)


def summarize(
    strategy: Strategy, rows: list[dict], seed, noise: NoiseModel, mode: str, rate
) -> dict:
    """The ``probe-validate/1`` summary of trial rows."""
    ratio = np.array([r["ratio"] for r in rows], float)
    finite = ratio[np.isfinite(ratio)]
    return {
        "schema": SUMMARY_SCHEMA,
        "engine": "pybullet",
        "part": strategy.part.name,
        "trials": len(rows),
        "violations": int(sum(r["violation"] for r in rows)),
        "violations_raw": int(sum(r["error"] > r["gamma"] for r in rows)),
        "inconsistent": int(sum(not r["consistent"] for r in rows)),
        "max_ratio": float(finite.max()) if finite.size else None,
        "median_ratio": float(np.median(finite)) if finite.size else None,
        "p99_ratio": float(np.percentile(finite, 99)) if finite.size else None,
        "max_bound_factor": float(max(r["bound_factor"] for r in rows)) if rows else None,
        "gamma": strategy.gamma,
        "probes": strategy.count,
        "trials_per_s": rate,
        "seed": seed,
        "noise": noise.kind,
        "mode": mode,
        "max_model_gap": float(np.nanmax([r["model_gap"] for r in rows])) if rows else None,
    }


def plot_campaign(rows: list[dict], summary: dict, out_dir: str | Path) -> list[Path]:
    """Histogram of error / Gamma with the bound, and error against Gamma."""
    from planner.plotting import new_axes

    out = Path(out_dir)
    ratio = np.array([r["ratio"] for r in rows], float)
    err = np.array([r["error"] for r in rows], float)
    gam = np.array([r["gamma"] for r in rows], float)
    paths = []
    fig, ax = new_axes((6.5, 4.0))
    ax.hist(ratio[np.isfinite(ratio)], bins=60, color="#30638e")
    ax.axvline(1.0, color="#d1495b", lw=2, label="bound: error = Gamma")
    ax.set_xlabel("error / Gamma")
    ax.set_ylabel("trials")
    ax.set_title(
        f"{summary['part']}: {summary['trials']} trials, {summary['violations']} violations",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    paths.append(out / "ratio_hist.png")
    fig.savefig(paths[-1], bbox_inches="tight")
    fig, ax = new_axes((5.0, 4.5))
    ax.scatter(gam, err, s=4, alpha=0.4, color="#00798c")
    lim = float(np.nanmax(gam)) * 1.05 if len(gam) else 1.0
    ax.plot([0, lim], [0, lim], color="#d1495b", lw=1.5, label="error = Gamma")
    ax.set_xlabel("Gamma at the estimate")
    ax.set_ylabel("pose error (weighted)")
    ax.legend(fontsize=8)
    paths.append(out / "error_vs_gamma.png")
    fig.savefig(paths[-1], bbox_inches="tight")
    return paths
