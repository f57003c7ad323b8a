"""The fast batched path of :mod:`singscan.jacobian` against the references.

* Kinematics: the chain kernel (numpy and, when installed, numba) equals
  Pinocchio's ``computeFrameJacobian`` / frame placement to 1e-10 on random
  configurations of every shipped robot and of a URDF with continuous,
  prismatic, unaligned and fixed joints.
* Measures: σ_min, σ_max (and the manipulability) within 1e-6 relative of
  ``numpy.linalg.svd`` and identical ranks -- on random, exactly singular and
  near-singular (σ ratio 1e-4 … 1e-9) configurations, and on synthetic
  Jacobians with prescribed singular values around the screen's and the rank
  tolerance's thresholds.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from conftest import ROBOTS
from singscan import jacobian as jac
from singscan.builders import build_robot
from singscan.exceptions import MissingExtraError, OptionError
from singscan.loading import load_robot

SHIPPED = ["planar_2r", "planar_2r_unequal", "planar_3r", "puma560_dh", "ur5", "panda"]
HAVE_NUMBA = jac.numba_kernels() is not None
BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])
TOL = 1e-6
RTOL = 1e-6

MIXED_URDF = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/> <link name="l1"/> <link name="l2"/> <link name="l3"/>
  <link name="l4"/> <link name="l5"/> <link name="tool"/> <link name="side"/>
  <joint name="j1" type="revolute">
    <parent link="base"/> <child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.3"/> <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="continuous">
    <parent link="l1"/> <child link="l2"/>
    <origin xyz="0.05 0 0.3" rpy="0.2 0.1 0"/> <axis xyz="0 0.6 0.8"/>
  </joint>
  <joint name="fixed1" type="fixed">
    <parent link="l2"/> <child link="l3"/>
    <origin xyz="0.2 0 0.05" rpy="0.3 -0.2 0.5"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="l3"/> <child link="l4"/>
    <origin xyz="0 0.1 0" rpy="0 0.4 0"/> <axis xyz="1 0 0"/>
    <limit lower="-0.2" upper="0.3" effort="1" velocity="1"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="l4"/> <child link="l5"/>
    <origin xyz="0.1 0 0.2" rpy="1.2 0 0"/> <axis xyz="0.3 -0.4 0.5"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="j5" type="prismatic">
    <parent link="l5"/> <child link="tool"/>
    <origin xyz="0 0 0.1" rpy="0 0.5 0"/> <axis xyz="0 0.8 0.6"/>
    <limit lower="-0.1" upper="0.1" effort="1" velocity="1"/>
  </joint>
  <joint name="jside" type="revolute">
    <parent link="base"/> <child link="side"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/> <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""


@pytest.fixture(params=BACKENDS)
def backend(request):
    jac.set_backend(request.param)
    yield request.param
    jac.set_backend(None)


@pytest.fixture(scope="module")
def shipped():
    return {name: load_robot(ROBOTS / f"{name}.yaml") for name in SHIPPED}


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """The mixed URDF as several robots: full task (m > n: JᵀJ), position task
    (m < n: JJᵀ), a fixed-at-q_ref prismatic joint, and a moving joint that does
    not support the frame (zero column: generic rank below min(m, n))."""
    path = tmp_path_factory.mktemp("urdf") / "mixed.urdf"
    path.write_text(MIXED_URDF)
    base = dict(frame="tool")
    return {
        "full": load_robot(path, **base),
        "position": load_robot(path, task="position", **base),
        "held": load_robot(path, joints=["j1", "j2", "j4", "j5"], **base),
        "side": load_robot(path, joints=["j1", "jside", "j2", "j3", "j4"], **base),
    }


def all_robots(shipped, mixed):
    return list(shipped.items()) + [(f"mixed-{k}", r) for k, r in mixed.items()]


def generic_rank(robot, J):
    return int(
        np.max(
            np.sum(
                np.linalg.svd(J, compute_uv=False)
                > TOL * np.linalg.svd(J, compute_uv=False)[:, :1],
                axis=1,
            )
        )
    )


def kernel_jacobians(robot, Q, backend):
    kernel = jac.chain_kernel(robot)
    assert kernel is not None, jac._UNSUPPORTED.get(robot)
    return kernel.jacobians_numpy(Q) if backend == "numpy" else kernel.jacobians(Q)


def assert_measures_equal(got, J, rg, tol=TOL, where=""):
    """``got`` (σ_max, σ_min, manipulability, rank) against a full SVD of ``J``."""
    smax, smin, manip, rank = got
    s = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_array_equal(rank, np.sum(s > tol * s[:, :1], axis=1), err_msg=where)
    np.testing.assert_allclose(smax, s[:, 0], rtol=RTOL, atol=0, err_msg=where)
    np.testing.assert_allclose(smin, s[:, rg - 1], rtol=RTOL, atol=0, err_msg=where)
    np.testing.assert_allclose(manip, np.prod(s[:, :rg], axis=1), rtol=RTOL, atol=0, err_msg=where)


# ---------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------
def test_mixed_urdf_is_what_it_claims(mixed):
    r = mixed["full"]
    shortnames = [r.model.joints[j].shortname() for j in r.joint_ids]
    assert r.continuous.tolist() == [False, True, False, False, False]
    assert r.prismatic.tolist() == [False, False, True, False, True]
    assert "JointModelRevoluteUnboundedUnaligned" in shortnames
    assert "JointModelRevoluteUnaligned" in shortnames
    assert "JointModelPrismaticUnaligned" in shortnames
    assert mixed["held"].n == 4 and "j3" not in mixed["held"].joints


def test_kernel_equals_pinocchio(shipped, mixed, backend):
    rng = np.random.default_rng(7)
    for name, robot in all_robots(shipped, mixed):
        Q = robot.sample(rng, 300)
        Q[:50] *= 3.0  # beyond the limits too
        J0, R0, p0 = jac.jacobians_pinocchio(robot, Q)
        J1, R1, p1 = kernel_jacobians(robot, Q, backend)
        np.testing.assert_allclose(J1, J0, rtol=0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(R1, R0, rtol=0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-10, err_msg=name)


def test_zero_column_for_a_joint_that_does_not_move_the_frame(mixed, backend):
    robot = mixed["side"]
    Q = robot.sample(np.random.default_rng(1), 20)
    J, _, _ = kernel_jacobians(robot, Q, backend)
    assert np.all(J[:, :, robot.joints.index("jside")] == 0.0)


def test_kernel_handles_a_single_and_no_configuration(shipped, backend):
    robot = shipped["ur5"]
    for N in (0, 1, 65):  # 65: a partial numba block
        Q = robot.sample(np.random.default_rng(N), N)
        J0, R0, p0 = jac.jacobians_pinocchio(robot, Q)
        J1, R1, p1 = kernel_jacobians(robot, Q, backend)
        assert J1.shape == (N, 6, 6)
        np.testing.assert_allclose(J1, J0, atol=1e-10)
        np.testing.assert_allclose(R1, R0, atol=1e-10)


def test_sincos_matches_libm():
    x = np.concatenate(
        [
            np.random.default_rng(0).uniform(-50, 50, 20000),
            np.arange(-40, 41) * (math.pi / 4),
            [0.0, -0.0, 1e-300, 3e5, -2e7],
        ]
    )
    s, c = jac.sincos(x)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=4e-16)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=4e-16)
    if HAVE_NUMBA:
        s2, c2 = np.empty_like(x), np.empty_like(x)
        jac.numba_kernels().sincos(x, s2, c2)
        np.testing.assert_allclose(s2, np.sin(x), rtol=0, atol=4e-16)
        np.testing.assert_allclose(c2, np.cos(x), rtol=0, atol=4e-16)


def test_unsupported_joint_falls_back_to_pinocchio(backend):
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "a")
    j = model.addJoint(j, pin.JointModelHZ(0.1), pin.SE3(np.eye(3), np.array([0.3, 0, 0])), "h")
    j = model.addJoint(j, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.2, 0, 0.1])), "b")
    model.addFrame(
        pin.Frame("ee", j, pin.SE3(np.eye(3), np.array([0.2, 0, 0])), pin.FrameType.OP_FRAME)
    )
    robot = build_robot(model, name="helical", frame="ee", task="position")
    assert jac.chain_kernel(robot) is None
    assert "JointModelHZ" in jac._UNSUPPORTED[robot]
    Q = robot.sample(np.random.default_rng(0), 200)
    b = jac.evaluate(robot, Q, 3, TOL)
    ref = jac.evaluate_reference(robot, Q, 3, TOL)
    np.testing.assert_array_equal(b.rank, ref.rank)
    np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=RTOL)
    np.testing.assert_allclose(b.position, ref.position, atol=1e-12)


# ---------------------------------------------------------------------------
# Measures
# ---------------------------------------------------------------------------
def test_evaluate_equals_reference_on_random_configurations(shipped, mixed, backend):
    rng = np.random.default_rng(11)
    for name, robot in all_robots(shipped, mixed):
        Q = robot.sample(rng, 4000)
        J0, R0, p0 = jac.jacobians_pinocchio(robot, Q)
        rg = generic_rank(robot, J0)
        b = jac.evaluate(robot, Q, rg, TOL)
        assert_measures_equal(
            (b.sigma_max, b.sigma_min, b.manipulability, b.rank), J0, rg, where=name
        )
        np.testing.assert_allclose(b.rotation, R0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(b.position, p0, atol=1e-10, err_msg=name)
    assert (
        generic_rank(
            mixed["side"], jac.jacobians_pinocchio(mixed["side"], mixed["side"].sample(rng, 64))[0]
        )
        == 4
    )  # < min(m, n) = 5


def test_screen_accepts_almost_everything(shipped, backend):
    """The SVD fallback is the exception (the speed depends on it)."""
    robot = shipped["ur5"]
    Q = robot.sample(np.random.default_rng(3), 20000)
    kernel = jac.chain_kernel(robot)
    if backend == "numba":
        N = len(Q)
        out, ok = jac._empty_batch(N), np.empty(N, dtype=bool)
        jac.numba_kernels().chain_evaluate(
            Q,
            *kernel.numba_args(),
            6,
            TOL,
            out.sigma_max,
            out.sigma_min,
            out.manipulability,
            out.rank,
            out.rotation,
            out.position,
            ok,
        )
        rejected = np.mean(~ok)
    else:
        Re, pe, Je = kernel._entries(np.ascontiguousarray(Q.T))
        lam, off = jac._jacobi_numpy(jac._gram(Je, len(Q), 6, 6), len(Q), jac.NUMPY_JACOBI_SWEEPS)
        out = jac._empty_batch(len(Q))
        rejected = np.mean(
            ~jac._screen(
                lam, off, 6, TOL, 6, out.sigma_max, out.sigma_min, out.manipulability, out.rank
            )
        )
    assert rejected < 0.03


def ur5_configs(rng, count, **fixed):
    Q = rng.uniform(-math.pi, math.pi, (count, 6))
    names = [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ]
    for joint, value in fixed.items():
        Q[:, names.index(joint)] = value
    return Q


def test_exactly_singular_ur5(shipped, backend):
    robot = shipped["ur5"]
    rng = np.random.default_rng(5)
    Q = np.vstack(
        [
            ur5_configs(rng, 200, wrist_2_joint=0.0),
            ur5_configs(rng, 200, elbow_joint=0.0),
            ur5_configs(rng, 100, wrist_2_joint=math.pi),
            ur5_configs(rng, 100, elbow_joint=0.0, wrist_2_joint=0.0),
        ]
    )
    b = jac.evaluate(robot, Q, 6, TOL)
    ref = jac.evaluate_reference(robot, Q, 6, TOL)
    assert np.all(ref.rank < 6)
    np.testing.assert_array_equal(b.rank, ref.rank)
    np.testing.assert_allclose(b.sigma_max, ref.sigma_max, rtol=RTOL)
    # σ_min is rounding noise (~1e-17) here: what Pinocchio's and the kernel's
    # Jacobians round to differs, so compare it absolutely...
    np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=0, atol=1e-14)
    # ...and exactly against the SVD of the very Jacobians the kernel computed.
    J, _, _ = kernel_jacobians(robot, Q, backend)
    assert_measures_equal((b.sigma_max, b.sigma_min, b.manipulability, b.rank), J, 6)


@pytest.mark.parametrize("joint", ["wrist_2_joint", "elbow_joint"])
def test_near_singular_ur5(shipped, backend, joint):
    """σ ratio from 1e-3 down to 1e-9: relative accuracy is kept, ranks agree."""
    robot = shipped["ur5"]
    rng = np.random.default_rng(8)
    eps = np.repeat(10.0 ** -np.arange(2.0, 9.5, 0.25), 20)
    Q = ur5_configs(rng, eps.size)
    Q[:, robot.joints.index(joint)] = eps * rng.choice([-1.0, 1.0], eps.size)
    ref = jac.evaluate_reference(robot, Q, 6, TOL)
    assert ref.ratio.min() < 1e-9 and ref.ratio.max() > 1e-4
    b = jac.evaluate(robot, Q, 6, TOL)
    ratio_to_tol = ref.ratio / TOL
    clear = np.abs(ratio_to_tol - 1.0) > 1e-6  # not sitting on the rank threshold
    np.testing.assert_array_equal(b.rank[clear], ref.rank[clear])
    np.testing.assert_allclose(b.sigma_max, ref.sigma_max, rtol=RTOL)
    # Reference σ_min itself is only good to ~1e-16·σ_max absolute (LAPACK):
    np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=RTOL, atol=1e-15)
    J, _, _ = kernel_jacobians(robot, Q, backend)
    assert_measures_equal((b.sigma_max, b.sigma_min, b.manipulability, b.rank), J, 6)


def synthetic(rng, count, m, n, ratios):
    """Jacobians with singular values 1 ≥ … ≥ ratio (log-spaced), random U, V."""
    k = min(m, n)
    J = np.empty((count * len(ratios), m, n))
    i = 0
    for ratio in ratios:
        for _ in range(count):
            U, _ = np.linalg.qr(rng.standard_normal((m, m)))
            V, _ = np.linalg.qr(rng.standard_normal((n, n)))
            s = np.geomspace(1.0, ratio, k) * rng.uniform(0.2, 3.0)
            S = np.zeros((m, n))
            S[:k, :k] = np.diag(rng.permutation(s))
            J[i] = U @ S @ V.T
            i += 1
    return J


@pytest.mark.parametrize("shape", [(6, 6), (6, 7), (6, 4), (3, 5), (2, 2)])
def test_fast_measures_on_prescribed_singular_values(shape, backend):
    m, n = shape
    rng = np.random.default_rng(m * 10 + n)
    ratios = np.concatenate(
        [
            np.geomspace(1.0, 1e-9, 28),
            [3e-3, 2e-3, 1.5e-3, 1e-3, 7e-4, 5e-4, 3e-4, 2e-4, 1e-4],
            TOL * np.array([0.5, 0.9, 0.99, 1.01, 1.1, 2.0]),
        ]
    )
    J = synthetic(rng, 12, m, n, ratios)
    k = min(m, n)
    assert_measures_equal(jac.fast_measures(J, k, TOL), J, k, where=str(shape))
    # other tolerances: the threshold moves, ranks stay exact
    for tol in (1e-3, 1e-9):
        assert_measures_equal(jac.fast_measures(J, k, tol), J, k, tol=tol)


def test_generic_rank_below_min_m_n(backend):
    """r_g < k: σ_{r_g} is not the smallest singular value; the zero ones must not count."""
    rng = np.random.default_rng(2)
    J = synthetic(rng, 40, 6, 6, [1e-1, 1e-2])
    J[:, :, 5] = J[:, :, 4]  # rank 5 exactly
    assert_measures_equal(jac.fast_measures(J, 5, TOL), J, 5)
    assert_measures_equal(jac.fast_measures(J, 5, 0.0), J, 5, tol=0.0)  # all to SVD
    empty = jac.fast_measures(np.zeros((0, 6, 6)), 6, TOL)
    assert all(len(a) == 0 for a in empty)


def test_zero_generic_rank_and_zero_jacobian(backend):
    J = np.zeros((5, 3, 3))
    J[2] = np.eye(3)
    assert_measures_equal(jac.fast_measures(J, 3, TOL), J, 3)
    got = jac.fast_measures(J, 0, TOL)
    assert np.all(got[1] == 0.0) and np.all(got[2] == 1.0)


def test_small_and_empty_batches(shipped, backend):
    robot = shipped["panda"]
    for N in (0, 1, 7, 130):
        Q = robot.sample(np.random.default_rng(N), N)
        b = jac.evaluate(robot, Q, 6, TOL)
        ref = jac.evaluate_reference(robot, Q, 6, TOL)
        assert b.sigma_min.shape == (N,) and b.rotation.shape == (N, 3, 3)
        np.testing.assert_array_equal(b.rank, ref.rank)
        np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=RTOL)


def test_evaluate_rejects_wrong_shapes(shipped):
    with pytest.raises(ValueError):
        jac.evaluate(shipped["ur5"], np.zeros((3, 5)), 6, TOL)


# ---------------------------------------------------------------------------
# Backends
# ---------------------------------------------------------------------------
def test_backend_selection(monkeypatch):
    with pytest.raises(ValueError):
        jac.set_backend("fortran")
    monkeypatch.setenv("SINGSCAN_BACKEND", "fortran")
    with pytest.raises(OptionError, match="SINGSCAN_BACKEND"):
        jac.backend()
    monkeypatch.setenv("SINGSCAN_BACKEND", "pinocchio")
    assert jac.backend() == "pinocchio"
    monkeypatch.setenv("SINGSCAN_BACKEND", "numpy")
    assert jac.backend() == "numpy"
    jac.set_backend("pinocchio")
    try:
        assert jac.backend() == "pinocchio"
    finally:
        jac.set_backend(None)
    monkeypatch.delenv("SINGSCAN_BACKEND")
    assert jac.backend() == ("numba" if HAVE_NUMBA else "numpy")


def test_without_numba_auto_is_numpy(monkeypatch, shipped):
    monkeypatch.setattr(jac, "_numba_module", None)
    monkeypatch.setattr(jac, "_numba_error", "ImportError: simulated")
    monkeypatch.delenv("SINGSCAN_BACKEND", raising=False)
    assert jac.backend() == "numpy"
    jac.set_backend("numba")
    try:
        with pytest.raises(MissingExtraError, match="singscan\\[fast\\]"):
            jac.backend()
    finally:
        jac.set_backend(None)
    robot = shipped["ur5"]
    Q = robot.sample(np.random.default_rng(0), 500)
    np.testing.assert_array_equal(
        jac.evaluate(robot, Q, 6, TOL).rank, jac.evaluate_reference(robot, Q, 6, TOL).rank
    )


def test_module_imports_without_numba(tmp_path):
    """The default install: numba absent (import blocked) -> numpy, same results."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from singscan import jacobian as jac\n"
        "from singscan.loading import load_robot\n"
        f"r = load_robot({str(ROBOTS / 'ur5.yaml')!r})\n"
        "Q = r.sample(np.random.default_rng(0), 300)\n"
        "b = jac.evaluate(r, Q, 6, 1e-6)\n"
        "ref = jac.evaluate_reference(r, Q, 6, 1e-6)\n"
        "assert jac.backend() == 'numpy', jac.backend()\n"
        "assert (b.rank == ref.rank).all()\n"
        "assert np.allclose(b.sigma_min, ref.sigma_min, rtol=1e-6, atol=0)\n"
        "print('ok')\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "SINGSCAN_BACKEND"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
def test_backends_share_the_screen_constants():
    nb = jac.numba_kernels()
    assert nb.SCREEN_ACCURACY == jac.SCREEN_ACCURACY
    assert nb.GRAM_ERROR == jac.GRAM_ERROR


def test_prepare_builds_the_kernel(shipped, backend):
    robot = shipped["puma560_dh"]
    assert jac.prepare(robot) == backend
    assert jac.chain_kernel(robot) is not None


def test_kernel_is_rebuilt_when_the_robot_changes(tmp_path):
    path = tmp_path / "mixed.urdf"
    path.write_text(MIXED_URDF)
    robot = load_robot(path, frame="tool", joints=["j1", "j2", "j4", "j5"])
    Q = robot.sample(np.random.default_rng(0), 200)
    first = jac.chain_kernel(robot)
    robot = robot.holding({"j3": 0.15})  # the held prismatic
    assert jac.chain_kernel(robot) is not first
    b = jac.evaluate(robot, Q, 4, TOL)
    J0, _, p0 = jac.jacobians_pinocchio(robot, Q)
    np.testing.assert_allclose(b.position, p0, atol=1e-10)
    assert_measures_equal((b.sigma_max, b.sigma_min, b.manipulability, b.rank), J0, 4)
