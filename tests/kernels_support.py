"""Shared material of the tests of :mod:`singscan.kernels`: robots (the
shipped ones and a URDF with continuous, prismatic, unaligned, fixed and
non-supporting joints) and the SVD-based assertions, all independent of the
code under test."""

from __future__ import annotations

import functools
import math
import tempfile
from pathlib import Path

import numpy as np

from conftest import ROBOTS
from singscan.kernels.backend import numba_module
from singscan.model.loading import load_robot

SHIPPED = ["planar_2r", "planar_2r_unequal", "planar_3r", "puma560_dh", "ur5", "panda"]
HAVE_NUMBA = numba_module() is not None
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


@functools.cache
def shipped_robots() -> dict:
    return {name: load_robot(ROBOTS / f"{name}.yaml") for name in SHIPPED}


def mixed_path(directory: Path) -> Path:
    path = Path(directory) / "mixed.urdf"
    path.write_text(MIXED_URDF)
    return path


@functools.cache
def mixed_robots() -> dict:
    """The mixed URDF as several robots: full task (m > n: JᵀJ), position task
    (m < n: JJᵀ), a fixed-at-q_ref prismatic joint, and a moving joint that does
    not support the frame (zero column: generic rank below min(m, n))."""
    path = mixed_path(Path(tempfile.mkdtemp(prefix="singscan-mixed-")))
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
                > TOL * np.maximum(np.linalg.svd(J, compute_uv=False)[:, :1], 1.0),
                axis=1,
            )
        )
    )


def kernel_jacobians(kernel, Q, backend):
    """The chain kernel's ``(J, R, p)`` with the given fast backend."""
    assert kernel is not None
    return kernel.jacobians_numpy(Q) if backend == "numpy" else kernel.jacobians_numba(Q)


#: What two backward-stable SVDs of one matrix may differ by, per σ_1: LAPACK's
#: and the compiled one-sided Jacobi's (the screen's rejects) each have
#: |Δσ_i| ≤ c·n·eps·σ_1, which is all the digits a σ_i near 0 has.
SVD_NOISE = 1e-14


def assert_measures_equal(got, J, rg, tol=TOL, where="", backend=None):
    """``got`` (σ_max, σ_min, manipulability, rank) against LAPACK's SVD of ``J``:
    within ``RTOL`` relative; with the numba backend (or an unnamed one, which may
    be it) also within the noise of any SVD (``SVD_NOISE·σ_1``, and its effect on
    the product) where a σ is that small, as its rejected rows take the compiled SVD."""
    smax, smin, manip, rank = got
    s = np.linalg.svd(J, compute_uv=False)
    # σ_i counts above tol·max(σ_1, 1): the unit-free floor of metrics.RANK_FLOOR.
    ref = np.maximum(s[:, :1], 1.0)
    lapack = backend in ("numpy", "pinocchio")
    noise = np.zeros(len(s)) if lapack else SVD_NOISE * s[:, 0]
    # A σ within the noise of the threshold may count either way (it does so
    # on the last bits of whichever SVD): the rank is then one of the two.
    thr = tol * ref
    low = np.sum(s > thr + noise[:, None], axis=1)
    high = np.sum(s > thr - noise[:, None], axis=1)
    sharp = low == high
    np.testing.assert_array_equal(rank[sharp], low[sharp], err_msg=where)
    assert np.all((rank >= low) & (rank <= high)), where
    np.testing.assert_allclose(smax, s[:, 0], rtol=RTOL, atol=0, err_msg=where)
    _close(smin, s[:, rg - 1] if rg > 0 else np.zeros(len(s)), noise, where)
    # Π σ_i moves by at most Σ_i Δσ_i Π_{j≠i} σ_j (first order).
    others = np.array([[np.prod(np.delete(row[:rg], i)) for i in range(rg)] for row in s])
    _close(manip, np.prod(s[:, :rg], axis=1), noise * others.sum(axis=1), where)


def _close(got, want, noise, where):
    bad = np.abs(got - want) > RTOL * np.abs(want) + noise
    assert not bad.any(), f"{where}: {got[bad][:5]} vs {want[bad][:5]} (noise {noise[bad][:5]})"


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
