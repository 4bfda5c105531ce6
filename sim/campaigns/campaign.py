"""Monte Carlo campaigns: many trials, resumable, seeded per trial, summarized and plotted.

Trial i draws from child i of ``np.random.SeedSequence(seed)``, so results do not depend
on the number of workers, the executor or how trials are chunked. Rows are appended to
``trials.csv`` in trial order as chunks finish (:mod:`sim.campaigns.records`); a campaign
interrupted and started again with the same arguments runs only the trials missing on
disk (a row torn by the interruption included) and ends with the same results as an
uninterrupted one. A directory holding trials of another plan or other settings is
refused.

The summary covers exactly the trials asked for, ``0 .. trials - 1``; a directory
holding more trials than asked for is refused (a summary of fewer would contradict the
rows on disk). Rows on disk are re-derived from their seeds and chained by a digest in
``campaign.json`` (:mod:`sim.campaigns.integrity`): an edited, deleted, moved or forged
row is refused, naming it.

The pieces: :mod:`sim.campaigns.executors` (where trials run),
:mod:`sim.campaigns.records` (the CSV), :mod:`sim.campaigns.summary` (the summary),
:mod:`sim.campaigns.plots` (the figures).

A campaign runs probe plans (planar and spatial) and other worlds through the same
pieces: a conveyor layout is a :class:`sim.physics.conveyor.ConveyorWorld`, whose trial
function is :class:`sim.physics.conveyor.ConveyorRunner` and whose verdict on a row
(:meth:`~sim.physics.conveyor.ConveyorWorld.trial_flags`) is what resumed rows are held to.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from planner.estimation.estimate import ESTIMATORS
from planner.planar.strategy import Strategy
from sim.campaigns.executors import DASK_BATCHES_PER_TASK, WorkerInit, open_executor
from sim.campaigns.integrity import RowChecks, read_campaign
from sim.campaigns.plots import plot_campaign
from sim.campaigns.records import (
    TrialLog,
    campaign_settings,
    check_resume,
    read_trials,
    write_atomic,
)
from sim.campaigns.rows import derived_flags, trial_fields
from sim.campaigns.summary import SUMMARY_SCHEMA, SummaryAccumulator, planned_count, summarize
from sim.campaigns.trial import held_to
from sim.defaults import EXECUTORS, POSE_MODES
from sim.errors import SimError
from sim.physics.beams import MODES, NoiseModel
from sim.physics.scene import MAX_RAYS_PER_BATCH
from sim.worlds import world_for

__all__ = [
    "run_campaign",
    "summarize",
    "read_trials",
    "plot_campaign",
    "chunk_size",
    "trial_cost",
    "MIN_CHUNK",
    "CHUNK_SECONDS",
    "SUMMARY_SCHEMA",
    "EXECUTORS",
]

#: At least this many chunks per worker (of several), for balance.
_CHUNKS_PER_WORKER = 4
#: Chunks are not cut below this many trials while every worker still gets one.
MIN_CHUNK = 512
#: About how long a chunk of a slow mode takes: rows reach the disk, and an interrupted
#: campaign keeps them, every second or so.
CHUNK_SECONDS = 1.0
#: Seconds a trial costs, at most, measured on the built-ins (star, triangle; 5 probes, one
#: core of the development machine): the binary search per probe read (1.3 ms; swept is
#: 0.03 ms), and dropping and settling a part (32-94 ms planar, 100 ms on the slower parts).
_BINARY_S_PER_PROBE = 1.3e-3
_SETTLE_S = 0.1


def trial_cost(mode: str, pose: str, probes: int) -> float | None:
    """Seconds one trial takes, about (high rather than low), in the slow modes; None in
    swept mode with uniform poses, whose chunks ray batches size (:func:`chunk_size`).

    Examples
    --------
    >>> trial_cost("swept", "uniform", 5) is None
    True
    >>> round(trial_cost("binary", "uniform", 10), 4), trial_cost("swept", "settle", 5)
    (0.013, 0.1)
    """
    cost = (_BINARY_S_PER_PROBE * probes if mode == "binary" else 0.0) + (
        _SETTLE_S if pose == "settle" else 0.0
    )
    return cost or None


def chunk_size(
    probes: int, todo: int, workers: int, batches: int = 1, seconds_per_trial: float | None = None
) -> int:
    """Trials per task: at most ``batches`` ray batches, in whole rounds of the workers.

    Each chunk pays a fixed cost (the ray batch call, the estimator's iterations: a few
    milliseconds, 5-15% of a 512-trial chunk's time), so chunks are as large as they
    may be. One worker takes equal chunks of at most ``batches`` ray batches (rows
    still reach the disk every batch or so), so a short campaign's trials cost what a
    long one's do. Several workers get at least a few chunks each, for balance, in a
    multiple of the workers, so none waits on the others' last chunk; but no chunk is
    cut below :data:`MIN_CHUNK` trials unless a worker would then sit idle. Dask tasks
    take several batches (:data:`sim.campaigns.executors.DASK_BATCHES_PER_TASK`): each costs its
    client and scheduler milliseconds of CPU that two workers on two cores would
    otherwise have.

    Where a trial is slow (``seconds_per_trial``, :func:`trial_cost`: binary search,
    settled poses, at 10-100 ms a trial where swept ones take 0.1 ms), no chunk takes
    more than about :data:`CHUNK_SECONDS`: a 512-trial chunk of settled poses ran for a
    minute, wrote nothing until then, and an interrupted campaign kept nothing.

    Examples
    --------
    >>> chunk_size(10, 30_000, 1), chunk_size(10, 20_000, 2), chunk_size(10, 3000, 1)
    (1579, 1429, 1500)
    >>> chunk_size(10, 1000, 1), chunk_size(10, 200, 2), chunk_size(10, 3, 2)
    (1000, 100, 2)
    >>> chunk_size(10, 20_000, 2, batches=8), chunk_size(10, 10**6, 2, batches=8)
    (2500, 12821)
    >>> chunk_size(5, 1000, 2, seconds_per_trial=0.1), chunk_size(5, 4, 1, seconds_per_trial=0.1)
    (10, 4)
    """
    most = max(1, batches * (MAX_RAYS_PER_BATCH // max(1, probes)))
    if seconds_per_trial:
        most = min(most, max(1, math.floor(CHUNK_SECONDS / seconds_per_trial)))
    workers = max(1, workers)
    if workers == 1:
        return max(1, math.ceil(todo / max(1, math.ceil(todo / most))))
    rounds = max(_CHUNKS_PER_WORKER, math.ceil(todo / (workers * most)))
    per_worker = math.ceil(todo / workers)
    size = max(math.ceil(todo / (workers * rounds)), min(MIN_CHUNK, per_worker))
    return max(1, min(most, size))


def _check_args(
    trials, workers, chunk, executor, mode, estimator, pose, seed, modes=MODES, poses=POSE_MODES
) -> None:
    def positive_int(name, v):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise SimError(f"{name} must be a positive integer, got {v!r}")

    positive_int("trials", trials)
    positive_int("workers", workers)
    if chunk is not None:
        positive_int("chunk", chunk)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SimError(f"seed must be a non-negative integer, got {seed!r}")
    for name, value, allowed in [
        ("executor", executor, EXECUTORS),
        ("mode", mode, modes),
        ("estimator", estimator, ESTIMATORS),
        ("pose", pose, poses),
    ]:
        if value not in allowed:
            raise SimError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")


def run_campaign(
    strategy: Strategy,
    trials: int,
    out_dir: str | Path,
    seed: int = 0,
    noise: NoiseModel | None = None,
    mode: str | None = None,
    estimator: str = "consistent",
    workers: int = 1,
    progress: bool = True,
    chunk: int | None = None,
    executor: str = "local",
    address: str | None = None,
    pose: str = "uniform",
) -> dict:
    """Run (or resume) a campaign and write ``plan.json``, ``trials.csv``, ``summary.json``.

    Parameters
    ----------
    strategy : Strategy
        A planar or spatial plan, or another world the campaign runs the same way: an
        object that also has ``world`` (its name, in ``campaign.json``), ``modes`` and
        ``poses`` (what it runs), ``rays_per_trial`` (what sizes chunks),
        ``trial_flags(block)`` (its verdict on a row, which resumed rows are held to),
        ``summary_extras(acc, noise)`` and ``runner(noise, estimator)``
        (:class:`sim.physics.conveyor.ConveyorWorld`).
    trials : int
    out_dir : str or Path
    seed : int
        Trial i uses ``SeedSequence(seed, spawn_key=(i,))``, i.e.
        ``SeedSequence(seed).spawn(n)[i]``.
    noise : NoiseModel, optional
        Default: uniform in [-eps, eps].
    mode : {"swept", "binary"}, optional
        Default: the world's first (``swept`` for a probe plan, ``scan`` for a conveyor).
    estimator : str
    workers : int
        Processes (local pool, or the Dask LocalCluster's workers).
    progress : bool
        Show a tqdm bar.
    chunk : int, optional
        Trials per task; default :func:`chunk_size`. Results do not depend on it.
    executor : {"local", "dask"}
    address : str, optional
        A Dask scheduler address; without it the Dask executor starts a LocalCluster.
    pose : {"uniform", "settle"}
        How true poses are drawn (see :class:`sim.campaigns.trial.TrialRunner`).

    Returns
    -------
    dict
        The ``probe-validate/1`` summary of trials ``0 .. trials - 1``.

    Raises
    ------
    SimError
        Bad arguments, or a directory holding trials of another plan or settings.

    Examples
    --------
    Four trials of the triangle's plan, then the same campaign asked for six: only
    trials 4 and 5 run, and the result is that of one campaign of six.

    >>> import tempfile
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> out = Path(tempfile.mkdtemp())
    >>> first = run_campaign(s, 4, out, seed=1, progress=False)
    >>> first["schema"], first["trials"], first["violations"], first["held_to"]
    ('probe-validate/1', 4, 0, 'gamma_certified')
    >>> sorted(p.name for p in out.iterdir())
    ['campaign.json', 'plan.json', 'summary.json', 'trials.csv']
    >>> resumed = run_campaign(s, 6, out, seed=1, progress=False)
    >>> whole = run_campaign(s, 6, tempfile.mkdtemp(), seed=1, progress=False)
    >>> resumed["trials"], resumed["max_ratio"] == whole["max_ratio"]
    (6, True)
    >>> run_campaign(s, 6, out, seed=2, progress=False)
    Traceback (most recent call last):
    ...
    sim.errors.SimError: ... holds trials with other seed: use another --out
    """
    modes = getattr(strategy, "modes", MODES)
    mode = modes[0] if mode is None else mode
    poses = getattr(strategy, "poses", POSE_MODES)
    _check_args(trials, workers, chunk, executor, mode, estimator, pose, seed, modes, poses)
    world = getattr(strategy, "world", None)
    kind_world = world_for(strategy)
    # A probe plan's rays are its probes; another world says how many a trial casts.
    rays = getattr(strategy, "rays_per_trial", strategy.count)
    seed, trials = int(seed), int(trials)
    noise = noise or NoiseModel(strategy.eps)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SimError(f"cannot create output directory {out}: {exc.strerror}") from None
    settings = campaign_settings(strategy, noise, seed, mode, estimator, pose)
    check_resume(out, strategy, settings)
    record = read_campaign(out / "campaign.json")
    plan_json = strategy.to_json()  # once: ~20 ms on a 100-edge part, per campaign
    write_atomic(out / "plan.json", plan_json + "\n")
    kind_world.check_mode(mode)
    acc = SummaryAccumulator(probes=strategy.count, coordinates=planned_count(strategy))
    new = 0
    t0 = time.perf_counter()
    flags = getattr(strategy, "trial_flags", None)
    space = kind_world.kind.pose
    fields = trial_fields(space)
    # Rows on disk are held to what they re-derive to, and to campaign.json's digest.
    checks = RowChecks(strategy, space, seed, pose, flags or derived_flags, _full_bound(strategy))

    def record_rows(digest) -> None:
        ledger = {**settings, **digest.ledger()}
        write_atomic(out / "campaign.json", json.dumps(ledger, indent=1) + "\n")

    with TrialLog(
        out / "trials.csv", trials, fields, acc.add, flags, checks, record, record_rows
    ) as log:
        record_rows(log.digest)
        todo = log.remaining()
        batches = DASK_BATCHES_PER_TASK if executor == "dask" else 1
        noise_items = tuple(sorted(noise.settings().items()))
        init = WorkerInit(plan_json, noise_items, mode, estimator, pose, world or "probe")
        bar = _progress(todo, progress)
        try:
            with open_executor(executor, workers, address, init) as run:
                # A scheduler of its own (--dask-address) has as many workers as it has.
                n = getattr(run, "workers", workers)
                cost = trial_cost(mode, pose, strategy.count)
                size = chunk or chunk_size(rays, todo, n, batches, cost)
                # Index arrays, not lists: Dask walks a list argument element by element
                # (20,000 calls on 20,000 trials, ~0.1 s of client CPU); an array is one piece.
                chunks = log.todo_chunks(size)
                # Closed on the way out, so an interrupt cancels the chunks not started.
                with contextlib.closing(run(seed, chunks)) as results:
                    for done in results:
                        log.append(done)
                        acc.add(done.block)
                        new += len(done.block)
                        bar.update(len(done.block))
        finally:
            bar.close()
    elapsed = time.perf_counter() - t0
    rate = new / elapsed if new and elapsed > 0 else None
    summary = acc.summary(strategy, seed, noise, mode, rate, pose)
    # Rows of a campaign.json without a digest (version 1): re-derived, but a deleted
    # one cannot be ruled out (sim.campaigns.integrity).
    summary["unverified_rows"] = log.digest.unverified_rows
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


def _full_bound(strategy) -> float:
    """The bound a trial that read every probe is held to, as its runner writes it: the
    plan's certificate of all its probes (:func:`sim.campaigns.trial.held_to`), or a
    world's own single bound (a conveyor's: every trial is held to it)."""
    if world_for(strategy).subset_bound is None:
        return float(strategy.gamma_certified)
    return float(held_to(strategy, np.ones((1, strategy.count), bool))[0])


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress(total: int, enabled: bool):
    if not enabled or total == 0:
        return _NoBar()
    # tqdm's default lock is a multiprocessing one, which starts a resource tracker
    # process: Ctrl-C at the wrong moment left it warning of a leaked semaphore. Only
    # this process draws the bar, so a thread lock is enough.
    tqdm.set_lock(threading.RLock())
    return tqdm(total=total, unit="trial", desc="trials", leave=False)
