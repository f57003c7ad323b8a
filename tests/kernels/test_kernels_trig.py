"""The vectorised sin/cos of :mod:`singscan.kernels.trig` (and the compiled
copy of the same polynomials) against libm, to 4e-16 absolute."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kernels_support import HAVE_NUMBA
from singscan.kernels.backend import numba_module
from singscan.kernels.trig import sincos

ANGLES = np.concatenate(
    [
        np.random.default_rng(0).uniform(-50, 50, 20000),
        np.arange(-40, 41) * (math.pi / 4),  # quadrant edges
        [0.0, -0.0, 1e-300, 3e5, -2e7],  # beyond the reduction's range: libm
    ]
)


def test_sincos_matches_libm():
    s, c = sincos(ANGLES)
    np.testing.assert_allclose(s, np.sin(ANGLES), rtol=0, atol=4e-16)
    np.testing.assert_allclose(c, np.cos(ANGLES), rtol=0, atol=4e-16)


def test_sincos_of_non_finite_is_nan_like_numpy():
    s, c = sincos(np.array([np.inf, -np.inf, np.nan]))
    assert np.all(np.isnan(s)) and np.all(np.isnan(c))


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
def test_compiled_sincos_matches_libm():
    nb = numba_module()
    s, c = np.empty_like(ANGLES), np.empty_like(ANGLES)
    nb.sincos(ANGLES, s, c)
    np.testing.assert_allclose(s, np.sin(ANGLES), rtol=0, atol=4e-16)
    np.testing.assert_allclose(c, np.cos(ANGLES), rtol=0, atol=4e-16)
