"""Where campaign trials run: in process, a local process pool, or Dask.

Every executor maps :func:`run_chunk` over chunks of trial indices and yields the
results *in chunk order* (so rows reach ``trials.csv`` in trial order), keeping only a
bounded window of chunks in flight, so memory does not grow with the campaign.

Worker processes build their :class:`sim.campaigns.trial.TrialRunner` (a pybullet scene) once
and keep it in a per-process cache keyed by the :class:`WorkerInit`; that cache is the
one piece of module state, and it lives only in worker processes (the in-process
executor builds its own runner and closes it).

Workers started here end with the process that started them (:func:`watch_parent`):
a killed campaign leaves no pool or Dask worker behind.

Dask costs a campaign two ways, both measured on 20,000 trials of 10 probes: each task
costs the client and scheduler ~4-7 ms of CPU (so Dask tasks are a few ray batches,
:data:`DASK_BATCHES_PER_TASK`, where the local pool's are one), and an idle cluster's
housekeeping (a 20 ms event-loop tick, a 10 ms statistical profiler in every worker, work
stealing, memory monitors) takes ~4% of a core in the client process and ~3% in each
worker; and Dask's workers trim memory so eagerly that a trial costs them ~7% more
system CPU in page faults than it costs a pool worker. With two workers on two cores
every CPU-second of that is taken from a worker; :data:`DASK_CONFIG` turns it down for
the clusters started here (:func:`local_cluster`), and is what to give your own
(``dask.config``, ``DASK_*`` environment variables, or the ``MALLOC_*`` variables
themselves for ``dask worker``).

Examples
--------
>>> from planner import Part, plan
>>> from sim.physics.beams import NoiseModel
>>> s = plan(Part.builtin("rectangle"), 0.3, 0.025)
>>> init = WorkerInit.of(s, NoiseModel(s.eps))
>>> with open_executor("local", 1, None, init) as run:
...     [c.block["trial"].tolist() for c in run(0, [[0, 1], [2]])]
[[0, 1], [2]]
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import logging
import multiprocessing
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from urllib.parse import urlsplit

import numpy as np

from planner.kinds import load_plan
from sim.campaigns.records import Chunk, format_rows
from sim.campaigns.rows import TrialBlock
from sim.campaigns.seeding import spawned_generators
from sim.campaigns.trial import TrialRunner
from sim.defaults import EXECUTORS
from sim.errors import SimError
from sim.physics.beams import NoiseModel
from sim.physics.scene import MAX_RAYS_PER_BATCH
from sim.worlds import world_for

__all__ = [
    "WorkerInit",
    "plan_from_json",
    "Chunk",
    "run_chunk",
    "trial_rngs",
    "open_executor",
    "watch_parent",
    "local_cluster",
    "DASK_CONFIG",
    "DASK_BATCHES_PER_TASK",
    "EXECUTORS",
]

#: Chunks in flight per worker: enough to keep every worker busy, few enough to bound memory.
_WINDOW_PER_WORKER = 3
#: Seconds between checks of the parent in the portable fallback of :func:`watch_parent`.
_PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
#: Ray batches per Dask task: a task's client and scheduler CPU is then ~1% of its work.
DASK_BATCHES_PER_TASK = 8
#: Dask housekeeping turned down for campaigns (a few long tasks, nothing to rebalance):
#: 4x less CPU when idle in the client, 7x less in each worker (measured on 2 cores).
DASK_CONFIG = {
    "distributed.admin.tick.interval": "1s",  # event-loop health checks (20 ms)
    "distributed.admin.system-monitor.interval": "5s",  # CPU and memory samples (500 ms)
    "distributed.worker.profile.enabled": False,  # a 10 ms stack sampler per worker
    "distributed.worker.memory.monitor-interval": "1s",  # (100 ms)
    "distributed.scheduler.work-stealing": False,  # equal chunks, each on its own worker
    "distributed.scheduler.active-memory-manager.start": False,  # no replicas to trim
    # Dask's workers trim freed memory past 64 KiB (MALLOC_TRIM_THRESHOLD_), which also
    # freezes glibc's mmap threshold at 128 KiB: every array of a 1638-trial block is then
    # mapped and unmapped anew, 8x the page faults, ~7 us of system CPU a trial. These
    # are glibc's own adaptive ceilings; a variable already in the environment wins.
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": 1 << 25,
    "distributed.nanny.pre-spawn-environ.MALLOC_MMAP_THRESHOLD_": 1 << 24,
    # Workers log warnings and worse, not Dask's INFO chatter ("Received 'close-stream'
    # ... closing" on a campaign's stderr after Ctrl-C).
    "distributed.nanny.pre-spawn-environ.DASK_LOGGING__DISTRIBUTED": "warning",
}


@dataclass(frozen=True)
class WorkerInit:
    """Everything a worker needs to build its trial runner (hashable, picklable).

    Attributes
    ----------
    plan_json : str
        The strategy as ``probe-plan/1`` JSON.
    noise : tuple of (str, value) pairs
        The :class:`NoiseModel` fields.
    mode, estimator, pose : str
        As for :class:`sim.campaigns.trial.TrialRunner`.
    world : str
        The campaign's world, as ``campaign.json`` names it: ``probe`` (a planar or
        spatial plan) or ``conveyor`` (a conveyor plan). The runner is the plan's
        world's (:func:`sim.worlds.world_for`), read from ``plan_json``.

    Examples
    --------
    >>> from planner import Part, plan
    >>> from sim.physics.beams import NoiseModel
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> init = WorkerInit.of(s, NoiseModel(s.eps))
    >>> init == WorkerInit.of(s, NoiseModel(s.eps)), init.mode, dict(init.noise)["kind"]
    (True, 'swept', 'uniform')
    >>> runner = init.build()
    >>> runner.strategy.count == s.count, runner.estimator
    (True, 'consistent')
    >>> runner.close()
    """

    plan_json: str
    noise: tuple
    mode: str = "swept"
    estimator: str = "consistent"
    pose: str = "uniform"
    world: str = "probe"

    @classmethod
    def of(
        cls,
        strategy,
        noise: NoiseModel,
        mode: str = "swept",
        estimator: str = "consistent",
        pose: str = "uniform",
    ) -> WorkerInit:
        """The init for ``strategy`` with these settings."""
        return cls(
            strategy.to_json(), tuple(sorted(noise.settings().items())), mode, estimator, pose
        )

    def build(self) -> TrialRunner:
        """A fresh runner (it owns a pybullet scene: close it).

        The runner of the plan's world when it has its own trial function (a
        conveyor's), the probe plans' :class:`sim.campaigns.trial.TrialRunner` otherwise.
        """
        plan = plan_from_json(self.plan_json)
        noise = NoiseModel(**dict(self.noise))
        own = world_for(plan).runner
        if own is not None:
            return own(plan, noise, self.mode, self.estimator, self.pose)
        return TrialRunner(plan, noise, self.mode, self.estimator, pose=self.pose)


def plan_from_json(text: str):
    """The plan of a plan file's JSON text, of any kind (:func:`planner.kinds.load_plan`).

    Examples
    --------
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> back = plan_from_json(s.to_json())
    >>> type(back).__name__, back.count == s.count, bool(np.isclose(back.gamma, s.gamma))
    ('Strategy', True, True)
    """
    return load_plan(text)


# The per-process worker cache: one runner per init, built on a worker's first chunk.
_RUNNERS: dict[WorkerInit, TrialRunner] = {}


def trial_rngs(seed: int, indices: Iterable[int]) -> list[np.random.Generator]:
    """Trial i's generator: child i of ``SeedSequence(seed)``, built directly.

    ``SeedSequence(seed, spawn_key=(i,))`` is exactly ``SeedSequence(seed).spawn(n)[i]``
    for any n > i, without spawning the i children before it; the states of a whole
    chunk are hashed at once (:func:`sim.campaigns.seeding.spawned_generators`, the same streams).

    Examples
    --------
    >>> a, b = trial_rngs(7, [2, 5])
    >>> children = np.random.SeedSequence(7).spawn(6)
    >>> a.random() == np.random.default_rng(children[2]).random()
    True
    >>> b.random() == np.random.default_rng(children[5]).random()
    True
    """
    return spawned_generators(seed, indices)


def _chunk(runner: TrialRunner, seed: int, indices) -> Chunk:
    indices = np.asarray(indices, np.int64)
    rays = getattr(runner, "rays_per_trial", runner.strategy.count)  # a conveyor's scans
    most = max(1, MAX_RAYS_PER_BATCH // max(1, rays))
    # A task of several ray batches (Dask's) runs them one block each: the same work per
    # trial as a task of one, rows identical (every trial draws from its own stream).
    blocks = [
        runner.run_block(part, trial_rngs(seed, part))
        for part in np.split(indices, range(most, len(indices), most))
    ]
    block = blocks[0] if len(blocks) == 1 else TrialBlock.concat(blocks)
    # Formatting here keeps the parent's work per chunk to one write.
    return Chunk(block, format_rows(block))


def run_chunk(init: WorkerInit, seed: int, indices) -> Chunk:
    """Run trials ``indices`` in this worker process (its cached runner for ``init``).

    Examples
    --------
    Called here, in this process, it builds and caches a runner as a worker would; the
    rows depend only on the seed and the trial indices, not on how they are chunked:

    >>> from planner import Part, plan
    >>> from sim.physics.beams import NoiseModel
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> init = WorkerInit.of(s, NoiseModel(s.eps))
    >>> whole = run_chunk(init, 0, [0, 1, 2])
    >>> whole.block["trial"].tolist(), whole.text.count("\\n")
    ([0, 1, 2], 3)
    >>> run_chunk(init, 0, [1, 2]).text == whole.text.split("\\n", 1)[1]
    True
    >>> _RUNNERS.pop(init).close()  # this process is no worker: drop its runner
    """
    runner = _RUNNERS.get(init)
    if runner is None:
        runner = _RUNNERS[init] = init.build()
    return _chunk(runner, seed, indices)


def watch_parent(parent: int) -> None:
    """End this process when process ``parent`` dies (a worker initializer).

    On Linux the kernel sends SIGTERM on the parent's death (``prctl(PR_SET_PDEATHSIG)``);
    elsewhere, or if that fails, a daemon thread polls the parent pid. Does nothing when
    ``parent`` is not this process's parent (a remote Dask worker, say).

    Examples
    --------
    This process is not its own parent: nothing is set and no thread is started.

    >>> import threading
    >>> before = threading.active_count()
    >>> print(watch_parent(os.getpid()), threading.active_count() == before)
    None True
    """
    if os.getppid() != parent:
        return
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) == 0:
                if os.getppid() != parent:  # died before the call took effect
                    os._exit(1)
                return
        except (OSError, AttributeError):  # pragma: no cover - no usable libc
            pass

    def poll() -> None:  # pragma: no cover - exercised off Linux
        while os.getppid() == parent:
            time.sleep(_PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=poll, name="watch-parent", daemon=True).start()


def _ordered(submit: Callable, tasks: Iterable, window: int) -> Iterator:
    """Results of ``submit(task).result()`` in task order, at most ``window`` in flight.

    Closed early (an interrupted campaign), it cancels the tasks not yet started.
    """
    pending: deque = deque()
    try:
        for task in tasks:
            pending.append(submit(task))
            if len(pending) >= window:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:
        for future in pending:
            future.cancel()


Runner = Callable[[int, Iterable], Iterator[Chunk]]


@contextlib.contextmanager
def open_executor(
    kind: str, workers: int, address: str | None, init: WorkerInit
) -> Iterator[Runner]:
    """Yield ``run(seed, chunks) -> iterator of Chunk`` (chunk order) for the executor.

    Parameters
    ----------
    kind : {"local", "dask"}
    workers : int
        Processes; ``local`` with one worker runs in this process.
    address : str, optional
        A Dask scheduler; without it ``dask`` starts a ``LocalCluster`` of ``workers``.
    init : WorkerInit

    Raises
    ------
    SimError
        Unknown executor, Dask missing or its scheduler unreachable.

    Examples
    --------
    One local worker runs the chunks in this process, in order:

    >>> from planner import Part, plan
    >>> from sim.physics.beams import NoiseModel
    >>> s = plan(Part.resolve("triangle"), 0.3, 0.025)
    >>> init = WorkerInit.of(s, NoiseModel(s.eps))
    >>> with open_executor("local", 1, None, init) as run:
    ...     [len(c.block) for c in run(0, [[0, 1], [2, 3, 4]])]
    [2, 3]
    >>> with open_executor("threads", 1, None, init) as run:
    ...     pass
    Traceback (most recent call last):
    ...
    sim.errors.SimError: executor must be one of local, dask, got 'threads'
    """
    if kind not in EXECUTORS:
        raise SimError(f"executor must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    if workers < 1:
        raise SimError(f"workers must be at least 1, got {workers}")
    if kind == "local":
        with _local(workers, init) as run:
            yield run
    else:
        with _dask(workers, address, init) as run:
            yield run


@contextlib.contextmanager
def _local(workers: int, init: WorkerInit) -> Iterator[Runner]:
    if workers == 1:
        runner = init.build()
        try:
            yield lambda seed, chunks: (_chunk(runner, seed, c) for c in chunks)
        finally:
            runner.close()
        return
    pool = ProcessPoolExecutor(workers, initializer=watch_parent, initargs=(os.getpid(),))
    try:
        yield lambda seed, chunks: _ordered(
            lambda c: pool.submit(run_chunk, init, seed, c), chunks, workers * _WINDOW_PER_WORKER
        )
    except BaseException:
        _abandon(pool)
        raise
    pool.shutdown(cancel_futures=True)


#: Seconds given a terminated worker to exit before the parent moves on.
_TERMINATE_WAIT_S = 2.0


def _abandon(pool: ProcessPoolExecutor) -> None:
    """Stop a pool at once: pending chunks cancelled, running ones killed.

    ``shutdown`` waits for the chunks already running, which in slow modes (settled
    poses, binary search) took 10-30 s after Ctrl-C; their rows would be lost anyway,
    since the campaign stops writing when it is interrupted.
    """
    # The pool's own processes (a private attribute: shutdown has no "kill" option),
    # taken before shutdown forgets them.
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.terminate()
    deadline = time.monotonic() + _TERMINATE_WAIT_S
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.join(max(0.0, deadline - time.monotonic()))


def local_cluster(workers: int):
    """A Dask ``LocalCluster`` of ``workers`` one-thread processes, with :data:`DASK_CONFIG`.

    What ``--executor dask`` starts without ``--dask-address`` (the workers inherit the
    configuration; close the cluster, or use it as a context manager).

    Examples
    --------
    Starting a cluster takes seconds (and worker processes), too long for an example;
    this is the configuration its workers start under:

    >>> import dask
    >>> with dask.config.set(DASK_CONFIG):
    ...     dask.config.get("distributed.worker.profile.enabled")
    False
    >>> DASK_CONFIG["distributed.scheduler.work-stealing"]
    False
    """
    import dask
    from distributed import LocalCluster, SpecCluster

    # Every SpecCluster registers itself here first thing in its constructor (distributed's
    # atexit hook closes what is left in it).
    clusters, children = set(SpecCluster._instances), _children()
    try:
        with dask.config.set(DASK_CONFIG):
            return LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,  # no dashboard (its periodic work would cost workers)
                # The scheduler's small HTTP server (health, metrics) still starts: on a port
                # of its own, or a second cluster on this host warns that 8787 is taken.
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            )
    except BaseException as exc:
        # Ctrl-C (or a failure) mid start-up: the constructor never returned, so nobody
        # holds the half-started cluster; left alone, its workers ran on and distributed's
        # atexit hook printed a 28-line AssertionError (review F-D1). The constructor's
        # frames hold it too: cleared (the traceback keeps its lines), so that it and its
        # failed start-up tasks are collected while logging is off.
        traceback.clear_frames(exc.__traceback__)
        _close_quietly(list(set(SpecCluster._instances) - clusters), children)
        raise


def _children() -> set:
    """This process's live multiprocessing children (Dask's nanny starts its workers so)."""
    return set(multiprocessing.active_children())


#: Seconds a cluster torn down after an interrupt is given to close before its workers
#: are killed (a clean close of two workers takes ~1 s; Dask's own wait is 4 s per nanny).
_QUIET_CLOSE_S = 3.0


def _close_quietly(doomed: list, children: set, mute_workers: bool = False) -> None:
    """Tear down after an interrupt or a failed start: quick, silent, no process left.

    ``doomed`` lists the clients and clusters to close, in order; it is emptied, so that
    once closed they are collected here, while logging is still off (the caller keeps no
    other reference). Logging is off meanwhile: a half-started cluster logs heartbeat
    failures, nanny warnings and "Task exception was never retrieved" as it goes, none
    of it news to someone who pressed Ctrl-C. Errors of the close itself are swallowed
    (it is cleanup of something already given up), and every process started since
    ``children`` was taken is killed and reaped, so none outlives the command, not even
    as a zombie. With ``mute_workers``, the clients' workers turn their logging off first
    (closed while running a chunk, each logged a CancelledError warning).
    """
    previous = logging.root.manager.disable
    logging.disable(logging.CRITICAL)
    try:
        for thing in doomed if mute_workers else ():
            if hasattr(thing, "run"):  # a Client; the timeout goes to its sync, not to run
                with contextlib.suppress(Exception):
                    thing.run(_mute_logging, on_error="ignore", callback_timeout=1.0)
        for thing in doomed:
            with contextlib.suppress(Exception):
                # The loop's tasks that failed as the start-up was cut short say so when
                # collected, which may be after logging is back on: not on this loop.
                thing.loop.asyncio_loop.set_exception_handler(_ignore_loop_errors)
            with contextlib.suppress(Exception):
                thing.close(timeout=_QUIET_CLOSE_S)
            # Closed or not, distributed's atexit hook is not to try again (and print).
            if hasattr(thing, "shutdown_on_close"):
                thing.shutdown_on_close = False
        thing = None
        doomed.clear()
        for proc in _children() - children:
            with contextlib.suppress(Exception):
                proc.kill()
        for proc in _children() - children:
            with contextlib.suppress(Exception):
                proc.join(_TERMINATE_WAIT_S)
        gc.collect()  # failed tasks of the stopped loop report themselves when collected
    finally:
        logging.disable(previous)


def _mute_logging() -> None:
    """Turn this process's logging off (a worker about to be closed)."""
    logging.disable(logging.CRITICAL)


