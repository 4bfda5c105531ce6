"""trials.csv bookkeeping: the trials still to run, listed in bounded memory."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import sim.campaigns.records as records
from sim.campaigns.records import TrialLog


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 300),
    st.integers(1, 40),
    st.integers(1, 50),
    st.floats(0.0, 1.0),
    st.integers(0, 2**32 - 1),
)
def test_todo_chunks_are_todo_cut_in_pieces_across_windows(
    tmp_path_factory, n, size, window, p, seed
):
    records._TODO_WINDOW, saved = window, records._TODO_WINDOW  # windows of a few trials
    try:
        path = tmp_path_factory.mktemp("log") / "trials.csv"
        with TrialLog(path, n) as log:
            log.done[:] = np.random.default_rng(seed).random(n) < p
            todo = log.todo()
            chunks = list(log.todo_chunks(size))
            assert log.remaining() == len(todo)
    finally:
        records._TODO_WINDOW = saved
    expect = [todo[i : i + size] for i in range(0, len(todo), size)]
    assert [c.tolist() for c in chunks] == [c.tolist() for c in expect]


# The headers trials.csv files have had since planar and spatial plans: literals, not
# computed, so that a change to how columns are named from a kind breaks this test.
PLANAR_HEADER = (
    "trial,x_true,y_true,theta_true,x_est,y_est,theta_est,error,gamma,ratio,consistent,"
    "gamma_certified,outside_noise,violation,missing,model_gap\r\n"
)
SPATIAL_HEADER = (
    "trial,x_true,y_true,z_true,rx_true,ry_true,rz_true,x_est,y_est,z_est,rx_est,ry_est,"
    "rz_est,error,gamma,ratio,consistent,gamma_certified,outside_noise,violation,missing,"
    "model_gap\r\n"
)


def test_every_kinds_columns_are_the_headers_files_already_have():
    from planner.kinds import CONVEYOR, KINDS, PLANAR, SPATIAL
    from sim.campaigns.rows import trial_fields

    want = {PLANAR: PLANAR_HEADER, SPATIAL: SPATIAL_HEADER, CONVEYOR: PLANAR_HEADER}
    assert set(KINDS) == set(want)  # a new kind needs its header held here too
    for kind, header in want.items():
        assert records.header_for(trial_fields(kind.pose)) == header, kind.name
    assert records.HEADER == PLANAR_HEADER


def test_one_record_type_reads_back_each_layout(tmp_path):
    from planner.kinds import SPATIAL
    from sim.campaigns.rows import TrialBlock, TrialRecord

    got = {}
    for name, block in [
        ("planar", TrialBlock.empty()),
        ("spatial", TrialBlock.empty(SPATIAL.pose)),
    ]:
        cols = {k: np.full(2, 0.5) for k in block.fields}
        cols["trial"] = [0, 1]
        path = tmp_path / f"{name}.csv"
        with TrialLog(path, trials=2, fields=block.fields) as log:
            b = TrialBlock(cols, block.fields)
            log.append(records.Chunk(b, records.format_rows(b)))
        back = records.read_block(path)
        assert back.fields == block.fields and back.pose.name == name
        got[name] = back.records()
    assert {type(r) for rs in got.values() for r in rs} == {TrialRecord}
    assert got["planar"][1].theta_true == 0.5 and got["spatial"][1].rz_est == 0.5
    assert got["spatial"][0].row()["trial"] == 0 and not hasattr(got["planar"][0], "z_true")
