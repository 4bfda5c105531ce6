"""The summary's streaming quantiles against numpy's exact ones, and its flat memory."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sim.campaigns.summary import QUANTILE_RELATIVE_ERROR, QuantileSketch, SummaryAccumulator
from sim.campaigns.trial import CSV_FIELDS, TrialBlock

A = QUANTILE_RELATIVE_ERROR
#: The stated bound, plus float rounding of the bin keys (~1e-16 relative per key).
TOL = A * (1.0 + 1e-9)

values = arrays(
    float,
    st.integers(1, 400),
    elements=st.one_of(
        st.just(0.0),
        st.floats(1e-4, 1e4, allow_nan=False, allow_infinity=False),  # within the bin cap
    ),
)
quantiles = st.one_of(st.sampled_from([0.0, 0.5, 0.99, 1.0]), st.floats(0.0, 1.0))


@settings(max_examples=300, deadline=None)
@given(values, quantiles)
def test_quantiles_are_within_the_stated_relative_error_of_numpys(x, q):
    sk = QuantileSketch()
    sk.add(x)
    exact = float(np.quantile(x, q))
    got = sk.quantile(q)
    assert abs(got - exact) <= TOL * exact
    assert (sk.min, sk.max, sk.count) == (x.min(), x.max(), x.size)


@settings(max_examples=100, deadline=None)
@given(values, st.lists(st.integers(0, 400), max_size=5), quantiles)
def test_any_grouping_of_the_values_gives_the_same_quantiles(x, cuts, q):
    whole = QuantileSketch()
    whole.add(x)
    parts = QuantileSketch()
    for piece in np.split(x, sorted(c % (x.size + 1) for c in cuts)):
        parts.add(piece)
    assert parts.quantile(q) == whole.quantile(q)


def test_the_error_bound_is_reached_but_not_passed():
    # Values spread over every position inside their bins: the worst one sits at a bin's edge.
    x = np.geomspace(0.01, 10.0, 20_001)
    sk = QuantileSketch()
    sk.add(x)
    qs = np.linspace(0.001, 0.999, 401)
    rel = np.abs(np.array([sk.quantile(q) for q in qs]) / np.quantile(x, qs) - 1.0)
    assert rel.max() <= TOL
    assert rel.max() > 0.5 * A  # a bound far above the real error would be no statement


def test_memory_is_bounded_by_the_spread_of_values_not_their_count():
    rng = np.random.default_rng(3)
    sk = QuantileSketch()
    for _ in range(50):
        sk.add(rng.uniform(0.01, 1.0, 20_000))
    bins = math.ceil(math.log(100.0) / math.log((1 + A) / (1 - A))) + 1
    assert sk.count == 10**6
    assert sk._counts.size <= bins


def test_past_the_bin_cap_only_the_smallest_values_lose_accuracy():
    sk = QuantileSketch(relative_error=0.01)
    x = np.concatenate([np.full(10, 1e-300), np.geomspace(1.0, 100.0, 991)])
    sk.add(x[:500])
    sk.add(x[500:])
    assert sk._counts.size <= sk.MAX_BINS
    for q in (0.5, 0.99):
        exact = np.quantile(x, q)
        assert abs(sk.quantile(q) - exact) <= 0.01 * (1 + 1e-9) * exact


@pytest.mark.parametrize("first", [[1e-14, 1.1e-14], [1.0, 1.001, 1.002]])
def test_a_later_block_far_above_every_earlier_value_folds_them(first):
    # Review: a block more than MAX_BINS bins above all earlier ones crashed the regrid.
    sk = QuantileSketch()
    sk.add(np.array(first))
    top = first[0] * float(sk._gamma) ** (2 * sk.MAX_BINS)
    sk.add(np.array([top]))
    assert sk.count == len(first) + 1 and sk.max == top and sk.quantile(1.0) == top
    assert sk._counts.sum() == sk.count - sk.zeros
    assert sk._counts.size <= sk.MAX_BINS
    assert sk.quantile(0.0) == min(first)  # the minimum is kept exactly


@pytest.mark.parametrize("bad", [[-1.0], [np.nan], [np.inf]])
def test_values_it_cannot_count_are_a_value_error(bad):
    with pytest.raises(ValueError, match="non-negative"):
        QuantileSketch().add(np.array(bad))


def test_an_empty_sketch_has_no_quantile_and_bad_arguments_are_refused():
    assert QuantileSketch().quantile(0.5) is None
    with pytest.raises(ValueError, match="q must be"):
        QuantileSketch().quantile(1.5)
    with pytest.raises(ValueError, match="relative_error"):
        QuantileSketch(0.0)


def _block(ratio):
    n = len(ratio)
    cols = {k: np.zeros(n) for k in CSV_FIELDS}
    cols.update(trial=np.arange(n), ratio=ratio, consistent=np.ones(n, bool))
    cols.update(gamma=np.ones(n), gamma_certified=np.full(n, 2.0), error=np.nan_to_num(ratio))
    return TrialBlock(cols)


def test_the_summary_statistics_match_numpy_on_the_finite_ratios():
    rng = np.random.default_rng(5)
    ratio = rng.gamma(2.0, 0.2, 5000)
    ratio[::97] = np.nan  # trials without an estimate
    acc = SummaryAccumulator()
    for lo in range(0, 5000, 700):
        acc.add(_block(ratio[lo : lo + 700]))
    stats, finite = acc.stats(), ratio[np.isfinite(ratio)]
    assert stats["max_ratio"] == finite.max()
    assert abs(stats["median_ratio"] / np.median(finite) - 1) <= TOL
    assert abs(stats["p99_ratio"] / np.percentile(finite, 99) - 1) <= TOL
