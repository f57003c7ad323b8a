"""Global reachability probe: can *any* configuration within the joint limits
reach a task-space target?

Used to settle whether a singular configuration lies on the workspace
boundary.  The probe runs damped least squares (Levenberg–Marquardt) on the
unit-free task error from many starts: the singular configuration itself,
self-motions along its null space (which can reach other points of the same
fibre, from where the lost direction may be producible — the wrist flip), and
random configurations (other IK branches).  The joint-limit box is enforced by
projection after every step.

A target counts as reached when the residual falls below ``accept`` (a
fraction of the probe distance ε, so that a blocked side, whose residual is at
least its distance ε to the reachable set, can never pass).  A target not
reached is *clearly* not reached when the best residual stays above ``clear · ε``
(a boundary keeps the target at about ε from every reachable pose); between the
two the probe cannot decide.

Each side is probed at a ladder of displacements ``ε, ε/3, ε/10``: a verdict
that changes along the ladder depends on the scale (another singular set or a
joint limit is within ε) and is reported as uncertain.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from singscan.kernels import row_jacobians
from singscan.model.robot import Robot


@dataclass(frozen=True)
class ProbeSettings:
    """Parameters of the reachability probe (unit-free task units)."""

    epsilon: float = 2e-3  # largest distance of the probed targets from x*
    accept: float = 0.1  # reached when residual < accept · epsilon
    clear: float = 0.5  # clearly not reached when best residual ≥ clear · epsilon
    ladder: tuple[float, ...] = (1.0, 1 / 3, 0.1)  # ε multipliers, each side tried at all
    sigma_margin: float = 0.1  # ε ≤ sigma_margin · σ_r² (σ_r: smallest non-zero σ)
    min_epsilon: float = 1e-5  # below this the probe is too close to its tolerance
    stationary: float = 0.05  # a best start not reached must be this close to stationary
    random_starts: int = 300
    iterations: int = 100
    damping: float = 1e-3
    max_step: float = 0.5  # rad (or unit-free m) per iteration
    seed: int = 0
    wave: int = 64  # starts solved together


def log3_batch(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of a stack of rotations ``(N, 3, 3)`` (robust up to angle π).

    Via the unit quaternion (Shepperd's branch choice: largest diagonal term),
    ``log R = 2 atan2(‖v‖, w) v/‖v‖`` with ``w ≥ 0``.
    """
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    diag = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    dmax = diag.max(axis=1)
    quat = np.empty((len(R), 4))  # (w, x, y, z)
    use_w = tr >= dmax
    w = 0.5 * np.sqrt(np.maximum(1.0 + tr, 1e-300))
    quat[:, 0] = w
    quat[:, 1] = (R[:, 2, 1] - R[:, 1, 2]) / (4 * w)
    quat[:, 2] = (R[:, 0, 2] - R[:, 2, 0]) / (4 * w)
    quat[:, 3] = (R[:, 1, 0] - R[:, 0, 1]) / (4 * w)
    for i in range(3 if not use_w.all() else 0):  # small rotations: the w branch only
        j, k = (i + 1) % 3, (i + 2) % 3
        sel = ~use_w & (diag[:, i] >= dmax)
        use_w |= sel  # later axes must not overwrite this row
        if not sel.any():
            continue
        Rs = R[sel]
        c = 0.5 * np.sqrt(np.maximum(1.0 + Rs[:, i, i] - Rs[:, j, j] - Rs[:, k, k], 1e-300))
        quat[sel, 1 + i] = c
        quat[sel, 0] = (Rs[:, k, j] - Rs[:, j, k]) / (4 * c)
        quat[sel, 1 + j] = (Rs[:, j, i] + Rs[:, i, j]) / (4 * c)
        quat[sel, 1 + k] = (Rs[:, k, i] + Rs[:, i, k]) / (4 * c)
    quat[quat[:, 0] < 0] *= -1
    v = quat[:, 1:]
    nv = np.linalg.norm(v, axis=1)
    angle = 2 * np.arctan2(nv, quat[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(nv > 1e-12, angle / np.maximum(nv, 1e-300), 2.0)
    return v * factor[:, None]


def task_errors(
    robot: Robot, Q: np.ndarray, target: pin.SE3 | tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-free errors ``target ⊖ f(q)`` ``(S, m)`` and Jacobians ``(S, m, n)`` of many q.

    Args:
        robot: the robot.
        Q: ``(S, n)`` configurations (rad / m).
        target: one pose, or one per row as ``(R (S, 3, 3), p (S, 3))``.

    Returns:
        ``(e, J)``.  Each row depends on its own ``q`` and target only
        (:func:`singscan.kernels.row_jacobians`), never on the rest of the batch.
    """
    Q = np.asarray(Q, dtype=float)
    if isinstance(target, pin.SE3):
        Rt = np.repeat(target.rotation[None, :, :], len(Q), axis=0)
        pt = np.repeat(target.translation[None, :], len(Q), axis=0)
    else:
        Rt, pt = target
    J, R, p = row_jacobians(robot, Q)
    if robot.rows.max() < 3:  # position rows only: no rotation error to compute
        return (pt - p)[:, robot.rows] * robot.row_scale, J
    e6 = np.concatenate([pt - p, log3_batch(Rt @ np.transpose(R, (0, 2, 1)))], axis=1)
    return e6[:, robot.rows] * robot.row_scale, J


def stationarity(J: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``‖Jᵀe‖ / (‖J‖_F ‖e‖)`` per row: 0 at a stationary point of ``½‖e‖²``.

    A search that stops far from its target at a small value has converged to the
    nearest pose it can reach (a boundary keeps the target there); a large value
    means it merely ran out of iterations.
    """
    g = np.linalg.norm(np.einsum("smn,sm->sn", J, e), axis=1)
    scale = np.linalg.norm(J, axis=(1, 2)) * np.linalg.norm(e, axis=1)
    return g / np.maximum(scale, 1e-300)


def solve_groups(
    robot: Robot,
    Q0: np.ndarray,
    group: np.ndarray,
    targets: tuple[np.ndarray, np.ndarray],
    goal: np.ndarray,
    settings: ProbeSettings,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least squares from every row of ``Q0`` at once, rows in groups.

    Row ``i`` belongs to group ``group[i]``, which has its own target and goal.
    A row stops when it stagnates (less than 1 % progress in an iteration while
    still far from the goal: a local minimum); a whole group stops as soon as one
    of its rows reaches the goal.  Groups do not interact: a group's rows follow
    the same path whatever other groups are solved with them.

    Args:
        robot: the robot.
        Q0: ``(S, n)`` start configurations (rad / m), projected onto the limits.
        group: ``(S,)`` group index of each row, in ``[0, G)``.
        targets: ``(R (G, 3, 3), p (G, 3))`` the target pose of each group.
        goal: ``(G,)`` unit-free residual below which a group's target is reached.
        settings: damping, step bound and iteration count.

    Returns:
        ``(Q, residuals)``: the final configurations and their unit-free residuals.
    """
    Q = robot.clip(np.array(Q0, dtype=float))
    group = np.asarray(group)
    S = len(Q)
    res = np.full(S, np.inf)  # best residual so far (stagnation test)
    last = np.full(S, np.inf)  # residual at the current Q
    active = np.ones(S, dtype=bool)
    stepped = np.ones(S, dtype=bool)  # moved since its residual was computed (or never)
    eye = settings.damping**2 * np.eye(robot.m)
    Rg, pg = targets
    for _ in range(settings.iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        g = group[idx]
        e, J = task_errors(robot, Q[idx], (Rg[g], pg[g]))
        r = np.linalg.norm(e, axis=1)
        last[idx] = r
        stepped[idx] = False
        gl = goal[g]
        stalled = (r > 0.99 * res[idx]) & (r > 10 * gl)
        res[idx] = np.minimum(res[idx], r)
        hit = r < gl
        done = hit | stalled
        if hit.any():
            done |= np.isin(g, g[hit])  # a reached target ends its group
        active[idx[done]] = False
        go = ~done
        if not go.any():
            break
        Jg, eg = (J, e) if go.all() else (J[go], e[go])
        JJt = Jg @ np.transpose(Jg, (0, 2, 1)) + eye
        dq = np.einsum("smn,sm->sn", Jg, np.linalg.solve(JJt, eg[..., None])[..., 0])
        step = np.linalg.norm(dq, axis=1, keepdims=True)
        dq *= np.minimum(1.0, settings.max_step / np.maximum(step, 1e-300))
        moved = idx[go]
        Q[moved] = robot.clip(Q[moved] + dq * robot.joint_scale)  # q̃ step → q
        stepped[moved] = True
    tail = np.flatnonzero(stepped)  # out of iterations after a step, or never evaluated
    if tail.size:
        e, _ = task_errors(robot, Q[tail], (Rg[group[tail]], pg[group[tail]]))
        last[tail] = np.linalg.norm(e, axis=1)
    return Q, last


def starts(
    robot: Robot, q: np.ndarray, null_space: np.ndarray, settings: ProbeSettings
) -> np.ndarray:
    """Start configurations: q, self-motions of q, random configurations."""
    out = [q]
    for k in range(null_space.shape[1]):
        v = null_space[:, k] * robot.joint_scale
        for t in (0.05, 0.5, 1.5):
            out.extend([q + t * v, q - t * v])
    rng = np.random.default_rng(settings.seed)
    return np.vstack([np.array(out), robot.sample(rng, settings.random_starts)])


@dataclass(frozen=True)
class Attempt:
    """One probed target ``x* ⊕ εu`` and what the search found.

    Attributes:
        epsilon: displacement ε (unit-free task units).
        reached: some start converged to ``residual < accept · ε``.
        residual: best unit-free residual ``‖target ⊖ f(q)‖`` found.
        witness: for a reached target, the configuration (within the joint
            limits, rad / m) whose forward kinematics lands there; else None.
        starts: number of starts tried.
        clear: reached, or not reached with ``residual ≥ clear · ε`` by a best start
            that has converged (stationary residual, see :func:`stationarity`).
    """

    epsilon: float
    reached: bool
    residual: float
    witness: np.ndarray | None
    starts: int
    clear: bool


#: Starts solved together at most (bounds the memory of a batch: ~1.5 kB a row).
MAX_ROWS = 16384


def _slices(jobs: list, sizes: list[int]) -> list[list]:
    """Consecutive runs of ``jobs`` of at most :data:`MAX_ROWS` rows in all
    (a job larger than that alone)."""
    out: list[list] = []
    rows = 0
    for job, size in zip(jobs, sizes):
        if not out or rows + size > MAX_ROWS:
            out.append([])
            rows = 0
        out[-1].append(job)
        rows += size
    return out


@dataclass(frozen=True)
class Request:
    """One target for :func:`search_many`.

    Attributes:
        target: the pose to reach (task rows only count).
        starts: start configurations ``(S, n)``, nearest first, tried in waves of
            ``settings.wave``.
        epsilon: distance of ``target`` from the singular pose (unit-free); sets
            the acceptance ``accept · ε``.
    """

    target: pin.SE3
    starts: np.ndarray
    epsilon: float


def search_many(
    robot: Robot, requests: Sequence[Request], settings: ProbeSettings
) -> list[Attempt]:
    """:func:`search` for many targets at once: one batched solve per round.

    The result is the sequential one exactly: for each target the starts are
    tried in waves (``settings.wave``) and the first wave that reaches it gives
    the witness.  Round 1 solves every target's first wave together; round 2 all
    the remaining waves of the targets not reached yet (a wave's result does not
    depend on the waves before it, so they are solved side by side, then read in
    order).

    Args:
        robot: the robot.
        requests: the targets, their starts and displacements.
        settings: probe parameters.

    Returns:
        One :class:`Attempt` per request, in order.
    """
    n = len(requests)
    goals = np.array([settings.accept * r.epsilon for r in requests])
    Rt = np.array([r.target.rotation for r in requests]).reshape(n, 3, 3)
    pt = np.array([r.target.translation for r in requests]).reshape(n, 3)
    w = settings.wave
    # waves[i]: (Q, residuals) of each wave of request i solved so far, in order.
    waves: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(n)]
    first = [(i, 0) for i in range(n)]
    rest = [(i, lo) for i, r in enumerate(requests) for lo in range(w, len(r.starts), w)]
    for rnd, jobs in enumerate((first, rest)):
        if rnd == 1:  # only the targets the first waves did not reach
            jobs = [(i, lo) for i, lo in jobs if float(waves[i][0][1].min()) >= goals[i]]
        for part in _slices(jobs, [len(requests[i].starts[lo : lo + w]) for i, lo in jobs]):
            Q0 = np.vstack([requests[i].starts[lo : lo + w] for i, lo in part])
            sizes = [len(requests[i].starts[lo : lo + w]) for i, lo in part]
            gid = np.repeat(np.arange(len(part)), sizes)
            idx = np.array([i for i, _ in part])
            Q, res = solve_groups(robot, Q0, gid, (Rt[idx], pt[idx]), goals[idx], settings)
            bounds = np.concatenate([[0], np.cumsum(sizes)])
            for k, (i, _) in enumerate(part):
                waves[i].append((Q[bounds[k] : bounds[k + 1]], res[bounds[k] : bounds[k + 1]]))
    out: list[Attempt | None] = [None] * n
    pending: list[tuple[int, float, np.ndarray, int]] = []
    for i, r in enumerate(requests):
        best, best_q, tried = math.inf, r.starts[0], 0
        for Q, res in waves[i]:
            tried += len(Q)
            j = int(np.argmin(res))
            if res[j] < goals[i]:
                out[i] = Attempt(r.epsilon, True, float(res[j]), Q[j].copy(), tried, True)
                break
            if res[j] < best:
                best, best_q = float(res[j]), Q[j].copy()
        else:
            pending.append((i, best, best_q, tried))
    if pending:
        # Whether each best start has converged (stationary), in one batch.
        sel = np.array([i for i, *_ in pending])
        e, J = task_errors(robot, np.array([q for *_, q, _ in pending]), (Rt[sel], pt[sel]))
        still = stationarity(J, e) <= settings.stationary
        for (i, best, _, tried), converged in zip(pending, still):
            eps = requests[i].epsilon
            clear = best >= settings.clear * eps and bool(converged)
            out[i] = Attempt(eps, False, best, None, tried, clear)
    return [a for a in out if a is not None]


def search(
    robot: Robot,
    target: pin.SE3,
    start_list: np.ndarray,
    settings: ProbeSettings,
    epsilon: float | None = None,
) -> Attempt:
    """Search for a configuration within the limits that reaches ``target``.

    Args:
        robot: the robot.
        target: the pose to reach (task rows only count).
        start_list: start configurations ``(S, n)``, nearest first.
        settings: probe parameters.
        epsilon: distance of ``target`` from the singular pose (unit-free); sets the
            acceptance ``accept · ε``.  Default ``settings.epsilon``.

    Returns:
        The :class:`Attempt`.  Starts run in waves, so an easy target costs one wave.
    """
    eps = settings.epsilon if epsilon is None else epsilon
    return search_many(
        robot, [Request(target, np.asarray(start_list, dtype=float), eps)], settings
    )[0]


def reachable(
    robot: Robot, target: pin.SE3, start_list: np.ndarray, settings: ProbeSettings
) -> bool:
    """True when some start converges onto ``target`` (at ``settings.epsilon``)."""
    return search(robot, target, start_list, settings).reached
