"""Campaigns: resumption after any interruption, refused mixes, the summary, executors."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.campaigns.campaign import read_trials, run_campaign
from sim.campaigns.integrity import simulate_kill
from sim.campaigns.records import HEADER
from sim.campaigns.trial import CSV_FIELDS
from sim.errors import SimError
from sim.physics.beams import NoiseModel

TRIALS = 40
CHUNK = 6


@pytest.fixture(scope="module")
def full_run(rectangle, tmp_path_factory):
    """An uninterrupted campaign, to compare interrupted ones with."""
    out = tmp_path_factory.mktemp("full")
    summary = run_campaign(rectangle, TRIALS, out, seed=7, progress=False, chunk=CHUNK)
    return out, summary


def _without_rate(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "trials_per_s"}


def _resume_after_cut(rectangle, full_run, tmp_path, cut: int, workers: int = 1) -> bytes:
    full, summary = full_run
    text = (full / "trials.csv").read_bytes()
    out = tmp_path / "cut"
    shutil.copytree(full, out)
    simulate_kill(out, cut)  # the file cut there, campaign.json as a kill leaves it
    assert (out / "trials.csv").read_bytes() == text[:cut]
    again = run_campaign(
        rectangle, TRIALS, out, seed=7, progress=False, chunk=CHUNK, workers=workers
    )
    assert _without_rate(again) == _without_rate(summary)
    return (out / "trials.csv").read_bytes()


def test_rows_are_in_trial_order_with_the_documented_columns(full_run):
    full, summary = full_run
    with (full / "trials.csv").open() as f:
        header = next(csv.reader(f))
    assert header == CSV_FIELDS
    assert [r["trial"] for r in read_trials(full / "trials.csv")] == list(range(TRIALS))
    assert summary["trials"] == TRIALS and summary["violations"] == 0


def test_a_row_torn_inside_its_last_field_is_run_again(rectangle, full_run, tmp_path):
    """A kill after a row's last field began but before its line end: the row is redone."""
    full, _ = full_run
    text = (full / "trials.csv").read_bytes()
    lines = text.splitlines(keepends=True)
    cut = sum(map(len, lines[:31])) - 4  # row 30 loses its line end and a digit or two
    assert not text[:cut].endswith(b"\n")
    assert _resume_after_cut(rectangle, full_run, tmp_path, cut) == text


def test_interrupted_campaign_resumes_with_several_workers(rectangle, full_run, tmp_path):
    full, _ = full_run
    text = (full / "trials.csv").read_bytes()
    cut = len(text) // 3
    assert _resume_after_cut(rectangle, full_run, tmp_path, cut, workers=2) == text


