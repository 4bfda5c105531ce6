"""Trials per second (read + estimate) in one process: pybullet beside the numpy model.

For strategies of 6, 20 and 100 probes on random parts of 10 ... 10^4 edges, times
``TrialRunner.run_many`` over a batch of trials with readings from pybullet ray tests,
and with readings from the exact numpy reading model, in the same run. The target:
at least 2000 trials/s for a 10-probe strategy on a 100-edge part.

Usage: python scripts/bench_sim.py [--trials 2000] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, write_json  # noqa: E402

from planner.displacement import gamma  # noqa: E402
from planner.part import Part  # noqa: E402
from planner.probes import candidates  # noqa: E402
from planner.strategy import Strategy  # noqa: E402
from sim.beams import NoiseModel  # noqa: E402
from sim.trial import TrialRunner  # noqa: E402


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


def rate(strategy: Strategy, engine: str, trials: int) -> tuple[float, int]:
    runner = TrialRunner(strategy, NoiseModel(strategy.eps), engine=engine)
    seqs = np.random.SeedSequence(0).spawn(trials)
    rngs = [np.random.default_rng(s) for s in seqs]
    runner.run_many(range(10), rngs[:10])  # warm up
    t0 = time.perf_counter()
    records = []
    for lo in range(0, trials, 500):
        records += runner.run_many(range(lo, min(lo + 500, trials)), rngs[lo : lo + 500])
    elapsed = time.perf_counter() - t0
    runner.close()
    return trials / elapsed, sum(r.violation for r in records)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=2000)
    ap.add_argument("--out", default="bench-results/bench_sim.json")
    args = ap.parse_args(argv)
    rows = []
    for n in (10, 100, 1000, 10_000):
        part = Part.builtin(f"random:{n}:1:star")
        sigma = min(0.5, 0.05 * float(part.edge_lengths.mean()))
        for k in (6, 10, 20, 100):
            s = strategy_with(part, k, sigma, sigma / 20)
            if s is None or not np.isfinite(s.gamma):
                continue
            pb, v_pb = rate(s, "pybullet", args.trials)
            model, v_m = rate(s, "model", args.trials)
            rows.append(
                {
                    "edges": n,
                    "probes": s.count,
                    "pybullet_trials_per_s": pb,
                    "model_trials_per_s": model,
                    "violations": v_pb + v_m,
                }
            )
            print(
                f"  {n} edges, {s.count} probes: pybullet {pb:.0f}/s, model {model:.0f}/s",
                flush=True,
            )
    print_table(
        rows, ["edges", "probes", "pybullet_trials_per_s", "model_trials_per_s", "violations"]
    )
    target = [r for r in rows if r["edges"] == 100 and r["probes"] == 10]
    if target:
        rate_10 = target[0]["pybullet_trials_per_s"]
        print(f"10 probes, 100 edges: {rate_10:.0f} trials/s (target >= 2000)")
    write_json(args.out, {"trials": args.trials, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