def _ignore_loop_errors(loop, context) -> None:
    """An asyncio exception handler that reports nothing (a loop being given up)."""


def _refused(address: str) -> None:
    """Raise ConnectionRefusedError at once if nothing listens at a ``tcp://host:port``.

    Dask's client retries a refused connection until its timeout (5 s); a plain connect
    says so in a millisecond. Other addresses (tls://, a bare host) are left to Dask.
    """
    if not address.startswith("tcp://"):
        return
    try:
        url = urlsplit(address)
        host, port = url.hostname, url.port
    except ValueError:
        return
    if host and port:
        try:
            socket.create_connection((host, port), timeout=5.0).close()
        except TimeoutError:
            return  # slow, not refused: Dask decides
        # ConnectionRefusedError (an OSError) propagates: nothing listens there.


@contextlib.contextmanager
def _dask(workers: int, address: str | None, init: WorkerInit) -> Iterator[Runner]:
    try:
        import dask
        from distributed import Client
    except ImportError:
        raise SimError(
            "the dask executor needs dask.distributed: pip install 'probe-testbed[dask]'"
        ) from None
    cluster = client = None
    children = _children()
    # The scheduler of a LocalCluster, its nannies and the client live here: errors only
    # (a torn-down campaign's workers otherwise log "exit status was already read").
    logging.getLogger("distributed").setLevel(logging.ERROR)
    try:
        try:
            if address:
                _refused(address)
                client = Client(address, timeout="5s")
            else:
                cluster = local_cluster(workers)
                with dask.config.set(DASK_CONFIG):
                    client = Client(cluster)
                # Our workers are our children: they end with us (a no-op for remote ones).
                client.run(watch_parent, os.getpid())
        except (OSError, TimeoutError) as exc:
            raise SimError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        # Every thread of every worker (scheduler_info lists only the first few workers).
        n = max(1, sum(client.nthreads().values()))
        init_f = client.scatter(init, broadcast=True)

        def run(seed: int, chunks: Iterable) -> Iterator[Chunk]:
            return _ordered(
                # An array: Dask would walk a list of indices one element at a time.
                lambda c: client.submit(
                    run_chunk, init_f, seed, np.asarray(c, np.int64), pure=False
                ),
                chunks,
                n * _WINDOW_PER_WORKER,
            )

        run.workers = n  # what the scheduler has, whatever --workers said
        yield run
    except BaseException:
        # Interrupted (or failed) anywhere, start-up included: close without Dask's
        # tracebacks and log lines, and leave no worker process behind.
        doomed = [x for x in (client, cluster) if x is not None]
        ours = cluster is not None  # workers to silence too: ours, about to be closed
        client = cluster = None
        _close_quietly(doomed, children, mute_workers=ours)
        raise
    try:
        client.close()
    finally:
        if cluster is not None:
            cluster.close()