@settings(
    max_examples=8,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(fraction=st.floats(0.0, 1.0))
def test_resuming_after_a_cut_at_any_byte_gives_the_uninterrupted_file(
    rectangle, full_run, tmp_path, fraction
):
    full, _ = full_run
    text = (full / "trials.csv").read_bytes()
    cut = round(fraction * len(text))
    target = Path(tempfile.mkdtemp(dir=tmp_path))
    assert _resume_after_cut(rectangle, full_run, target, cut) == text


def test_a_finished_campaign_is_not_run_again(rectangle, full_run, tmp_path):
    full, summary = full_run
    out = tmp_path / "again"
    shutil.copytree(full, out)
    again = run_campaign(rectangle, TRIALS, out, seed=7, progress=False)
    assert again["trials_per_s"] is None  # nothing new was run
    assert _without_rate(again) == _without_rate(summary)


def test_fewer_trials_than_the_rows_on_disk_are_refused(rectangle, full_run, tmp_path):
    # Issue 23: a summary of 10 trials beside 40 rows on disk contradicted them (a
    # violation among trials 10-39 vanished from summary.json). Refused instead.
    full, summary = full_run
    out = tmp_path / "longer"
    shutil.copytree(full, out)
    with pytest.raises(SimError, match=f"holds {TRIALS} trials: a summary of --trials 10"):
        run_campaign(rectangle, 10, out, seed=7, progress=False)
    assert json.loads((out / "summary.json").read_text()) == summary  # untouched
    assert len(read_trials(out / "trials.csv")) == TRIALS


def test_a_malformed_row_before_the_end_is_refused(rectangle, full_run, tmp_path):
    full, _ = full_run
    out = tmp_path / "bad"
    shutil.copytree(full, out)
    lines = (out / "trials.csv").read_bytes().splitlines(keepends=True)
    lines[5] = b"5,oops\r\n"
    (out / "trials.csv").write_bytes(b"".join(lines))
    with pytest.raises(SimError, match="line 6 is not a trials.csv row"):
        run_campaign(rectangle, TRIALS, out, seed=7, progress=False)
    (out / "trials.csv").write_text("a,b,c\r\n")
    with pytest.raises(SimError, match="other columns"):
        run_campaign(rectangle, TRIALS, out, seed=7, progress=False)


def _replanned(s, **changes):
    """The same probes with other plan settings (as a plan file edited by hand)."""
    return dataclasses.replace(s, **changes)


@pytest.mark.parametrize(
    "change, word",
    [
        ({"seed": 2}, "seed"),
        ({"noise": ("gaussian", 0.0, 0.0)}, "noise"),
        ({"noise": ("uniform", 0.001, 0.0)}, "bias"),
        ({"noise": ("uniform", 0.0, 0.1)}, "dropout"),
        ({"mode": "binary"}, "mode"),
        ({"pose": "settle"}, "pose"),
        ({"estimator": "minimax"}, "estimator"),
        ({"plan": {"sigma": 0.25}}, "sigma"),
        ({"plan": {"norm": "inf"}}, "norm"),
        ({"plan": {"sigma": 0.25, "norm": "1"}}, "sigma, norm"),
        ({"plan": {"eps": 0.02}}, "eps"),
    ],
)
def test_resuming_with_any_other_setting_is_refused(rectangle, tmp_path, change, word):
    run_campaign(rectangle, 5, tmp_path, seed=1, progress=False)
    s = _replanned(rectangle, **change.get("plan", {}))
    kwargs = {k: v for k, v in change.items() if k not in ("plan", "noise")}
    if "noise" in change:
        kind, bias, dropout = change["noise"]
        kwargs["noise"] = NoiseModel(s.eps, kind, bias, dropout)
    kwargs.setdefault("seed", 1)
    with pytest.raises(SimError, match=f"other {word}") as info:
        run_campaign(s, 10, tmp_path, progress=False, **kwargs)
    assert "\n" not in str(info.value)
    assert run_campaign(rectangle, 10, tmp_path, seed=1, progress=False)["trials"] == 10


def test_resuming_with_other_probes_is_refused(rectangle, tmp_path):
    run_campaign(rectangle, 5, tmp_path, progress=False)
    other = _replanned(rectangle, probes=rectangle.probes[::-1])
    with pytest.raises(SimError, match="different plan"):
        run_campaign(other, 5, tmp_path, progress=False)


def test_trials_without_their_settings_are_refused(rectangle, tmp_path):
    (tmp_path / "trials.csv").write_text(HEADER + "0" + ",0" * (len(CSV_FIELDS) - 1) + "\r\n")
    with pytest.raises(SimError, match="without plan.json"):
        run_campaign(rectangle, 5, tmp_path, progress=False)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"trials": 0}, "trials"),
        ({"workers": 0}, "workers"),
        ({"chunk": 0}, "chunk"),
        ({"seed": -1}, "seed"),
        ({"executor": "ray"}, "executor"),
        ({"mode": "laser"}, "mode"),
        ({"pose": "thrown"}, "pose"),
        ({"estimator": "guess"}, "estimator"),
    ],
)
def test_bad_campaign_arguments_are_one_line_sim_errors(rectangle, tmp_path, kwargs, word):
    args = {"trials": 5, **kwargs}
    with pytest.raises(SimError, match=word):
        run_campaign(rectangle, out_dir=tmp_path, progress=False, **args)
    assert not (tmp_path / "trials.csv").exists()


