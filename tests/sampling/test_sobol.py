"""The direct-indexing Sobol' points equal scipy's engine, bit for bit."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.stats import qmc

import singscan.sampling.sobol as sobol


@pytest.mark.parametrize(("d", "seed"), [(1, 0), (2, 7), (6, 1), (7, 12345)])
def test_points_equal_scipy_from_the_start(d, seed):
    engine = qmc.Sobol(d=d, scramble=True, seed=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        expected = engine.random(3000)
    assert np.array_equal(sobol.points(d, seed, 0, 3000), expected)


def test_points_equal_scipy_after_fast_forward():
    engine = qmc.Sobol(d=6, scramble=True, seed=4)
    engine.fast_forward(70_001)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        expected = engine.random(513)
    assert np.array_equal(sobol.points(6, 4, 70_001, 70_514), expected)


def test_points_lie_in_the_unit_cube_and_are_balanced():
    x = sobol.points(3, 2, 0, 1024)
    assert x.shape == (1024, 3) and (x >= 0).all() and (x < 1).all()
    # A (t, m, s)-net: each half of each axis holds exactly half the points.
    assert ((x < 0.5).sum(axis=0) == 512).all()


def test_bad_range_is_refused():
    with pytest.raises(ValueError, match="start, stop"):
        sobol.points(2, 0, 5, 4)
