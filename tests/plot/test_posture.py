"""Posture pictures: the drawn joint positions are Pinocchio's placements (a model
built here straight from the URDF), the arrow is the lost direction (our own SVD,
or the 2R arm's analytic radial direction), the self-motion is the null vector
(ℓ2, −(ℓ1+ℓ2)) of the 2R arm at θ2 = 0."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import planar_2r_fk

pytest.importorskip("matplotlib")

from singscan.plot.posture import posture_figure, posture_of  # noqa: E402

UR5_WRIST = np.array([0.3, -1.0, 1.2, -0.7, 0.0, 0.4])  # wrist_2 = 0: axes 4 and 6 parallel


def shaft(arrow, tail):
    """The arrow's shaft as (tail, head): the segment of the quiver that starts at ``tail``."""
    a, b = np.array(arrow._segments3d[0])
    start, end = (a, b) if np.linalg.norm(a - tail) < np.linalg.norm(b - tail) else (b, a)
    return start, end


def artist(fig, gid):
    ax = fig.axes[0]
    found = [a for a in [*ax.lines, *ax.collections] if a.get_gid() == gid]
    assert found, gid
    return found


def test_joint_positions_are_pinocchio_placements(ur5, ur5_urdf_path):
    model = pin.buildModelFromUrdf(str(ur5_urdf_path))
    data = model.createData()
    pin.framesForwardKinematics(model, data, UR5_WRIST)
    expected = [np.zeros(3)] + [data.oMi[j].translation for j in range(1, model.njoints)]
    expected.append(data.oMf[model.getFrameId("tool0")].translation)
    posture = posture_of(ur5, UR5_WRIST)
    np.testing.assert_allclose(posture.points, np.array(expected), atol=1e-12)
    # What is drawn is that: the chain's line through the joint origins.
    fig = posture_figure(ur5, UR5_WRIST)
    (chain,) = artist(fig, "chain")
    np.testing.assert_allclose(np.array(chain.get_data_3d()).T, np.array(expected), atol=1e-12)
    # Joint axes: z of each joint frame (the UR5 URDF's axes are z in their frames after
    # example-robot-data's rotations: checked against the rotation of oMi).
    for axis, row, jid in zip(posture.axes, posture.axis_rows, range(1, 7)):
        local = model.joints[jid].shortname()[-1].lower()  # JointModelRX / RY / RZ
        col = {"x": 0, "y": 1, "z": 2}[local]
        assert abs(axis @ data.oMi[jid].rotation[:, col]) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(posture.points[row], data.oMi[jid].translation, atol=1e-12)


def test_arrow_is_the_lost_direction_ur5(ur5, ur5_urdf_path):
    model = pin.buildModelFromUrdf(str(ur5_urdf_path))
    data = model.createData()
    J = pin.computeFrameJacobian(
        model, data, UR5_WRIST, model.getFrameId("tool0"), pin.LOCAL_WORLD_ALIGNED
    )
    J = J.copy()
    J[:3] /= ur5.length_scale  # the unit-free rows singscan analyses
    U, s, _ = np.linalg.svd(J)
    assert s[-1] / s[0] < 1e-10  # singular indeed
    posture = posture_of(ur5, UR5_WRIST)
    assert abs(posture.lost @ U[:, -1]) == pytest.approx(1.0, abs=1e-9)
    lin = U[:3, -1] / np.linalg.norm(U[:3, -1])
    assert abs(posture.lost_translation @ lin) == pytest.approx(1.0, abs=1e-9)
    fig = posture_figure(ur5, UR5_WRIST)
    (arrow,) = artist(fig, "lost-translation")
    start, end = shaft(arrow, posture.points[-1])
    np.testing.assert_allclose(start, posture.points[-1], atol=1e-12)
    drawn = (end - start) / np.linalg.norm(end - start)
    assert abs(drawn @ lin) == pytest.approx(1.0, abs=1e-9)


def test_two_link_arm_stretched(robot_2r):
    """At θ2 = 0 the 2R arm loses the radial direction; its self-motion is ∝ (ℓ2, −(ℓ1+ℓ2))."""
    t1 = 0.7
    q = np.array([t1, 0.0])
    posture = posture_of(robot_2r, q)
    radial = np.array([math.cos(t1), math.sin(t1), 0.0])
    assert abs(posture.lost_translation @ radial) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(posture.points[-1][:2], planar_2r_fk(q, 1, 1), atol=1e-12)
    null = np.array([1.0, -2.0]) / math.sqrt(5)
    from singscan.plot.posture import SELF_MOTION_STEPS

    for t, chain in zip(SELF_MOTION_STEPS, posture.self_motion):
        tips = [planar_2r_fk(q + sign * t * null, 1, 1) for sign in (1, -1)]
        assert min(np.linalg.norm(chain[-1][:2] - tip) for tip in tips) < 1e-9
    fig = posture_figure(robot_2r, q)
    assert len(artist(fig, "self-motion")) == len(SELF_MOTION_STEPS)
    (arrow,) = artist(fig, "lost-translation")
    start, end = shaft(arrow, posture.points[-1])
    np.testing.assert_allclose(start, posture.points[-1], atol=1e-12)
    assert abs((end - start) @ radial) == pytest.approx(np.linalg.norm(end - start), rel=1e-9)


def test_cli_pictures(cli, tmp_path):
    png, svg = tmp_path / "c.png", tmp_path / "p.svg"
    proc = cli("check", "ur5", "--q", "0.3 -1 1.2 -0.7 0 0.4", "--no-nearest", "--plot", png)
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {png}" in proc.stdout
    proc = cli("plot", "planar_3r", "--kind", "posture", "--q", "0.3 0 0.5", "--out", svg)
    assert proc.returncode == 0, proc.stderr
    assert b"<svg" in svg.read_bytes()[:400]
    for args, words in (
        (["plot", "planar_3r", "--kind", "posture"], "give --q"),
        (["check", "planar_2r", "--q-file", "x.csv", "--plot", png], "not --q-file"),
        (["check", "planar_2r", "--q", "0 0", "--plot", tmp_path / "x.gif"], "--plot"),
    ):
        proc = cli(*args)
        assert proc.returncode == 2 and words in proc.stderr, proc.stderr


def test_report_has_a_posture_per_family(cli, tmp_path):
    out = tmp_path / "r.html"
    proc = cli("report", "planar_2r", "--out", out, "--samples", "1000", timeout=300)
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    families = text.count('<h2 id="family-')
    assert families >= 1 and text.count('alt="posture of family') == families
