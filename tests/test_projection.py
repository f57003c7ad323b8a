"""The singular-set search run in step (singscan.projection): several searches
sharing one Jacobian evaluation per round follow exactly their lone paths, and
land where the analytic singular set is."""

from __future__ import annotations

import math

import numpy as np

from singscan.projection import SingularSearch, run_steps


def test_searches_in_step_are_the_searches_alone(ur5):
    search = SingularSearch(ur5, 6, 1e-6)
    x0 = np.array([0.3, -1.2, 1.4, -0.6, 1.1, 0.4]) / ur5.joint_scale
    rng = np.random.default_rng(3)
    starts = [x0] + [x0 + 0.3 * d / np.linalg.norm(d) for d in rng.standard_normal((4, 6))]
    together = run_steps(search, [search.nearest_steps(x0, x) for x in starts])
    for x, got in zip(starts, together):
        alone = run_steps(search, [search.nearest_steps(x0, x)])[0]
        assert (got is None) == (alone is None)
        if got is not None:
            assert np.array_equal(got, alone)
    # UR5: sin θ3 = 0, sin θ5 = 0 or the shoulder surface; a landed point is singular.
    for xs in together:
        if xs is not None:
            s = np.linalg.svd(ur5.jacobian(xs * ur5.joint_scale), compute_uv=False)
            assert s[-1] <= 1e-6 * s[0]


def test_projection_of_the_2r_lands_on_theta2_zero_or_pi(robot_2r):
    """det J = l1 l2 sin θ2: the projection from θ2 = 0.3 ends at θ2 = 0."""
    search = SingularSearch(robot_2r, 2, 1e-6)
    x = search.project(np.array([0.5, 0.3]) / robot_2r.joint_scale)
    assert x is not None
    q = x * robot_2r.joint_scale
    assert abs(math.sin(q[1])) < 1e-6
