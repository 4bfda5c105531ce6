"""Validation throughput as users get it: ``probe validate`` beside the bare pybullet cycle.

On a 100-edge random part with 10 probes spread around it:

- ``probe validate`` from the command line (``python -m probe_cli validate``, one
  worker), timed for two run lengths (3,000 and 30,000 trials by default); the
  difference excludes start-up (imports, planning-file load, pybullet connect).
- The bare pybullet cycle, measured in the same run: reset the part's pose and cast
  one ray batch of the same beams on the same part, nothing else.
- Their ratio, beside the goal (>= 0.25).
- Constant cost per trial: the campaign loop's trials/s (``summary.json``) at 10^3
  and 10^5 trials, beside the goal (within 10%), and the command's peak memory at both.
- Dask: 2 local workers against 1 on 20,000 trials (start-up differenced away too),
  beside the goal (>= 1.7x), with a check that rows come in trial order.
- For context, the in-process runner with the numpy reading model instead of pybullet
  (what estimation alone costs).
- Spatial plans (issue 14): a 12-probe plan of pybullet_data's microtaur ``plate``
  (15,108 triangles), ``probe validate plate.stl --plan`` timed at two run lengths and
  differenced, beside the bare cycle on the same mesh and beams (reset the 6-DOF pose +
  one ray batch), measured in the same run.

Writes ``runs/bench/sim.json``.

Usage: python scripts/bench_sim.py [--trials 30000] [--dask-trials 20000] [--no-dask]
       [--constant 1000,100000] [--spatial-trials 2000] [--spatial-only]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_json  # noqa: E402

from planner.core.displacement import gamma  # noqa: E402
from planner.planar.part import Part  # noqa: E402
from planner.planar.probes import candidates  # noqa: E402
from planner.planar.strategy import Strategy  # noqa: E402
from sim.campaigns.executors import trial_rngs  # noqa: E402
from sim.campaigns.trial import TrialRunner  # noqa: E402
from sim.physics.beams import Beams, NoiseModel  # noqa: E402
from sim.physics.scene import Scene  # noqa: E402

PART = "random:100:1:star"
PROBES = 10
GOAL_RATIO = 0.25
GOAL_DASK = 1.7
#: trials/s at the large campaign within this fraction of trials/s at the small one.
GOAL_CONSTANT = 0.10
ROOT = Path(__file__).resolve().parent.parent


def strategy_with(part: Part, k: int, sigma: float, eps: float) -> Strategy | None:
    """k candidates spread evenly around the part (a fixed-size strategy to time)."""
    cands = candidates(part, sigma)
    if len(cands) < k:
        return None
    idx = np.unique(np.linspace(0, len(cands) - 1, k).round().astype(int))
    G = cands.gradients
    return Strategy(
        part=part,
        sigma=sigma,
        eps=eps,
        norm="2",
        target={"tolerance": None, "target_gamma": None, "max_probes": k},
        method="spread",
        seed=None,
        n_candidates=len(cands),
        probes=cands.probes(idx),
        gamma=gamma(G[idx], eps),
        gamma_all=gamma(G, eps),
        lower_bound=None,
        elapsed_s=0.0,
    )


def bench_strategy() -> Strategy:
    """The benchmark's strategy: 10 spread probes on the 100-edge random part."""
    part = Part.builtin(PART)
    sigma = min(0.5, 0.05 * float(part.edge_lengths.mean()))
    s = strategy_with(part, PROBES, sigma, sigma / 20)
    if s is None or not math.isfinite(s.gamma):
        raise SystemExit(f"bench_sim: no finite {PROBES}-probe strategy on {PART}")
    return s


def _cli() -> list[str]:
    module = "probe_cli" if (ROOT / "probe_cli").is_dir() else "planner.cli"
    return [sys.executable, "-m", module]


