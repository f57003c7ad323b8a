"""The global reachability probe (singscan.reach) on the planar 2R, whose workspace is
the annulus |l1 - l2| ≤ r ≤ l1 + l2 (closed form)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from conftest import planar_2r_fk
from singscan.reach import ProbeSettings, search, starts


def _target(x, y):
    return pin.SE3(np.eye(3), np.array([x, y, 0.0]))


def test_reached_target_has_a_witness_within_the_limits(planar_robot):
    robot = planar_robot(1.0, 0.5)
    q = np.array([0.2, 1.0])
    S = starts(robot, q, np.zeros((2, 0)), ProbeSettings())
    goal = planar_2r_fk([-0.9, 2.0], 1.0, 0.5)  # r inside (0.5, 1.5)
    at = search(robot, _target(*goal), S, ProbeSettings(), epsilon=1e-3)
    assert at.reached and at.clear and at.witness is not None
    assert np.all(np.abs(at.witness) <= math.pi)
    tip = planar_2r_fk(at.witness, 1.0, 0.5)
    assert np.linalg.norm(tip - goal) / robot.length_scale <= at.residual + 1e-15 < 1e-4


def test_target_beyond_the_reach_is_clearly_not_reached(planar_robot):
    """r = 1.5 + 1e-3·L: the nearest reachable pose is 1e-3·L away, so the best
    residual is 1e-3 (unit-free) and the search has converged there."""
    robot = planar_robot(1.0, 0.5)
    L = robot.length_scale
    S = starts(robot, np.array([0.3, 0.0]), np.zeros((2, 0)), ProbeSettings())
    r = 1.5 + 1e-3 * L
    at = search(robot, _target(r * math.cos(0.3), r * math.sin(0.3)), S, ProbeSettings(), 1e-3)
    assert not at.reached and at.witness is None and at.clear
    assert abs(at.residual - 1e-3) < 1e-5