def test_summary_json_is_the_returned_summary(full_run):
    full, summary = full_run
    assert json.loads((full / "summary.json").read_text()) == summary
    assert json.loads((full / "campaign.json").read_text())["noise"]["kind"] == "uniform"


def test_dask_executor_gives_the_same_rows_in_the_same_order(rectangle, full_run, tmp_path):
    import distributed  # noqa: F401  (declared in [test])

    full, _ = full_run
    run_campaign(
        rectangle, TRIALS, tmp_path, seed=7, workers=2, progress=False, chunk=7, executor="dask"
    )
    assert (tmp_path / "trials.csv").read_bytes() == (full / "trials.csv").read_bytes()


def test_validate_cli_writes_outputs_and_rejects_bad_input(tmp_path, capsys):
    from probe_cli.main import main

    out = tmp_path / "v"
    assert main(["validate", "rectangle", "--trials", "30", "--out", str(out)]) == 0
    for f in ("plan.json", "trials.csv", "summary.json", "ratio_hist.png", "plan.png"):
        assert (out / f).exists()
    capsys.readouterr()
    assert main(["validate", "rectangle", "--trials", "0", "--out", str(tmp_path / "z")]) == 2
    assert (
        main(["validate", "star", "--plan", str(out / "plan.json"), "--out", str(tmp_path / "y")])
        == 2
    )
    err = capsys.readouterr().err
    assert "trials" in err and "made for part" in err


