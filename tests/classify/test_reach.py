"""The global reachability probe (singscan.classify.reach) on the planar 2R, whose workspace is
the annulus |l1 - l2| ≤ r ≤ l1 + l2 (closed form)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import planar_2r_fk
from singscan.classify.reach import (
    ProbeSettings,
    Request,
    search,
    search_many,
    starts,
    stationarity,
    task_errors,
)


def _target(x, y):
    return pin.SE3(np.eye(3), np.array([x, y, 0.0]))


def test_reached_target_has_a_witness_within_the_limits(planar_robot):
    robot = planar_robot(1.0, 0.5)
    q = np.array([0.2, 1.0])
    S = starts(robot, q, np.zeros((2, 0)), ProbeSettings())
    goal = planar_2r_fk([-0.9, 2.0], 1.0, 0.5)  # r inside (0.5, 1.5)
    at = search(robot, _target(*goal), S, ProbeSettings(), epsilon=1e-3)
    assert at.reached and at.clear and at.witness is not None
    assert np.all(np.abs(at.witness) <= math.pi)
    tip = planar_2r_fk(at.witness, 1.0, 0.5)
    assert np.linalg.norm(tip - goal) / robot.length_scale <= at.residual + 1e-15 < 1e-4


def test_target_beyond_the_reach_is_clearly_not_reached(planar_robot):
    """r = 1.5 + 1e-3·L: the nearest reachable pose is 1e-3·L away, so the best
    residual is 1e-3 (unit-free) and the search has converged there."""
    robot = planar_robot(1.0, 0.5)
    L = robot.length_scale
    S = starts(robot, np.array([0.3, 0.0]), np.zeros((2, 0)), ProbeSettings())
    r = 1.5 + 1e-3 * L
    at = search(robot, _target(r * math.cos(0.3), r * math.sin(0.3)), S, ProbeSettings(), 1e-3)
    assert not at.reached and at.witness is None and at.clear
    assert abs(at.residual - 1e-3) < 1e-5


# -- the batched probe against the straightforward one ---------------------------------


def _sequential(robot, target, start_list, settings, eps):
    """The probe written the obvious way: one target, one wave of starts at a time,
    each wave solved until one start reaches the goal (or every start stalls)."""
    goal = settings.accept * eps
    eye = settings.damping**2 * np.eye(robot.m)
    best, best_q, tried = math.inf, start_list[0], 0
    for lo in range(0, len(start_list), settings.wave):
        Q = robot.clip(np.array(start_list[lo : lo + settings.wave], dtype=float))
        res = np.full(len(Q), np.inf)
        active = np.ones(len(Q), dtype=bool)
        for _ in range(settings.iterations):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            e, J = task_errors(robot, Q[idx], target)
            r = np.linalg.norm(e, axis=1)
            stalled = (r > 0.99 * res[idx]) & (r > 10 * goal)
            res[idx] = np.minimum(res[idx], r)
            done = (r < goal) | stalled
            active[idx[done]] = False
            if np.any(r < goal):
                break
            go = ~done
            if not go.any():
                break
            Jg, eg = J[go], e[go]
            JJt = Jg @ np.transpose(Jg, (0, 2, 1)) + eye
            dq = np.einsum("smn,sm->sn", Jg, np.linalg.solve(JJt, eg[..., None])[..., 0])
            step = np.linalg.norm(dq, axis=1, keepdims=True)
            dq *= np.minimum(1.0, settings.max_step / np.maximum(step, 1e-300))
            Q[idx[go]] = robot.clip(Q[idx[go]] + dq * robot.joint_scale)
        final = np.linalg.norm(task_errors(robot, Q, target)[0], axis=1)
        tried += len(Q)
        i = int(np.argmin(final))
        if final[i] < goal:
            return (True, float(final[i]), Q[i], tried, True)
        if final[i] < best:
            best, best_q = float(final[i]), Q[i].copy()
    e, J = task_errors(robot, best_q[None, :], target)
    converged = bool(stationarity(J, e)[0] <= settings.stationary)
    return (False, best, None, tried, best >= settings.clear * eps and converged)


def _probe_requests(robot, q, settings):
    """Targets around the singular pose x* = f(q): ±ε along each lost direction and
    a few ε, as classify probes them (reached and blocked sides mixed)."""
    J = robot.jacobian(q)
    U, s, Vt = np.linalg.svd(J)
    rank = int(np.sum(s > 1e-6 * max(s[0], 1.0)))
    S = starts(robot, q, Vt[rank:].T, settings)
    x = robot.placement(q)
    return [
        Request(robot.displaced(x, sign * eps * U[:, k]), S, eps)
        for k in range(rank, robot.m)
        for sign in (1, -1)
        for eps in (2e-3, 2e-4)
    ]


@pytest.mark.parametrize(
    "name, q",
    [
        ("planar_2r", [0.3, 0.0]),  # stretched: outward blocked, inward reached
        ("planar_2r", [0.4, math.pi]),  # folded onto the base: reached all around
        ("ur5", [0.3, -1.2, 1.4, -0.6, 0.0, 0.4]),  # wrist_2 = 0
    ],
)
def test_batched_probe_is_the_sequential_probe(name, q, request):
    """Every target solved together in one batch gives exactly the attempt (verdict,
    residual, witness, starts tried) of the obvious one-target-at-a-time search."""
    robot = request.getfixturevalue("robot_2r" if name == "planar_2r" else name)
    settings = ProbeSettings(random_starts=100, wave=32)
    requests = _probe_requests(robot, np.array(q), settings)
    batched = search_many(robot, requests, settings)
    assert {a.reached for a in batched} == ({True, False} if q[1] == 0.0 else {True})
    for req, got in zip(requests, batched):
        reached, residual, witness, tried, clear = _sequential(
            robot, req.target, req.starts, settings, req.epsilon
        )
        assert (got.reached, got.residual, got.starts, got.clear) == (
            reached,
            residual,
            tried,
            clear,
        )
        assert (got.witness is None) == (witness is None)
        if witness is not None:
            assert np.array_equal(got.witness, witness)


def test_a_row_follows_the_same_path_in_any_batch(ur5):
    """The rows of the probe never interact: the Jacobians of a configuration are
    the same alone and inside a large batch (the path of a search, and so its
    verdict, cannot depend on what else is classified with it)."""
    Q = ur5.sample(np.random.default_rng(5), 300)
    target = ur5.placement(Q[0])
    e_all, J_all = task_errors(ur5, Q, target)
    for i in (0, 7, 299):
        e1, J1 = task_errors(ur5, Q[i : i + 1], target)
        assert np.array_equal(e1[0], e_all[i]) and np.array_equal(J1[0], J_all[i])


def test_task_error_is_plain_pinocchio_up_to_half_turns(ur5):
    """The one task error of singscan (the probe's and the second-order test's) is
    ``(p_t − p(q)) / length_scale`` and ``log3(R_t R(q)ᵀ)``, computed here with plain
    Pinocchio per configuration, for targets turned up to just short of π away
    (where a rotation vector's branch choice matters)."""
    rng = np.random.default_rng(3)
    Q = ur5.sample(rng, 40)
    model = ur5.model
    data = model.createData()
    base = ur5.placement(Q[0])
    for angle in (0.3, 2.0, math.pi - 1e-6):
        axis = rng.standard_normal(3)
        turn = pin.exp3(angle * axis / np.linalg.norm(axis))
        target = pin.SE3(turn @ base.rotation, base.translation + 0.1)
        e, _ = task_errors(ur5, Q, target)
        for q, row in zip(Q, e):
            pin.framesForwardKinematics(model, data, ur5.to_pinocchio(q))
            M = data.oMf[model.getFrameId(ur5.frame)]
            expected = np.concatenate(
                [
                    (target.translation - M.translation) / ur5.length_scale,
                    pin.log3(target.rotation @ M.rotation.T),
                ]
            )
            assert np.allclose(row, expected, rtol=0, atol=1e-9 * max(1.0, np.abs(expected).max()))
