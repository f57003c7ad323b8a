"""Arms of a robot with a torso are swept from the branch point (singscan.model.limbs.own_joints,
issue 23 item 6): the torso they share is held unless --with-torso.

Independent truth: the model's own tree (Pinocchio ``supports``) for the chains,
and a plain Pinocchio Jacobian + numpy SVD for the elbow family.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from singscan.engines.driver import run_sweep
from singscan.model.limbs import own_joints
from singscan.model.loading import load_limbs, load_robot
from singscan.sampling.plan import make_plan


def _arm_chain(model, frame):
    fid = model.getFrameId(frame)
    return [model.names[j] for j in model.supports[model.frames[fid].parentJoint] if j > 0]


@pytest.mark.parametrize(
    "name, frame, torso",
    [
        ("talos", "gripper_left_base_link", ["torso_1_joint", "torso_2_joint"]),
        ("icub", "l_gripper", ["torso_pitch", "torso_roll", "torso_yaw"]),
    ],
)
def test_arms_from_the_branch_point(name, frame, torso, cli):
    arm = load_robot(name, frame=frame)
    whole = load_robot(name, frame=frame, with_torso=True)
    chain = _arm_chain(arm.model, frame)
    assert whole.joints == [j for j in chain if j in whole.joints]
    assert [j for j in whole.joints if j in torso] == torso
    assert arm.joints == [j for j in whole.joints if j not in torso]
    assert len(arm.joints) == 7
    own, shared = own_joints(arm.model, arm.frame_id)
    assert [arm.model.names[j] for j in shared] == torso
    # Every limb of the robot: arms without the torso, legs unchanged.
    for r in load_limbs(name):
        assert not set(r.joints) & set(torso)
    res = cli("info", name, "--limb", frame)
    assert res.returncode == 0, res.stderr
    assert "swept from the branch point" in res.stderr and "--with-torso" in res.stderr
    res = cli("info", name, "--limb", frame, "--with-torso", "--json")
    assert res.returncode == 0, res.stderr
    assert "swept from the branch point" not in res.stderr


def test_icub_elbow_is_a_family_of_the_arm():
    """The iCub arm's elbow: a fixed-joint family l_elbow = c, singular (plain SVD)
    for random values of the other arm joints."""
    arm = load_robot("icub", frame="l_gripper")
    res = run_sweep(arm, make_plan(arm.limits, "sobol", 4096, None, 0))
    elbow = [f for f in res.families if [x.joint for x in f.fixed] == ["l_elbow"]]
    assert len(elbow) == 1
    c = elbow[0].fixed[0].value
    j = arm.joints.index("l_elbow")
    rng = np.random.default_rng(3)
    data = arm.model.createData()
    for _ in range(8):
        q = arm.limits[:, 0] + (arm.limits[:, 1] - arm.limits[:, 0]) * rng.random(arm.n)
        q[j] = c
        J = pin.computeFrameJacobian(
            arm.model, data, arm.to_pinocchio(q), arm.frame_id, pin.LOCAL_WORLD_ALIGNED
        )[:, arm.idx_v]
        J[:3] /= arm.length_scale
        s = np.linalg.svd(J, compute_uv=False)
        assert s[-1] / max(s[0], 1.0) < 1e-5
