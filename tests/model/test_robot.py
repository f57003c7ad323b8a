"""The Robot value (singscan.model.robot): configurations, immutability, held
joints, pickling, and travel to spawned sweep workers.

Expected values come from closed-form planar kinematics (a held joint makes
a rigid link) and from comparing a rebuilt robot with the original.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import pickle
import weakref

import numpy as np
import pytest

from conftest import planar_2r_fk
from singscan.engines.driver import run_sweep
from singscan.exceptions import ConfigurationError
from singscan.model.builders import build_robot, planar_model
from singscan.model.loading import load_robot
from singscan.sampling.plan import make_plan

LINKS_3R = (1.0, 0.8, 0.5)


def _held_3r(theta3: float):
    """Planar 3R whose third joint is held at ``theta3``, built without a spec."""
    robot = build_robot(
        planar_model(list(LINKS_3R)), name="3r", task="planar", joints=["joint1", "joint2"]
    )
    return robot.holding({"joint3": theta3})


# ---------------------------------------------------------------------------
# Bad input is refused with a SingscanError (the CLI maps it to exit 2)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "q", [[0.0], [0.0, 0.0, 0.0], [], [0.0, math.nan], [math.inf, 0.0], ["a", 0.0], [None, 1.0]]
)
def test_check_q_rejects_bad_configurations(robot_2r, q):
    with pytest.raises(ConfigurationError):
        robot_2r.check_q(q)


@pytest.mark.parametrize("q, said", [([0.0], "1 q value was given"), ([], "0 q values were")])
def test_a_wrong_count_of_q_values_says_how_many(robot_2r, q, said):
    with pytest.raises(ConfigurationError, match=said):
        robot_2r.check_q(q)


# ---------------------------------------------------------------------------
# An immutable value
# ---------------------------------------------------------------------------
def test_robot_is_frozen_with_read_only_arrays(robot_2r):
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot_2r.q_ref = np.zeros(2)  # type: ignore[misc]
    assert not hasattr(robot_2r, "cache")
    for name in ("idx_q", "idx_v", "continuous", "prismatic", "limits", "q_ref"):
        arr = getattr(robot_2r, name)
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError):
            arr[...] = 0
    for name in ("rows", "row_scale", "joint_scale"):
        assert not getattr(robot_2r, name).flags.writeable, name


def test_robot_hashes_by_identity_and_is_weak_referenceable():
    a, b = load_robot(), load_robot()
    assert a == a and a != b and len({a, b, a}) == 2
    ref = weakref.ref(a)
    assert ref() is a


def test_building_does_not_freeze_the_callers_arrays():
    limits = np.array([[-1.0, 1.0], [-2.0, 2.0]])
    robot = build_robot(planar_model([1.0, 1.0]), name="p", limits=limits)
    assert limits.flags.writeable
    limits[0, 0] = -3.0
    assert robot.limits[0, 0] == -1.0


# ---------------------------------------------------------------------------
# Held joints
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("theta3", [0.0, 0.9, -2.4, math.pi])
def test_held_joint_makes_a_rigid_link(theta3):
    """3R with joint 3 held at θ3 is a 2R whose second link is the vector
    ℓ2 + ℓ3·(cos θ3, sin θ3) in the frame of joint 2."""
    robot = _held_3r(theta3)
    l1, l2, l3 = LINKS_3R
    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, size=(10, 2)):
        t1, t12 = q[0], q[0] + q[1]
        expected = [
            l1 * math.cos(t1) + l2 * math.cos(t12) + l3 * math.cos(t12 + theta3),
            l1 * math.sin(t1) + l2 * math.sin(t12) + l3 * math.sin(t12 + theta3),
        ]
        np.testing.assert_allclose(robot.placement(q).translation[:2], expected, atol=1e-12)


def test_holding_leaves_the_original_and_ignores_moving_joints(robot_2r):
    held = robot_2r.holding({"joint1": 0.7, "joint2": -0.3})
    assert held is not robot_2r
    np.testing.assert_array_equal(held.q_ref, robot_2r.q_ref)
    np.testing.assert_array_equal(held.limits, robot_2r.limits)
    assert held.joints == robot_2r.joints and held.length_scale == robot_2r.length_scale
    q = np.array([0.4, 1.1])
    np.testing.assert_allclose(held.placement(q).translation[:2], planar_2r_fk(q, 1, 1))
    base = _held_3r(0.0)
    assert base.q_ref.tolist() == [0.0, 0.0, 0.0]
    assert _held_3r(0.9).q_ref.tolist() == [0.0, 0.0, 0.9]


@pytest.mark.parametrize(
    "values", [{"no_such_joint": 0.0}, {"joint3": math.nan}, {"joint3": "abc"}]
)
def test_holding_refuses_bad_values(values):
    with pytest.raises(ConfigurationError):
        _held_3r(0.0).holding(values)


# ---------------------------------------------------------------------------
# Pickling from the recipe
# ---------------------------------------------------------------------------
def _assert_same_robot(a, b):
    for name in ("name", "source", "frame", "frame_id", "joints", "joint_ids", "task"):
        assert getattr(a, name) == getattr(b, name), name
    assert a.length_scale == b.length_scale
    for name in ("idx_q", "idx_v", "continuous", "prismatic", "limits", "q_ref", "rows"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert not b.limits.flags.writeable and not b.q_ref.flags.writeable
    Q = a.sample(np.random.default_rng(0), 20)
    for q in Q:
        np.testing.assert_array_equal(a.jacobian(q), b.jacobian(q))
        np.testing.assert_array_equal(a.placement(q).homogeneous, b.placement(q).homogeneous)


def test_pickle_round_trip_of_loaded_built_and_held_robots(ur5):
    puma_joints = load_robot("puma560_dh", joints=["joint3", "joint2"], task="position")
    for robot in (ur5, puma_joints, _held_3r(0.9), ur5.holding({"wrist_3_joint": 0.2})):
        data = pickle.dumps(robot)
        assert len(data) < 200_000  # the model, not a path: ~20 kB for a 6-joint arm
        _assert_same_robot(robot, pickle.loads(data))


def test_sweep_with_spawned_workers(monkeypatch):
    """A robot made by build_robot, with a held joint, sweeps in 'spawn' workers
    (they unpickle it) exactly as in this process.  Link 1 and the rigid link
    2+3 align (arm stretched) at θ2 = -φ, φ = atan2(ℓ3 sin θ3, ℓ2 + ℓ3 cos θ3),
    and fold at θ2 = π - φ: every family found is one of the two."""
    theta3 = 0.9
    robot = _held_3r(theta3)
    plan = make_plan(robot.limits, "grid", None, [40, 60], 0, chunk=600)
    one = run_sweep(robot, plan, workers=1)
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    two = run_sweep(robot, plan, workers=2)
    a, b = one.to_json(), two.to_json()
    for obj in (a, b):
        for key in ("elapsed_s", "configs_per_s"):
            obj["summary"].pop(key)
        obj["settings"].pop("workers")
    assert a == b
    l2, l3 = LINKS_3R[1:]
    phi = math.atan2(l3 * math.sin(theta3), l2 + l3 * math.cos(theta3))
    found = [f.fixed[0]["value"] for f in two.families if f.fixed and f.fixed[0]["index"] == 1]
    assert len(found) == len(two.families) >= 1

    def near(v, x):
        return abs(math.remainder(v - x, 2 * math.pi)) < 0.02

    assert any(near(v, -phi) for v in found), found
    assert all(near(v, -phi) or near(v, math.pi - phi) for v in found), found


def test_with_model_keeps_the_choices_and_uses_the_new_lengths(robot_2r):
    import pinocchio as pin

    model = pin.Model(robot_2r.model)
    j2 = robot_2r.joint_ids[1]
    M = model.jointPlacements[j2]
    # Link 1 shortened from 1.0 to 0.5: the tip follows the 2R closed form with ℓ1 = 0.5.
    model.jointPlacements[j2] = pin.SE3(M.rotation, M.translation * 0.5)
    shorter = robot_2r.with_model(model)
    assert shorter.joints == robot_2r.joints and shorter.task == robot_2r.task
    assert np.array_equal(shorter.limits, robot_2r.limits)
    q = np.array([0.4, 1.1])
    assert np.allclose(shorter.placement(q).translation[:2], planar_2r_fk(q, 0.5, 1.0))
    assert np.allclose(robot_2r.placement(q).translation[:2], planar_2r_fk(q, 1.0, 1.0))
