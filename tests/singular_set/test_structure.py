"""Structural or accidental (singscan.singular_set.structure): families and classes that survive,
or not, a 1e-3 change of the link lengths and offsets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import UR5_BASE_Q, with_joint
from singscan.classify.analysis import Settings, generic_rank
from singscan.engines.driver import run_sweep
from singscan.sampling.plan import make_plan
from singscan.singular_set.families import Family, FamilyKey, FixedJoint, classify_families
from singscan.singular_set.refinement import Refined
from singscan.singular_set.structure import axis_structure, family_structure, perturbed, tilted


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


# -- tilted axes (sweep --tilt) -------------------------------------------------


def _fixed_family(robot, j, value, qs):
    members = [
        Refined(
            q=np.asarray(q, dtype=float), normal=np.eye(robot.n)[j], sample=0, singular_sample=True
        )
        for q in qs
    ]
    return Family(
        FamilyKey("fixed", (j,), value),
        (FixedJoint(j, robot.joints[j], value, True),),
        [robot.joints[j]],
        members,
    )


def test_tilt_turns_each_axis_by_the_angle(ur5):
    """Each joint's axis, seen from its parent, turns by exactly the tilt angle;
    translations are kept."""
    m = tilted(ur5, np.random.default_rng(2), 1e-3)
    for j in ur5.joint_ids:
        a, b = ur5.model.jointPlacements[j], m.model.jointPlacements[j]
        np.testing.assert_allclose(a.translation, b.translation, atol=0)
        axis = np.eye(3)["XYZ".index(ur5.model.joints[j].shortname()[-1])]  # JointModelRY …
        cos = float((a.rotation @ axis) @ (b.rotation @ axis))
        assert np.arccos(min(cos, 1.0)) == pytest.approx(1e-3, rel=1e-6)


def test_tilt_keeps_the_planar_2r_stretched_set_but_not_the_3d_one(robot_2r):
    """Planar task (x, y): the rank of the 2 × 2 Jacobian is lost where the tip's
    distance r(θ2) to axis 1 is extremal.  With axis 2 tilted by α,
    r² = (ℓ1 + ℓ2 cos θ2)² + ℓ2² sin²θ2 cos²α (tilt about link 1; similar about its
    normal), so dr²/dθ2 = −2ℓ2 sin θ2 (ℓ1 + ℓ2 cos θ2 sin²α) still vanishes at θ2 = 0:
    the set is a matter of lengths, it survives any tilt.  Position task (x, y, z):
    rank 1 needs the columns a1 × (p − o1) and a2 × (p − o2) parallel; at θ2 = 0 they
    are ℓ (0, 1, 0) and ℓ2 (0, cos α, sin α) — the set exists only because the axes
    are exactly parallel and a tilt removes it."""
    from singscan.model.builders import build_robot, planar_model

    qs = [[t, 0.0] for t in (-2.0, -0.5, 0.7, 2.2)]
    (planar,) = axis_structure(
        robot_2r, [_fixed_family(robot_2r, 1, 0.0, qs)], generic_rank(robot_2r), Settings()
    )
    assert planar.set_kind == "structural" and planar.kept == planar.trials
    assert planar.shift < 1e-4  # the value stays (its shift is second order here)
    r3d = build_robot(planar_model([1.0, 1.0]), name="2r-3d", task="position")
    (spatial,) = axis_structure(
        r3d, [_fixed_family(r3d, 1, 0.0, qs)], generic_rank(r3d), Settings()
    )
    assert spatial.set_kind == "accidental" and spatial.removed == spatial.trials
    assert "parallel" in spatial.words()


def test_tilt_turns_the_ur5_wrist_family_into_a_surface(ur5):
    """UR5 wrist_2 = 0: det J ∝ sin q5 because q5 = 0 makes wrist 1 ∥ wrist 3.  With
    tilted axes they are parallel nowhere; det J still changes sign across q5 ≈ 0, so
    a singular set remains next to it, but where depends on the other joints (q5 =
    O(α)·g(q)): the equation q5 = 0 is due to the axis arrangement (it is structural
    under length changes, test above)."""
    rng = np.random.default_rng(6)
    qs = [with_joint(q, 4, 0.0) for q in rng.uniform(-2.5, 2.5, (6, 6))]
    (wrist,) = axis_structure(ur5, [_fixed_family(ur5, 4, 0.0, qs)], 6, Settings())
    assert wrist.set_kind == "accidental" and wrist.moved == wrist.trials
    doc = wrist.to_json()
    import json
    from importlib.resources import files

    import jsonschema

    schema = json.loads(files("singscan").joinpath("schemas/sweep.json").read_text())
    item = schema["properties"]["families"]["items"]["properties"]["tilt"]
    jsonschema.validate(doc, item)


def test_sweep_tilt_from_the_command_line(cli):
    """`sweep --tilt` on the 2R (planar task): both sets kept, in the JSON (validated
    against the shipped schema by conftest) and as a line under the table."""
    import json

    out = cli("sweep", "--tilt", "--json")
    assert out.returncode == 0, out.stderr
    fams = json.loads(out.stdout)["families"]
    assert [f["tilt"]["set"] for f in fams] == ["structural", "structural"]
    table = cli("sweep", "--tilt", "--quiet")
    assert "tilting the axes by 0.001 rad: the set persists in 3/3 models" in table.stdout
