"""singscan._util.median against the definition and against np.median."""

from __future__ import annotations

import numpy as np
import pytest

from singscan._util.median import median


def test_odd_and_even_counts_by_hand():
    assert median(np.array([3.0, 1.0, 2.0])) == 2.0
    assert median(np.array([4.0, 1.0, 3.0, 2.0])) == 2.5
    np.testing.assert_array_equal(median(np.array([[1.0, 9.0], [3.0, 5.0]])), [2.0, 7.0])


@pytest.mark.parametrize("n", [1, 2, 7, 8, 101])
def test_same_bits_as_numpy(n):
    a = np.random.default_rng(n).normal(size=(n, 4)) * 10.0 ** np.arange(-3, 1)
    np.testing.assert_array_equal(median(a), np.median(a, axis=0))


def test_empty_is_refused():
    with pytest.raises(ValueError, match="at least one"):
        median(np.empty((0, 3)))
