"""Recipes: a robot rebuilt from its recipe (pickled or JSON) has the same
kinematics, checked against the closed-form 2R Jacobian."""

from __future__ import annotations

import json
import math
import pickle

import numpy as np
import pytest

from singscan.exceptions import OptionError
from singscan.model.loading import load_robot
from singscan.model.recipe import RobotRecipe, digest, recipe_of


def jacobian_2r(q, l1=1.0, l2=1.0):
    """Closed form: x = l1 c1 + l2 c12, y = l1 s1 + l2 s12."""
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def test_rebuilt_robot_has_the_same_kinematics():
    robot = load_robot("planar_2r")
    recipe = recipe_of(robot)
    q = np.array([0.4, -1.1])
    for rebuilt in (
        pickle.loads(pickle.dumps(recipe)).build(),
        RobotRecipe.from_json(json.loads(json.dumps(recipe.to_json()))).build(),
    ):
        assert rebuilt.joints == robot.joints and rebuilt.task == robot.task
        np.testing.assert_allclose(rebuilt.limits, robot.limits)
        J = rebuilt.jacobian(q, scaled=False)
        np.testing.assert_allclose(J, jacobian_2r(q), atol=1e-12)


def test_held_posture_travels():
    arm = load_robot("ur5", joints=["shoulder_lift_joint", "elbow_joint"])
    arm = arm.holding({"shoulder_pan_joint": 0.7})
    assert arm.q_ref[0] == 0.7
    rebuilt = recipe_of(arm).build()
    np.testing.assert_array_equal(rebuilt.q_ref, arm.q_ref)
    q = np.array([0.2, 0.3])
    np.testing.assert_allclose(rebuilt.placement(q).translation, arm.placement(q).translation)


def test_same_robot_same_digest_whatever_its_inertias():
    # Built-in chains get random inertias; kinematics (and so the digest) do not depend on them.
    a, b = load_robot("planar_3r"), load_robot("planar_3r")
    assert digest(recipe_of(a).to_json()) == digest(recipe_of(b).to_json())
    c = load_robot("planar_2r")
    assert digest(recipe_of(a).to_json()) != digest(recipe_of(c).to_json())


def test_malformed_recipe():
    with pytest.raises(OptionError, match="recipe"):
        RobotRecipe.from_json({"model": "garbage"})
