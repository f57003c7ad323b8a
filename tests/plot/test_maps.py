"""maps.plan_maps: the sweep behind a map, chosen and checked before sweeping."""

from __future__ import annotations

import numpy as np
import pytest

from singscan import load_robot, plan_maps
from singscan.exceptions import OptionError
from singscan.plot.plan import DEFAULT_GRID, DEFAULT_SAMPLES

ROBOTS = __import__("pathlib").Path(__file__).resolve().parents[2] / "robots"


def test_two_joints_get_a_grid_more_get_sobol():
    r2 = load_robot()
    plan = plan_maps(r2)
    assert plan.method == "grid" and plan.total == DEFAULT_GRID**2
    r3 = load_robot(ROBOTS / "planar_3r.yaml")
    plan = plan_maps(r3)
    assert plan.method == "sobol" and plan.total == DEFAULT_SAMPLES


def test_a_joint_pair_is_a_slice_held_at_q():
    r3 = load_robot(ROBOTS / "planar_3r.yaml")
    plan = plan_maps(r3, ["joint2", "joint3"], [0.5, 0.0, 0.0], grid=[11])
    assert plan.method == "grid" and plan.total == 121
    assert plan.axes == (1, 2) and np.allclose(plan.base, [0.5, 0.0, 0.0])


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(joints=["joint1", "joint1"]), "joints: joint1, joint1 names a joint twice"),
        (dict(joints=["elbow"]), "joints: elbow is not a moving joint"),
        (dict(kind="joint"), "choose two with joints A B"),
    ],
)
def test_bad_choices_name_the_parameter(kwargs, words):
    r3 = load_robot(ROBOTS / "planar_3r.yaml")
    with pytest.raises(OptionError) as info:
        plan_maps(r3, **kwargs)
    assert words in str(info.value) and "--" not in str(info.value)