def cli_run(plan_path: Path, trials: int, work: Path, workers: int = 1) -> dict:
    """One fresh ``probe validate`` run: wall time, peak memory, the campaign loop's rate.

    ``loop_trials_per_s`` is the summary's ``trials_per_s`` (the campaign loop alone,
    timed inside the command); ``max_rss_mb`` the process's peak resident memory.
    """
    out = work / f"validate-{trials}-{workers}"
    shutil.rmtree(out, ignore_errors=True)
    argv = [*_cli(), "validate", PART, "--plan", str(plan_path), "--trials", str(trials)]
    argv += ["--workers", str(workers), "--out", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    elapsed = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode not in (0, 1):
        raise SystemExit(f"bench_sim: probe validate failed:\n{err}")
    summary = json.loads((out / "summary.json").read_text())
    return {
        "seconds": elapsed,
        "max_rss_mb": usage.ru_maxrss / 1024.0,  # Linux reports kilobytes
        "loop_trials_per_s": summary["trials_per_s"],
    }


def cli_seconds(plan_path: Path, trials: int, work: Path, workers: int = 1) -> float:
    """Wall time of one fresh ``probe validate`` run."""
    return cli_run(plan_path, trials, work, workers)["seconds"]


#: Repeats of the small campaign and of the start-up run (interleaved; see constant_cost).
_SMALL_REPEATS = 30


def _timed_campaign(s: Strategy, trials: int, work: Path, **kwargs) -> tuple[float, float]:
    """(wall, CPU) seconds of one fresh in-process campaign (CPU: this process's, all
    threads; with one worker every trial runs here, pybullet included)."""
    from sim.campaigns.campaign import run_campaign

    out = work / f"campaign-{trials}-{kwargs.get('workers', 1)}"
    shutil.rmtree(out, ignore_errors=True)
    c0, t0 = time.process_time(), time.perf_counter()
    run_campaign(s, trials, out, progress=False, **kwargs)
    return time.perf_counter() - t0, time.process_time() - c0


def constant_cost(s: Strategy, plan_path: Path, work: Path, small: int, large: int) -> dict:
    """Trials/s of a campaign of ``small`` and of ``large`` trials, and the command's memory.

    A campaign of n trials costs a start-up S (its files, the runner's pybullet scene)
    and then its trials; its rate is ``(n - 1) / (t(n) - t(1))``: the same work at both
    ends (a whole campaign of n trials, its chunking, ``trials.csv`` and summary
    included), less the same start-up (a campaign of one trial). The small end's
    difference is ~0.1 s, so it is summed over :data:`_SMALL_REPEATS` campaigns (30,000
    trials), each beside a start-up run (interleaved, so drifting load falls on both),
    and timer and per-run jitter are well under 1%; the large end is one campaign, run
    halfway through them, less the median start-up. Both in wall time and in CPU time
    (``trials_per_s_cpu``; on a loaded machine the CPU rates are the ones to compare:
    with one worker every trial runs in this process).

    Memory is ``probe validate``'s peak resident size (plots included) at ``small``,
    ``large / 4`` and ``large`` trials: past 20,000 trials the error scatter is capped
    and chunks are full, so ``rss_growth_bytes_per_trial`` (between the last two) is
    what each further trial costs.
    """
    ones = []
    walls, cpus = [0.0, 0.0], [0.0, 0.0]
    for i in range(_SMALL_REPEATS):
        if i == _SMALL_REPEATS // 2:  # the large run in the middle: the same load, on average
            w, c = _timed_campaign(s, large, work)
        one = _timed_campaign(s, 1, work)
        ones.append(one)
        w_small, c_small = _timed_campaign(s, small, work)
        walls[0] += w_small - one[0]
        cpus[0] += c_small - one[1]
    one_wall = float(np.median([o[0] for o in ones]))
    one_cpu = float(np.median([o[1] for o in ones]))
    walls[1], cpus[1] = w - one_wall, c - one_cpu
    n = [_SMALL_REPEATS * (small - 1), large - 1]
    rates = [n[i] / max(walls[i], 1e-9) for i in range(2)]
    cpu_rates = [n[i] / max(cpus[i], 1e-9) for i in range(2)]
    rss_trials = [small, large // 4, large]
    rss = [cli_run(plan_path, t, work)["max_rss_mb"] for t in rss_trials]
    return {
        "trials": [small, large],
        "trials_per_s": rates,
        "rate_ratio": rates[1] / rates[0],
        "trials_per_s_cpu": cpu_rates,
        "cpu_rate_ratio": cpu_rates[1] / cpu_rates[0],
        "startup_s": one_wall,
        "rss_trials": rss_trials,
        "max_rss_mb": rss,
        "rss_growth_bytes_per_trial": (rss[2] - rss[1]) * 2**20 / (rss_trials[2] - rss_trials[1]),
        "goal_rate_ratio": [1 - GOAL_CONSTANT, 1 + GOAL_CONSTANT],
    }


def differenced_rate(seconds, short: int, long: int) -> float:
    """Trials per second between two run lengths (start-up cancels)."""
    t_short, t_long = seconds(short), seconds(long)
    return (long - short) / max(t_long - t_short, 1e-9)


def bare_cycle_rate(s: Strategy, cycles: int) -> float:
    """Pose resets + one ray batch of the strategy's beams, per second."""
    beams = Beams.of(s)
    with Scene(s.part) as scene:
        z = np.full((len(beams), 1), scene.thickness / 2.0)
        froms = np.ascontiguousarray(np.hstack([beams.starts, z]))
        tos = np.ascontiguousarray(
            np.hstack([beams.starts + beams.dirs * beams.travel[:, None], z])
        )
        c, client, body = s.part.centroid, scene.client, scene.part_id
        poses = np.random.default_rng(0).uniform(-1e-3, 1e-3, (cycles, 3))
        t0 = time.perf_counter()
        for x, y, th in poses:
            client.resetBasePositionAndOrientation(
                body, [c[0] + x, c[1] + y, 0.0], [0.0, 0.0, math.sin(th / 2), math.cos(th / 2)]
            )
            client.rayTestBatch(froms, tos)
        return cycles / (time.perf_counter() - t0)


SPATIAL_PART = "quadruped/microtaur/plate.stl"
SPATIAL_PROBES = 12


def spatial_bench_strategy():
    """A 12-probe greedy plan of pybullet_data's microtaur plate (15,108 triangles, metres;
    sigma 0.5 mm, eps 0.025 mm), and the mesh's path.

    Not the gears (diff_pinion's 14,800 triangles): their spin is barely observable, so
    any 12 probes leave Gamma of metres and the estimator's fall-backs dominate a trial.
    """
    import pybullet_data

    from planner.spatial.mesh import Mesh
    from planner.spatial.strategy import plan_mesh

    path = Path(pybullet_data.getDataPath()) / SPATIAL_PART
    mesh = Mesh.from_file(path, units="m")
    s = plan_mesh(mesh, 0.5e-3, 0.025e-3, max_probes=SPATIAL_PROBES, method="greedy")
    return s, path


def spatial_cli_seconds(part: Path, plan_path: Path, trials: int, work: Path) -> float:
    """Wall time of one fresh ``probe validate PART.stl --plan`` run (one worker)."""
    out = work / f"spatial-{trials}"
    shutil.rmtree(out, ignore_errors=True)
    argv = [*_cli(), "validate", str(part), "--plan", str(plan_path), "--trials", str(trials)]
    argv += ["--out", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    if proc.returncode not in (0, 1, 3):
        raise SystemExit(f"bench_sim: spatial probe validate failed:\n{proc.stderr}")
    return elapsed


def spatial_bare_cycle_rate(s, cycles: int) -> float:
    """6-DOF pose resets + one ray batch of the strategy's beams on the mesh, per second."""
    from scipy.spatial.transform import Rotation

    from sim.physics.mesh_scene import MeshScene
    from sim.physics.spatial_beams import SpatialBeams

    beams = SpatialBeams.of(s)
    froms = np.ascontiguousarray(beams.starts)
    tos = np.ascontiguousarray(beams.starts + beams.dirs * beams.travel[:, None])
    rng = np.random.default_rng(0)
    pos = s.part.centroid + rng.uniform(-1e-3, 1e-3, (cycles, 3))
    quats = Rotation.from_rotvec(rng.uniform(-1e-4, 1e-4, (cycles, 3))).as_quat()
    with MeshScene(s.part) as scene:
        client, body = scene.client, scene.part_id
        t0 = time.perf_counter()
        for p, q in zip(pos.tolist(), quats.tolist(), strict=True):
            client.resetBasePositionAndOrientation(body, p, q)
            client.rayTestBatch(froms, tos)
        return cycles / (time.perf_counter() - t0)


def spatial_section(work: Path, trials: int, plan: str | None = None) -> dict:
    """Spatial trials/s through ``probe validate`` beside the bare cycle, one run.

    ``plan``: a stored plan of the plate to time instead of planning one (any probe count).
    """
    if plan:
        import pybullet_data

        from planner.spatial.strategy import SpatialStrategy

        s = SpatialStrategy.load(plan)
        part = Path(pybullet_data.getDataPath()) / SPATIAL_PART
    else:
        s, part = spatial_bench_strategy()
    plan_path = work / "spatial-plan.json"
    s.save(plan_path)
    short = max(1, trials // 10)
    cli = differenced_rate(lambda n: spatial_cli_seconds(part, plan_path, n, work), short, trials)
    bare = spatial_bare_cycle_rate(s, 20_000)
    print(f"{s.part.name} ({s.part.n_faces} triangles), {s.count} probes, one worker:")
    print(f"  probe validate      {cli:9.0f} trials/s ({short} vs {trials} trials)")
    print(f"  bare pybullet cycle {bare:9.0f} cycles/s (6-DOF pose reset + one ray batch)")
    print(f"  ratio               {cli / bare:9.3f}")
    return {
        "part": s.part.name,
        "gamma": s.gamma,
        "gamma_certified": s.gamma_certified if s.certified else None,
        "triangles": s.part.n_faces,
        "probes": s.count,
        "trials": [short, trials],
        "validate_trials_per_s": cli,
        "bare_cycles_per_s": bare,
        "ratio": cli / bare,
    }


def model_rate(s: Strategy, trials: int) -> float:
    """In-process trials per second with the numpy reading model (estimation's cost)."""
    runner = TrialRunner(s, NoiseModel(s.eps), engine="model")
    try:
        t0 = time.perf_counter()
        for lo in range(0, trials, 1638):
            idx = list(range(lo, min(lo + 1638, trials)))
            runner.run_block(idx, trial_rngs(0, idx))
        return trials / (time.perf_counter() - t0)
    finally:
        runner.close()


def parallel_capacity(seconds: float = 1.0) -> float:
    """How many cores two busy processes get here: 2 t_alone / t_together (2.0: idle).

    Other load on a shared machine caps any two-worker speedup at this.
    """
    code = f"import time\nt = time.process_time()\nwhile time.process_time() - t < {seconds}: pass"

    def wall(n: int) -> float:
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", code]) for _ in range(n)]
        for p in procs:
            p.wait()
        return time.perf_counter() - t0

    return 2.0 * wall(1) / wall(2)


def _machine_ticks() -> list[int] | None:
    """The machine's CPU time by kind (``/proc/stat``'s first line), or None off Linux."""
    try:
        with open("/proc/stat") as f:
            return [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None


def _steal(before: list[int] | None, after: list[int] | None) -> float | None:
    """Fraction of the machine's CPU time between two readings that the hypervisor took
    (``steal``: a virtual core ready to run, its physical core given to another guest)."""
    if before is None or after is None or len(before) < 8:
        return None
    d = [b - a for a, b in zip(before, after, strict=True)]
    return d[7] / max(1, sum(d))


def _worker_cpu(pids: list[int]) -> float:
    """CPU seconds (all threads) the processes ``pids`` have used so far."""
    import psutil  # a dependency of dask.distributed

    return sum(sum(psutil.Process(p).cpu_times()[:2]) for p in pids)


def _differenced(samples: dict[int, list[tuple]], short: int, long: int) -> list[dict]:
    """Per-trial figures between each pair of short and long runs (wall, client CPU,
    worker CPU, steal): start-up and the last task's wait cancel."""
    n = long - short
    return [
        {
            "rate": n / max(b[0] - a[0], 1e-9),
            "client_cpu_s": (b[1] - a[1]) / n,
            "worker_cpu_s": (b[2] - a[2]) / n,
            "steal": b[3],
        }
        for a, b in zip(samples[short], samples[long], strict=True)
    ]


def _median(pairs: list[dict], key: str) -> float | None:
    values = [p[key] for p in pairs if p[key] is not None]
    return float(np.median(values)) if values else None


#: Rounds of the interleaved Dask measurement (each: both worker counts and the pool).
DASK_ROUNDS = 5


def dask_rates(s: Strategy, trials: int, work: Path, rounds: int = DASK_ROUNDS) -> dict:
    """Dask with 1 and 2 local workers, interleaved: rates, CPU per trial, trial order.

    ``rounds`` rounds, each a short and a long campaign on one worker, on two (the
        order alternating between rounds) and on the local pool of two: the load a shared
        machine puts on us drifts over a minute, and interleaving gives each worker count
        the same drift. Each worker count gets, each round, the ``LocalCluster`` that
        ``--executor dask`` starts (:func:`sim.campaigns.executors.local_cluster`, its configuration
        included), started first and reached through its address (as ``--dask-address``
        does), so cluster start-up is not timed; a warm-up campaign builds every worker's
        runner. Each round's short and long campaigns difference away what is left (the
        client's connection, the first task); ``speedup`` is the median over rounds of that
        round's two-worker rate over its one-worker rate.

        Beside the rates, CPU per trial: the workers' (all their threads), and this
        process's, which holds the client and the scheduler; and ``steal``, the share of the
        machine's CPU time the hypervisor gave to other guests during the long campaigns (a
        virtual machine's two cores are not two cores when its host is busy: steal rises
        with both busy, and lowers any two-worker speedup by about that share). The local
        pool (its workers' CPU counted when the pool has ended) gives what a trial itself
        costs, p; so on two idle cores two Dask workers reach at most
        ``cpu_speedup_bound = 2 p / (w + c)`` of one (w, c: worker and client-and-scheduler
        CPU per trial with two workers); ``worker_cpu_over_pool`` is w / p (1.0: no overhead
        in the workers).
    """
    from distributed import Client

    from sim.campaigns.executors import local_cluster
    from sim.campaigns.records import read_block

    short = max(1, trials // 5)

    def run(n: int, pids, **kw) -> tuple:
        w0, m0 = _worker_cpu(pids), _machine_ticks()
        wall, cpu = _timed_campaign(s, n, work, **kw)
        steal = _steal(m0, _machine_ticks())
        if kw.get("executor") == "dask":
            rows = read_block(work / f"campaign-{n}-{kw['workers']}" / "trials.csv")["trial"]
            if rows.tolist() != list(range(n)):
                raise SystemExit("bench_sim: Dask rows are not in trial order")
        return wall, cpu, _worker_cpu(pids) - w0, steal

    def pool_run(n: int) -> tuple:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall, cpu, _, steal = run(n, [], workers=2)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the pool's workers, ended
        return wall, cpu, (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime), steal

    samples = {w: {short: [], trials: []} for w in (1, 2, "pool")}
    capacity = []
    for r in range(rounds):
        for w in (1, 2) if r % 2 == 0 else (2, 1):
            # A cluster of its own each time: an idle one beside would cost the other
            # a few percent (its nannies' and workers' housekeeping).
            with local_cluster(w) as cluster:
                address = cluster.scheduler_address
                with Client(address) as c:
                    pids = list(c.run(os.getpid).values())
                kw = {"workers": w, "executor": "dask", "address": address}
                run(2 * w * 64, pids, **kw)  # warm-up: every worker builds its runner
                for n in (short, trials):
                    samples[w][n].append(run(n, pids, **kw))
        for n in (short, trials):
            samples["pool"][n].append(pool_run(n))
        capacity.append(parallel_capacity(0.5))
    per = {w: _differenced(samples[w], short, trials) for w in samples}
    ratios = [b["rate"] / a["rate"] for a, b in zip(per[1], per[2], strict=True)]
    w2, c2 = _median(per[2], "worker_cpu_s"), _median(per[2], "client_cpu_s")
    p = _median(per["pool"], "worker_cpu_s")
    us = 1e6
    return {
        "rounds": rounds,
        "one_worker": _median(per[1], "rate"),
        "two_workers": _median(per[2], "rate"),
        "speedup": float(np.median(ratios)),
        "speedup_per_round": ratios,
        "steal": {"one_worker": _median(per[1], "steal"), "two_workers": _median(per[2], "steal")},
        "parallel_capacity": float(np.median(capacity)),
        "worker_cpu_us_per_trial": [_median(per[1], "worker_cpu_s") * us, w2 * us],
        "client_cpu_us_per_trial": [_median(per[1], "client_cpu_s") * us, c2 * us],
        "cpu_speedup_bound": 2.0 * p / (w2 + c2),
        "worker_cpu_over_pool": w2 / p,
        "local_pool": {
            "two_workers": _median(per["pool"], "rate"),
            "worker_cpu_us_per_trial": p * us,
            "parent_cpu_us_per_trial": _median(per["pool"], "client_cpu_s") * us,
            "steal": _median(per["pool"], "steal"),
        },
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=30_000, help="the long run's trials")
    ap.add_argument("--dask-trials", type=int, default=20_000)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument(
        "--constant",
        default="1000,100000",
        help="two campaign sizes for the constant-cost check ('' skips it)",
    )
    ap.add_argument("--spatial-trials", type=int, default=2000, help="0 skips the spatial part")
    ap.add_argument("--spatial-only", action="store_true", help="time the spatial part alone")
    ap.add_argument("--spatial-plan", help="a stored plan of the plate (skips planning it)")
    ap.add_argument("--out", default=str(ROOT / "runs" / "bench" / "sim.json"))
    args = ap.parse_args(argv)
    s = bench_strategy()
    work = Path(tempfile.mkdtemp(prefix="bench_sim-"))
    if args.spatial_only:
        try:
            out = Path(args.out).with_name("sim_spatial.json")
            spatial = spatial_section(work, args.spatial_trials, args.spatial_plan)
            write_json(out, {"spatial": spatial})
            print(f"wrote {out}")
        finally:
            shutil.rmtree(work, ignore_errors=True)
        return 0
    try:
        plan_path = work / "plan.json"
        s.save(plan_path)
        short = max(1, args.trials // 10)
        cli = differenced_rate(lambda n: cli_seconds(plan_path, n, work), short, args.trials)
        bare = bare_cycle_rate(s, 20_000)
        ratio = cli / bare
        print(f"{PART}, {s.count} probes, one worker:")
        print(f"  probe validate      {cli:9.0f} trials/s ({short} vs {args.trials} trials)")
        print(f"  bare pybullet cycle {bare:9.0f} cycles/s (pose reset + one ray batch)")
        print(f"  ratio               {ratio:9.3f}   (goal >= {GOAL_RATIO})")
        model = model_rate(s, min(args.trials, 10_000))
        print(f"  numpy-model runner  {model:9.0f} trials/s (estimation without pybullet)")
        payload = {
            "part": PART,
            "probes": s.count,
            "trials": [short, args.trials],
            "validate_trials_per_s": cli,
            "bare_cycles_per_s": bare,
            "ratio": ratio,
            "goal_ratio": GOAL_RATIO,
            "model_runner_trials_per_s": model,
        }
        if args.constant:
            small, large = (int(v) for v in args.constant.split(","))
            c = constant_cost(s, plan_path, work, small, large)
            r, rc, m = c["trials_per_s"], c["trials_per_s_cpu"], c["max_rss_mb"]
            print(
                f"  constant cost       {r[0]:9.0f} / {r[1]:.0f} trials/s at {small} / {large} "
                f"trials: {c['rate_ratio']:.3f} (goal within {GOAL_CONSTANT:.0%} of 1)"
            )
            print(
                f"    by CPU time       {rc[0]:9.0f} / {rc[1]:.0f} trials per CPU-s: "
                f"{c['cpu_rate_ratio']:.3f} (start-up {c['startup_s']:.3f} s differenced away)"
            )
            print(
                f"  peak memory         {' / '.join(f'{x:.1f}' for x in m)} MB at "
                f"{' / '.join(map(str, c['rss_trials']))} trials: "
                f"{c['rss_growth_bytes_per_trial']:.0f} bytes a further trial"
            )
            payload["constant_cost"] = c
        if not args.no_dask:
            try:
                d = dask_rates(s, args.dask_trials, work)
            except ImportError:
                print("  dask: not installed")
            else:
                print(
                    f"  dask 1 / 2 workers  {d['one_worker']:9.0f} / {d['two_workers']:.0f} "
                    f"trials/s: {d['speedup']:.2f}x (goal >= {GOAL_DASK}x), rows in trial order"
                )
                rs = d["speedup_per_round"]
                print(
                    f"  per round           {' '.join(f'{x:.2f}' for x in rs)} "
                    f"(median of {d['rounds']} interleaved rounds)"
                )
                st = d["steal"]
                if st["one_worker"] is not None:
                    print(
                        f"  hypervisor steal    {100 * st['one_worker']:8.1f}% / "
                        f"{100 * st['two_workers']:.1f}% of the machine's CPU time "
                        "(1 / 2 workers; taken by other guests)"
                    )
                print(
                    f"  two busy processes  {d['parallel_capacity']:9.2f}x one "
                    "(what this machine's other load leaves for two workers)"
                )
                wc, cc, lp = (
                    d["worker_cpu_us_per_trial"],
                    d["client_cpu_us_per_trial"],
                    d["local_pool"],
                )
                print(
                    f"  dask CPU per trial  workers {wc[0]:.1f} / {wc[1]:.1f} us, client+scheduler "
                    f"{cc[0]:.1f} / {cc[1]:.1f} us (1 / 2 workers): at most "
                    f"{d['cpu_speedup_bound']:.2f}x on two idle cores"
                )
                print(
                    f"  dask worker / pool  {d['worker_cpu_over_pool']:9.2f}x the CPU a trial "
                    "costs a local pool worker (same run)"
                )
                print(
                    f"  local pool (2)      workers {lp['worker_cpu_us_per_trial']:.1f} us, "
                    f"parent {lp['parent_cpu_us_per_trial']:.1f} us a trial; "
                    f"{lp['two_workers']:.0f} trials/s"
                )
                payload["dask"] = {**d, "trials": args.dask_trials, "goal_speedup": GOAL_DASK}
        if args.spatial_trials:
            payload["spatial"] = spatial_section(work, args.spatial_trials, args.spatial_plan)
        write_json(args.out, payload)
        print(f"wrote {args.out}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