def test_unreachable_dask_address_is_one_line_exit_2(tmp_path, capsys):
    import distributed  # noqa: F401  (declared in [test])

    from probe_cli.main import main

    argv = ["validate", "rectangle", "--trials", "5", "--executor", "dask"]
    argv += ["--dask-address", "tcp://127.0.0.1:9", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler" in err and err.count("\n") == 1


def test_grid_runs_every_cell_and_rejects_bad_configs(tmp_path):
    from sim.campaigns.grid import load_config, run_grid

    cfg = {
        "out": str(tmp_path),
        "trials": 12,
        "parts": ["rectangle", "star"],
        "sigma": 0.3,
        "noise": ["uniform", "gaussian"],
    }
    rows = run_grid(cfg, progress=False)
    assert len(rows) == 4 and all(r["violations"] == 0 and r["trials"] == 12 for r in rows)
    assert (tmp_path / "campaigns.csv").exists() and (tmp_path / "error_vs_gamma_all.png").exists()
    # Resuming the grid re-reads the finished cells instead of redoing them.
    again = run_grid(cfg, progress=False)
    assert [r["trials"] for r in again] == [12] * 4
    assert all(r["trials_per_s"] is None for r in again)
    for bad, message in [
        ({"bogus": 1}, "unknown setting"),
        ({"trials": 0}, "trials"),
        ({"noise": ["loud"]}, "noise"),
        ({"parts": []}, "empty"),
        ({"executor": "ray"}, "executor"),
    ]:
        with pytest.raises(SimError, match=message):
            load_config(bad)


def test_rows_parsed_by_columns_are_the_rows_parsed_one_by_one(full_run, tmp_path):
    """The numpy column parse gives what the line-by-line one does, NaN and inf included,
    and the rows compare equal to plain dicts of Python values."""
    from sim.campaigns.records import _parse_slowly, read_block

    full, _ = full_run
    lines = (full / "trials.csv").read_bytes().decode().split("\r\n")[1:-1]
    fields = lines[3].split(",")
    fields[CSV_FIELDS.index("x_est")], fields[CSV_FIELDS.index("y_est")] = "nan", "-inf"
    lines[3] = ",".join(fields)
    path = tmp_path / "trials.csv"
    path.write_bytes((HEADER + "".join(line + "\r\n" for line in lines)).encode())
    fast = read_block(path)
    slow = _parse_slowly(lines, 2, path)
    for k in CSV_FIELDS:
        assert fast[k].dtype == slow[k].dtype, k
        assert np.array_equal(fast[k], slow[k], equal_nan=fast[k].dtype.kind == "f"), k
    assert np.isnan(fast["x_est"][3]) and fast["y_est"][3] == -np.inf
    rows = read_trials(path)
    plain = [r.row() for r in slow.records()]
    assert len(rows) == len(plain) and list(rows)[5] == plain[5] and rows[-1] == plain[-1]
    assert all(type(rows[0][k]) is type(plain[0][k]) for k in CSV_FIELDS)
    assert rows[5:9] == plain[5:9]


def test_the_error_scatter_keeps_the_worst_trials_and_is_bounded():
    from sim.campaigns.plots import scatter_subset

    rng = np.random.default_rng(0)
    ratio = rng.random(50_000)
    ratio[123] = np.nan
    pick = scatter_subset(ratio, most=1000)
    assert len(pick) <= 1000 and len(np.unique(pick)) == len(pick)
    worst = np.argsort(-np.where(np.isnan(ratio), np.inf, ratio))[:500]
    assert set(worst.tolist()) <= set(pick.tolist()) and 123 in pick


def test_dask_address_runs_on_a_users_cluster_like_a_local_run(rectangle, tmp_path):
    """A scheduler started apart (as ``dask scheduler`` / ``dask worker`` would), then
    ``probe validate --executor dask --dask-address`` from a shell: the same rows as a
    local run, in trial order, and the cluster is left running for its owner."""
    import subprocess
    import sys

    import distributed

    plan_path = tmp_path / "plan.json"
    rectangle.save(plan_path)
    local = run_campaign(rectangle, 30, tmp_path / "local", seed=3, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        argv = [sys.executable, "-m", "probe_cli", "validate", "rectangle"]
        argv += ["--plan", str(plan_path), "--trials", "30", "--seed", "3"]
        argv += ["--executor", "dask", "--dask-address", cluster.scheduler_address]
        argv += ["--out", str(tmp_path / "remote")]
        done = subprocess.run(argv, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        with distributed.Client(cluster.scheduler_address, timeout="10s") as client:
            assert len(client.scheduler_info()["workers"]) == 2  # still up after the run
        # Chunks are cut for the cluster's workers, not for --workers (1 by default).
        from sim.campaigns.executors import WorkerInit, open_executor

        init = WorkerInit.of(rectangle, NoiseModel(rectangle.eps))
        with open_executor("dask", 1, cluster.scheduler_address, init) as run:
            assert run.workers == 2
    remote = json.loads((tmp_path / "remote" / "summary.json").read_text())
    assert _without_rate(remote) == _without_rate(local)
    text = (tmp_path / "remote" / "trials.csv").read_bytes()
    assert text == (tmp_path / "local" / "trials.csv").read_bytes()
    assert [r["trial"] for r in read_trials(tmp_path / "remote" / "trials.csv")] == list(range(30))


def test_the_streamed_scatter_picks_what_the_whole_campaign_would():
    """Block by block, the plot keeps exactly scatter_subset's trials of the whole run."""
    from sim.campaigns.plots import _PLOT_COLUMNS, _Picked, scatter_subset

    rng = np.random.default_rng(1)
    n, most = 30_000, 1000
    cols = {k: rng.random(n) for k in _PLOT_COLUMNS}
    cols["trial"] = np.arange(n)
    cols["ratio"][[5, 17_000]] = np.nan
    cols["ratio"][100:140] = 0.999  # ties among the worst
    picked = _Picked(n, most)
    for lo in range(0, n, 4096):
        picked.add({k: v[lo : lo + 4096] for k, v in cols.items()})
    got = picked.columns()
    want = scatter_subset(cols["ratio"], most)
    assert got["trial"].astype(int).tolist() == want.tolist()
    assert got["x_est"].tolist() == cols["x_est"][want].tolist()


def test_campaign_plots_stream_the_file(rectangle, full_run, tmp_path):
    from sim.campaigns.plots import plot_campaign
    from sim.campaigns.records import TrialRows

    full, summary = full_run
    rows = read_trials(full / "trials.csv")
    assert isinstance(rows, TrialRows) and rows._block is None  # nothing read yet
    paths = plot_campaign(rows, summary, tmp_path, strategy=rectangle)
    assert rows._block is None  # streamed, not loaded
    assert [p.name for p in paths] == ["ratio_hist.png", "error_in_s.png"]
    assert all(p.stat().st_size > 0 for p in paths)
    (tmp_path / "listed").mkdir()
    listed = plot_campaign(list(rows), summary, tmp_path / "listed")
    assert listed == [tmp_path / "listed" / "ratio_hist.png"] and listed[0].exists()


def test_a_task_of_several_ray_batches_gives_the_rows_of_one_batch_each(
    rectangle, full_run, monkeypatch
):
    """Dask tasks span several ray batches, run one block each: the same rows."""
    import sim.campaigns.executors as ex
    from sim.campaigns.records import format_rows

    full, _ = full_run
    # Batches of 4 trials: 40 trials are 10 blocks inside one task.
    monkeypatch.setattr(ex, "MAX_RAYS_PER_BATCH", 4 * rectangle.count)
    init = ex.WorkerInit.of(rectangle, NoiseModel(rectangle.eps))
    runner = init.build()
    try:
        chunk = ex._chunk(runner, 7, np.arange(TRIALS))
    finally:
        runner.close()
    body = (full / "trials.csv").read_bytes().split(b"\r\n", 1)[1]
    assert chunk.text.encode() == body == format_rows(chunk.block).encode()


def test_chunks_are_equal_and_full_for_one_worker_and_balanced_for_several():
    from sim.campaigns.campaign import MIN_CHUNK, chunk_size
    from sim.physics.scene import MAX_RAYS_PER_BATCH

    for probes, todo in [(10, 1000), (10, 2000), (3, 10**5), (40, 7777), (10, 1)]:
        most = MAX_RAYS_PER_BATCH // probes
        size = chunk_size(probes, todo, 1)
        n = -(-todo // size)
        assert size <= most and n == -(-todo // most)  # as few chunks as batches allow
        assert todo - (n - 1) * size >= size - n  # the last one hardly shorter
        dask = chunk_size(probes, todo, 2, batches=8)
        assert dask <= 8 * most and (dask >= min(MIN_CHUNK, -(-todo // 2)) or dask == most)


def test_clusters_started_here_run_with_the_campaign_configuration():
    import dask
    import distributed

    from sim.campaigns.executors import DASK_CONFIG, local_cluster

    with local_cluster(1) as cluster, distributed.Client(cluster) as client:
        seen = client.run(lambda: {k: dask.config.get(k) for k in DASK_CONFIG})
        env = client.run(lambda: os.environ.get("MALLOC_MMAP_THRESHOLD_"))
    assert list(seen.values()) == [DASK_CONFIG]
    assert list(env.values()) == [str(DASK_CONFIG[_MMAP])]


_MMAP = "distributed.nanny.pre-spawn-environ.MALLOC_MMAP_THRESHOLD_"


def test_a_cluster_started_beside_another_prints_no_port_warning():
    """Dask's scheduler takes port 8787 for its HTTP routes unless told otherwise, and a
    second cluster on the host (two campaigns at once) warned that it was in use."""
    import socket
    import warnings

    import distributed  # noqa: F401  (declared in [test])

    from sim.campaigns.executors import local_cluster

    with socket.socket() as taken:
        try:  # 8787 taken, by us or by whatever holds it already
            taken.bind(("127.0.0.1", 8787))
            taken.listen()
        except OSError:
            pass
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            with local_cluster(1) as cluster:
                assert cluster.scheduler_address.startswith("tcp://")
    assert [str(w.message) for w in seen] == []


def test_a_refused_dask_address_fails_at_once():
    import socket
    import time

    from sim.campaigns.executors import _refused

    with socket.socket() as s:  # a port just freed: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    with pytest.raises(ConnectionRefusedError):
        _refused(f"tcp://127.0.0.1:{port}")
    assert time.perf_counter() - t0 < 2.5  # Dask's own client waits its whole 5 s
    _refused("tls://127.0.0.1:1")  # other schemes are Dask's to judge
