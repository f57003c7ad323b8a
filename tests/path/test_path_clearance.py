"""Certified clearance of a path: the 2R, where σ_2 depends on θ2 only."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import planar_2r_jacobian
from singscan.path.clearance import path_clearance


def test_2r_path_clearance(robot_2r):
    # θ2 from 0.5 to 1.0 while θ1 turns: σ_2 depends on θ2 only and grows on
    # [0, π/2], so the lowest certified radius is at the first waypoint.
    P = np.array([[0.0, 0.5], [1.0, 1.0], [-0.5, 0.8]])
    S = np.linspace(0, 2, 101)
    c = path_clearance(robot_2r, P, S, margin=0.05)
    s = np.linalg.svd(planar_2r_jacobian([0.0, 0.5], 1.0, 1.0) / 2.0, compute_uv=False)
    expected = (s[1] - 1e-6 * max(s[0], 1.0)) / ((1 + 1e-6) * math.sqrt(0.5))
    # A lower bound over the continuous path: at most half the last interval
    # (0.02 · √1.25 / 2⁶) below the radius at the waypoint.
    assert expected - 0.02 * math.sqrt(1.25) / 2**6 / 2 <= c.radius <= expected
    assert c.s == pytest.approx(0.0, abs=1e-3)
    assert c.nearest is not None and c.nearest.distance == pytest.approx(0.5, abs=1e-6)
    assert not c.below_margin  # 0.05 rad < 0.158
    assert path_clearance(robot_2r, P, S, margin=0.2, search=False).below_margin


def test_2r_path_through_a_singularity(robot_2r):
    P = np.array([[0.2, -0.3], [0.2, 0.4]])
    c = path_clearance(robot_2r, P, np.linspace(0, 1, 8), search=False)
    assert 0.0 <= c.radius < 1e-3
    # The lowest point is where θ2 crosses 0 (θ2 = -0.3 + 0.7 t).
    assert c.t == pytest.approx(0.3 / 0.7, abs=0.01)
