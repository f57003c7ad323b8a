"""Structural or accidental (singscan.structure): families and classes that survive,
or not, a 1e-3 change of the link lengths and offsets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import UR5_BASE_Q, with_joint
from singscan.analysis import Settings, generic_rank
from singscan.families import Family, FamilyKey, FixedJoint, classify_families
from singscan.sampling import make_plan
from singscan.singular_set import Refined
from singscan.structure import family_structure, perturbed
from singscan.sweep import run_sweep


def test_perturbation_moves_translations_only(ur5):
    """Axis directions are kept: every joint placement keeps its rotation, and each
    translation moves by exactly rel·L."""
    m = perturbed(ur5, np.random.default_rng(1), 1e-3)
    for j in ur5.joint_ids:
        a, b = ur5.model.jointPlacements[j], m.model.jointPlacements[j]
        np.testing.assert_allclose(a.rotation, b.rotation, atol=0)
        assert np.linalg.norm(a.translation - b.translation) == pytest.approx(
            1e-3 * ur5.length_scale, rel=1e-9
        )


def test_2r_structural_set_and_class_equal_links(robot_2r):
    """det J = ℓ1ℓ2 sin θ2 for every ℓ1, ℓ2: both sets θ2 = 0 and θ2 = ±π persist
    (structural sets).  θ2 = 0 stays on the outer circle r = ℓ1 + ℓ2 (structural
    boundary class); θ2 = ±π is interior only because ℓ1 = ℓ2 (the tip is at the
    centre of the disc) — with ℓ1 ≠ ℓ2 it is the inner circle r = |ℓ1 - ℓ2|, a
    boundary: an accidental class."""
    res = run_sweep(robot_2r, make_plan(robot_2r.limits, None, None, None, 0))
    st = family_structure(robot_2r, res.families, generic_rank(robot_2r), Settings())
    by = {}
    for f, s in zip(res.families, st):
        v = f.fixed[0].value
        by["stretched" if abs(v) < 1e-6 else "folded"] = (f.classification, s)
    cls, s = by["stretched"]
    assert cls == "boundary" and s.set_kind == "structural" and s.class_kind == "structural"
    cls, s = by["folded"]
    assert cls == "interior" and s.set_kind == "structural" and s.class_kind == "accidental"
    assert "from interior to boundary" in s.words()


def test_ur5_wrist_2_zero_is_a_structural_set(ur5):
    """wrist_2 = 0 makes the wrist_1 and wrist_3 axes parallel, and with them the
    shoulder-lift and elbow axes: four parallel axes give rotations about one
    direction and translations in one plane (rank ≤ 3 among their four columns).
    Moving the placements' translations keeps every axis direction: the set stays."""
    members = [
        Refined(q=with_joint(b, 4, 0.0), normal=np.eye(6)[4], sample=0, singular_sample=True)
        for b in (UR5_BASE_Q, np.array([-1.2, -2.0, 0.8, 1.3, -0.6, 2.0]))
    ]
    fam = Family(
        FamilyKey("fixed", (4,), 0.0), (FixedJoint(4, "wrist_2_joint", 0.0, True),), [], members
    )
    rg = generic_rank(ur5)
    classify_families(ur5, [fam], rg, Settings(), per_family=1)
    (s,) = family_structure(ur5, [fam], rg, Settings(), trials=2)
    assert s.set_kind == "structural" and s.set_found == 2
    for m in (perturbed(ur5, np.random.default_rng(k)) for k in range(2)):
        data = m.model.createData()
        J = pin.computeFrameJacobian(
            m.model, data, m.to_pinocchio(members[0].q), m.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-9  # still singular
