"""Sweeping each limb: two planar 2R arms on one base, whose singular sets are known
by hand (a planar 2R with links l1, l2 > 0 is singular exactly when sin q2 = 0)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from singscan.engines.multilimb import sweep_limbs
from singscan.model.builders import build_robot
from singscan.model.limbs import limbs
from singscan.report.schema import validate


def two_planar_arms() -> pin.Model:
    m = pin.Model()
    for side, y in (("left", 0.5), ("right", -0.5)):
        shoulder = m.addJoint(
            0, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.0, y, 0.0])), f"{side}_j1"
        )
        m.appendBodyToJoint(shoulder, pin.Inertia.Random(), pin.SE3.Identity())
        elbow = m.addJoint(
            shoulder,
            pin.JointModelRZ(),
            pin.SE3(np.eye(3), np.array([1.0, 0.0, 0.0])),
            f"{side}_j2",
        )
        m.appendBodyToJoint(elbow, pin.Inertia.Random(), pin.SE3.Identity())
        tip = pin.SE3(np.eye(3), np.array([0.7, 0.0, 0.0]))
        m.addFrame(pin.Frame(f"{side}_ee", elbow, tip, pin.FrameType.OP_FRAME))
    return m


@pytest.fixture(scope="module")
def arms():
    m = two_planar_arms()
    return [build_robot(m, name="twins", frame=lb.frame, task="planar") for lb in limbs(m)]


def test_each_limb_finds_its_own_elbow_singularities(arms):
    assert [r.frame for r in arms] == ["left_ee", "right_ee"]
    res = sweep_limbs(arms, method="grid", grid=[25], seed=0)
    assert res.limbs == ("left_ee", "right_ee") and not res.partial
    assert "singular" in res.flags()
    for r, side in zip(res.results, ("left", "right")):
        assert r.robot.joints == [f"{side}_j1", f"{side}_j2"]
        fixed = {(x["joint"], round(abs(x["value"]), 6)) for f in r.families for x in f.fixed}
        # sin q2 = 0: the elbow at 0 (stretched) and at ±π (folded), never the shoulder.
        assert fixed == {(f"{side}_j2", 0.0), (f"{side}_j2", round(np.pi, 6))}
    obj = res.to_json()
    validate(obj)
    assert [e["limb"] for e in obj["limbs"]] == ["left_ee", "right_ee"]


def test_coverage_options_are_checked_for_every_limb_before_sweeping(arms):
    from singscan.exceptions import OptionError

    with pytest.raises(OptionError):
        sweep_limbs(arms, method="grid", grid=[5, 5, 5], seed=0)
    with pytest.raises(ValueError, match="robots"):
        sweep_limbs([], samples=10)


def test_auto_workers_are_chosen_per_limb_from_its_own_plan(arms, monkeypatch):
    """``workers="auto"`` resolves each limb's count from its sample count: a 25-point
    grid is one chunk, which one process sweeps fastest, whatever the cores."""
    import singscan.engines.workers

    monkeypatch.setattr(singscan.engines.workers, "cores", lambda: 8)
    res = sweep_limbs(arms, method="grid", grid=[25], seed=0, workers="auto")
    alone = sweep_limbs(arms, method="grid", grid=[25], seed=0)
    assert [r.workers for r in res.results] == [1, 1]
    assert [r.to_json()["families"] for r in res.results] == [
        r.to_json()["families"] for r in alone.results
    ]
