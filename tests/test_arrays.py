"""panav._arrays: the per-column reductions are numpy's own, value for value."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from panav._arrays import column_max, column_min

_tall = st.sampled_from([np.float32, np.float64, np.int64]).flatmap(
    lambda dt: arrays(dt, st.tuples(st.integers(1, 50), st.integers(1, 4)),
                      elements=st.floats(-1e6, 1e6, width=32) if dt != np.int64 else st.integers(-10**9, 10**9)))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(_tall)
def test_column_min_and_max_are_numpys_reductions_over_rows(a):
    for ours, theirs in ((column_min(a), a.min(axis=0)), (column_max(a), a.max(axis=0))):
        assert ours.dtype == theirs.dtype and ours.shape == theirs.shape
        assert np.array_equal(ours, theirs)


def test_a_nan_in_a_column_is_that_columns_answer_as_in_numpy():
    a = np.array([[1.0, 2.0], [np.nan, 0.5], [3.0, 1.0]], np.float32)
    assert np.array_equal(column_min(a), a.min(axis=0), equal_nan=True)
    assert np.array_equal(column_max(a), a.max(axis=0), equal_nan=True)
