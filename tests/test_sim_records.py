"""trials.csv bookkeeping: the trials still to run, listed in bounded memory."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import sim.records as records
from sim.records import TrialLog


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
