"""The one angle wrap and a value in its joint's range (singscan._util.angles), at the edges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from singscan._util.angles import both_pi, in_range, into_range, wrap, wrap_joints

PI = math.pi


@pytest.mark.parametrize(
    "x, expected",
    [
        (0.0, 0.0),
        (PI, PI),
        (-PI, PI),  # the convention: (-π, π], -π is +π
        (3 * PI, PI),
        (-3 * PI, PI),
        (np.nextafter(-PI, 0.0), PI),  # within PI_SNAP of -π
        (np.nextafter(PI, 4.0), PI),  # one ulp past π wraps to ~-π, snapped to +π
        (PI - 1e-9, PI - 1e-9),
        (-PI + 1e-9, -PI + 1e-9),
        (2 * PI, 0.0),
        (PI / 2 + 2 * PI, PI / 2),
    ],
)
def test_wrap_edges(x, expected):
    got = wrap(float(x))
    assert isinstance(got, float)
    assert got == pytest.approx(expected, abs=1e-12)
    assert -PI < got <= PI


def test_wrap_arrays_and_joints():
    x = np.array([-PI, PI, 3 * PI, 0.5, -0.5 - 2 * PI])
    np.testing.assert_allclose(wrap(x), [PI, PI, PI, 0.5, -0.5], atol=1e-12)
    d = wrap_joints(np.array([False, True]), np.array([[-PI, -PI], [7.0, 7.0]]))
    np.testing.assert_allclose(d, [[PI, -PI], [7.0 - 2 * PI, 7.0]], atol=1e-12)


def test_in_range_gives_the_joint_own_value():
    # Panda joint 6: range [-0.0175, 3.7525]; -2.899 is 3.384 there.
    assert in_range(-2.899, -0.0175, 3.7525) == pytest.approx(-2.899 + 2 * PI)
    # Kinova joint 2: range [0.82, 5.46]; -2.280 is 4.003.
    assert in_range(-2.280, 0.82, 5.46) == pytest.approx(-2.280 + 2 * PI)
    # A value on a limit stays on it; a few ulps past it is clipped onto it.
    assert in_range(1.571, -1.0, 1.571) == 1.571
    assert in_range(1.571 + 1e-12, -1.0, 1.571) == 1.571
    # A range wider than 2π: the representative nearest the middle.
    assert in_range(1.0 - 2 * PI, -2 * PI, 2 * PI) == pytest.approx(1.0)
    # π in a range that holds only +π: +π, and -π in one that holds only -π.
    assert in_range(-PI, 0.0, PI) == PI
    assert in_range(PI, -PI, 0.0) == -PI
    # Outside every representative: the one nearest the range.
    assert in_range(3.0, -1.0, 1.0) == pytest.approx(3.0 - 2 * PI) or in_range(
        3.0, -1.0, 1.0
    ) == pytest.approx(3.0)


def test_both_pi():
    assert both_pi(-PI, PI, 1e-9)
    assert not both_pi(-2.9, PI, 1e-9)
    assert not both_pi(-PI, 2.9, 1e-9)
    assert both_pi(-2 * PI, 2 * PI, 0.0)


def test_into_range_wraps_clips_or_refuses():
    limits = np.array([[-PI, PI], [-1.0, 1.0], [0.0, 2.0]])
    prismatic = np.array([False, False, True])
    q = into_range(np.array([PI + 1e-3, 1.0 + 1e-12, 2.0]), limits, prismatic, 1e-9)
    assert q is not None
    np.testing.assert_allclose(q, [-PI + 1e-3, 1.0, 2.0], atol=1e-12)
    assert into_range(np.array([0.0, 1.1, 0.0]), limits, prismatic, 1e-9) is None
    assert into_range(np.array([0.0, 0.0, 2.1]), limits, prismatic, 1e-9) is None
