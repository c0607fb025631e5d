"""The nearest-rank percentile: its definition, checked against a sort, and numpy's own."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from saip_common.percentiles import nearest_rank, nearest_rank_sorted

WINDOWS = arrays(np.float64, st.integers(1, 300),
                 elements=st.floats(-1e3, 1e3, allow_nan=False))
PERCENTS = st.lists(st.floats(0.01, 100.0), min_size=1, max_size=4)


@given(WINDOWS, PERCENTS)
def test_each_is_the_smallest_value_with_p_percent_at_or_below_it(values: np.ndarray,
                                                                  percents: list[float]) -> None:
    """The definition itself, not the rank formula the implementation uses."""
    got = nearest_rank(values, percents)
    for p, v in zip(percents, got, strict=True):
        assert v in values
        assert np.count_nonzero(values <= v) >= p / 100.0 * values.size  # p % at or below
        smaller = values[values < v]
        assert all(np.count_nonzero(values <= u) < p / 100.0 * values.size for u in smaller)


@given(WINDOWS)
def test_it_is_numpys_inverted_cdf_percentile(values: np.ndarray) -> None:
    """numpy names this definition ``inverted_cdf`` (Hyndman and Fan's first)."""
    percents = [50.0, 99.0, 100.0]
    expected = np.percentile(values, percents, method="inverted_cdf")
    assert nearest_rank(values, percents) == pytest.approx(list(expected), abs=0.0)


@given(WINDOWS, PERCENTS)
def test_a_sorted_list_gives_the_same_percentiles(values: np.ndarray,
                                                  percents: list[float]) -> None:
    assert nearest_rank_sorted(sorted(values.tolist()), percents) == nearest_rank(values,
                                                                                  percents)


def test_an_empty_window_is_refused() -> None:
    with pytest.raises(ValueError, match="no values"):
        nearest_rank(np.zeros(0), [50.0])
    with pytest.raises(ValueError, match="no values"):
        nearest_rank_sorted([], [50.0])
