"""Kinematic classification of a configuration: regular, boundary or interior.

Definitions (unit-free task coordinates, see :mod:`singscan.model.robot`):

* ``q*`` is *singular* when ``rank J(q*) < r_g`` (the generic rank).
* The *lost directions* span the task directions the image of ``J`` has at
  nearby regular configurations but not at ``q*``: a subspace of dimension
  ``k = r_g - r``.  When ``m = r_g`` it is spanned by the left singular vectors
  ``u_{r+1..m}``; otherwise it is recovered from the range of ``J`` at a nearby
  configuration, with ``range J(q*)`` removed.
* ``q*`` is a *boundary* singularity when, for some unit ``u`` of the lost
  subspace, the pose ``x* ⊕ εu`` is reached by no configuration within the
  joint limits, for every small ε; otherwise it is *interior*.

Method (the whole lost subspace, not one basis vector at a time):

1. Second order (:mod:`singscan.classify.secondorder`): ``+u`` is locally blocked iff
   ``H_u`` is negative semidefinite on the null space.  The unit sphere of the
   lost subspace is searched for the minima of ``λ_max(H_u)``.  No ``u`` with
   ``λ_max(H_u) ≤ 0`` ⇒ every side is covered by the self-motions of ``q*``
   itself ⇒ interior.
2. Otherwise the most blocked directions found go, both signs, to the global
   reachability probe (:mod:`singscan.classify.reach`): another IK branch may reach a
   side this one cannot.  Boundary when a side is reached by none.
3. Scale: ε is kept small compared with the distance to other singular sets,
   ``ε ≤ sigma_margin · σ_r²`` (``σ_r`` the smallest non-zero singular value:
   at distance δ from a deeper rank drop ``σ_r ∝ δ`` and the other set's image
   is ``∝ δ²`` away), and each side is probed at ``ε, ε/3, ε/10``.  A side
   whose verdict changes along that ladder, whose best residual is neither
   "reached" nor clearly "not reached", or an ε that cannot be made small
   enough, makes the verdict *uncertain* (``certain = False`` with the reason);
   the verdict kept is the one at the smallest ε.

Every probed side is kept as evidence (:class:`Side`): displacement, residual
and, when reached, the witness configuration.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from singscan.classify.describe import describe, direction_words
from singscan.classify.reach import Attempt, ProbeSettings, Request, search_many, starts
from singscan.classify.secondorder import HESSIAN_TOL, Direction, most_blocked, reduced_hessians
from singscan.model.robot import Robot

#: Size of the configuration step used to recover lost directions.
NEARBY_STEP = 1e-5


@dataclass(frozen=True)
class Side:
    """The probe's findings on one side ``x* ⊕ (sign · ε u)``.

    Attributes:
        sign: ``+1`` or ``-1``.
        attempts: one :class:`~singscan.classify.reach.Attempt` per ε of the ladder, largest first.
        local: second-order verdict of this side: blocked | degenerate | covered.
    """

    sign: int
    attempts: tuple[Attempt, ...]
    local: str

    @property
    def reached(self) -> bool:
        """Verdict at the smallest ε (the local one)."""
        return self.attempts[-1].reached

    @property
    def failed(self) -> bool:
        """Covered by the self-motions to second order, yet not reached: the search failed."""
        return self.local == "covered" and not any(a.reached for a in self.attempts)

    @property
    def certain(self) -> bool:
        """Same verdict at every ε, each attempt clear, no failed search."""
        return (
            len({a.reached for a in self.attempts}) == 1
            and all(a.clear for a in self.attempts)
            and not self.failed
        )

    def doubt(self) -> str:
        """Why this side is not certain, in words ('' when it is)."""
        word = "+" if self.sign > 0 else "-"
        if self.failed:
            return (
                f"side {word}: covered to second order (λ_max(H_u) > 0) yet not reached "
                "at any ε: the search failed, so its failures elsewhere prove nothing"
            )
        if len({a.reached for a in self.attempts}) > 1:
            yes = ", ".join(f"{a.epsilon:.2g}" for a in self.attempts if a.reached)
            no = ", ".join(f"{a.epsilon:.2g}" for a in self.attempts if not a.reached)
            return f"side {word}: reached at ε = {yes} but not at ε = {no} (scale-dependent)"
        for a in self.attempts:
            if not a.clear:
                return (
                    f"side {word}: best residual {a.residual:.2g} at ε = {a.epsilon:.2g} is "
                    "between reached and clearly not reached, or the search had not converged"
                )
        return ""

    def to_json(self) -> dict[str, Any]:
        return {
            "sign": "+" if self.sign > 0 else "-",
            "local": self.local,
            "reached": self.reached,
            "certain": self.certain,
            "attempts": [
                {
                    "epsilon": a.epsilon,
                    "reached": a.reached,
                    "residual": a.residual,
                    "starts": a.starts,
                    "witness": None if a.witness is None else a.witness.tolist(),
                }
                for a in self.attempts
            ],
        }


@dataclass(frozen=True)
class Tested:
    """One tested unit direction ``u`` of the lost subspace and its two sides."""

    direction: Direction
    sides: tuple[Side, ...]
    words: str = ""

    @property
    def blocked_sign(self) -> int:
        """``+1``/``-1`` for the side reached by no configuration, ``0`` if none."""
        for s in self.sides:
            if not s.reached:
                return s.sign
        return 0

    def to_json(self) -> dict[str, Any]:
        d = self.direction
        return {
            "u": d.u.tolist(),
            "coefficients": d.coefficients.tolist(),
            "lambda_max": d.lambda_max,
            "lambda_min": d.lambda_min,
            "words": self.words,
            "sides": [s.to_json() for s in self.sides],
        }


@dataclass(frozen=True)
class Classification:
    """How a configuration is classified, and why.

    Attributes:
        kind: regular | boundary | interior.
        lost_directions: ``(k, m)`` orthonormal rows spanning the lost subspace
            (for ``k = 1`` pointing to the blocked side of a boundary).
        method: rank | second-order | reachability.
        hessian_eigenvalues: eigenvalues of ``H_i`` per lost basis vector.
        evidence: every tested direction with its probed sides.
        certain: False when the probe could not decide (see ``uncertainty``).
        uncertainty: the reason, '' when certain.
        reason: one sentence for people.
    """

    kind: str
    lost_directions: np.ndarray
    method: str
    hessian_eigenvalues: list[list[float]] = field(default_factory=list)
    evidence: tuple[Tested, ...] = ()
    certain: bool = True
    uncertainty: str = ""
    reason: str = ""

    @property
    def singular(self) -> bool:
        return self.kind != "regular"

    @property
    def blocked_direction(self) -> np.ndarray | None:
        """The unit direction whose side is reached by no configuration (boundary)."""
        for t in self.evidence:
            if t.blocked_sign:
                return t.blocked_sign * t.direction.u
        return None


def lost_directions(
    robot: Robot, q: np.ndarray, U: np.ndarray, rank: int, generic_rank: int, seed: int = 0
) -> np.ndarray:
    """Orthonormal lost task directions as rows, ``(r_g - r, m)``."""
    k = generic_rank - rank
    if k <= 0:
        return np.zeros((0, robot.m))
    if robot.m == generic_rank:
        return U[:, rank:generic_rank].T.copy()
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(robot.n)
    step = NEARBY_STEP * robot.joint_scale * w / np.linalg.norm(w)
    Un, _, _ = np.linalg.svd(robot.jacobian(q + step))
    near = Un[:, :generic_rank]
    here = U[:, :rank]
    residual = near - here @ (here.T @ near)
    Ur, _, _ = np.linalg.svd(residual)
    return Ur[:, :k].T.copy()


def probe_epsilon(s: np.ndarray, rank: int, probe: ProbeSettings) -> tuple[float, str]:
    """Largest probe displacement ε and, when it is too close to the tolerance, why.

    ``ε = min(probe.epsilon, sigma_margin · σ_r²)`` with ``σ_r`` the smallest
    non-zero singular value (unit-free), floored at ``probe.min_epsilon``.
    """
    eps = probe.epsilon
    if rank > 0:
        eps = min(eps, probe.sigma_margin * float(s[rank - 1]) ** 2)
    if eps < probe.min_epsilon:
        return probe.min_epsilon, (
            f"another singular set is very close (σ_{rank} = {float(s[rank - 1]):.2g}): "
            f"the probe cannot use a displacement small enough (ε ≥ {probe.min_epsilon:g})"
        )
    return eps, ""


def _candidates(lost: np.ndarray, H: np.ndarray, seed: int) -> list[Direction]:
    """Directions to probe: the most blocked ones; the basis too when every H_u ≈ 0."""
    found = most_blocked(lost, H, seed=seed)
    if lost.shape[0] > 1 and (H.size == 0 or np.abs(H).max() <= HESSIAN_TOL):
        # Second order says nothing anywhere: probe the basis vectors as well.
        basis: list[Direction] = []
        for i in range(lost.shape[0]):
            c = np.zeros(lost.shape[0])
            c[i] = 1.0
            basis.append(Direction(lost[i].copy(), c, 0.0, 0.0))
        found = basis + [f for f in found if all(abs(f.u @ b.u) < 0.95 for b in basis)]
    return found


@dataclass(frozen=True)
class _Pending:
    """A singular configuration prepared for the probe: everything but the searches."""

    q: np.ndarray
    lost: np.ndarray
    null_space: np.ndarray
    x_star: Any
    eigs: list[list[float]]
    candidates: list[Direction]
    method: str
    eps: float
    doubt: str
    requests: list[Request]


def _prepare(
    robot: Robot,
    q: np.ndarray,
    U: np.ndarray,
    Vt: np.ndarray,
    rank: int,
    generic_rank: int,
    probe: ProbeSettings,
    s: np.ndarray,
) -> _Pending:
    lost = lost_directions(robot, q, U, rank, generic_rank, probe.seed)
    null_space = Vt[rank:].T
    x_star = robot.placement(q)
    H = reduced_hessians(robot, q, x_star, lost, null_space)
    eigs: list[list[float]] = [np.linalg.eigvalsh(h).tolist() if h.size else [] for h in H]
    candidates = _candidates(lost, H, probe.seed)
    if candidates and candidates[0].local == "covered":
        method = "second-order"  # no side is blocked locally: probe only for witnesses
        candidates = candidates[:1]
    else:
        method = "reachability"
    eps, doubt = probe_epsilon(s, rank, probe)
    start_list = starts(robot, q, null_space, probe)
    requests = [
        Request(robot.displaced(x_star, sign * f * eps * d.u), start_list, f * eps)
        for d in candidates
        for sign in (1, -1)
        for f in probe.ladder
    ]
    return _Pending(q, lost, null_space, x_star, eigs, candidates, method, eps, doubt, requests)


def _conclude(
    robot: Robot, p: _Pending, attempts: list[Attempt], probe: ProbeSettings
) -> Classification:
    lost, method = p.lost, p.method
    tested = []
    steps = len(probe.ladder)
    for k, d in enumerate(p.candidates):
        sides = []
        for j, sign in enumerate((1, -1)):
            local = d.local if sign > 0 else d.flipped().local
            lo = (2 * k + j) * steps
            sides.append(Side(sign, tuple(attempts[lo : lo + steps]), local))
        tested.append(Tested(d, tuple(sides), direction_words(robot, p.q, p.x_star, d.u)))
    blocked = [t for t in tested if t.blocked_sign]
    kind = "boundary" if blocked else "interior"
    if kind == "boundary":
        # One certain blocked side settles it; else the first blocked side's doubt.
        sure = [t for t in blocked for sd in t.sides if sd.sign == t.blocked_sign and sd.certain]
        doubts = [] if sure else [sd.doubt() for t in blocked for sd in t.sides if not sd.reached]
        doubts += [sd.doubt() for t in tested for sd in t.sides if sd.failed]
    else:
        doubts = [sd.doubt() for t in tested for sd in t.sides if not sd.certain]
        if method == "second-order":
            # The local argument is a proof; a probe that fails to confirm it is noted.
            doubts = [
                f"the second-order test covers every side but the probe did not confirm ({x})"
                for x in doubts
            ]
    if p.doubt:
        doubts.insert(0, p.doubt)
    if (
        len(lost) == 1
        and blocked
        and blocked[0].blocked_sign * float(blocked[0].direction.u @ lost[0]) < 0
    ):
        lost = -lost  # one lost direction: report it pointing to its blocked side
    uncertainty = "; ".join(x for x in doubts if x)
    cls = Classification(kind, lost, method, p.eigs, tuple(tested), not uncertainty, uncertainty)
    reason = describe(
        robot, p.q, p.x_star, kind, lost, cls.blocked_direction, p.null_space, uncertainty
    )
    return replace(cls, reason=reason)


def _regular(robot: Robot) -> Classification:
    return Classification(
        "regular",
        np.zeros((0, robot.m)),
        "rank",
        reason="regular: Jacobian has its generic rank",
    )


#: Singular configurations prepared at a time by :func:`classify_many` (their
#: probes are then solved in batches of at most :data:`singscan.classify.reach.MAX_ROWS`
#: starts; this bounds the memory of the requests: ~300 starts × 6 targets each).
BATCH_POINTS = 128


def classify_many(
    robot: Robot,
    points: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]],
    generic_rank: int,
    probe: ProbeSettings = ProbeSettings(),
) -> list[Classification]:
    """:func:`classify` for many configurations, their probes solved together.

    Each result is exactly what :func:`classify` gives for that configuration
    alone (the probe's rows never interact); batching only saves the per-call
    cost of many small searches.  A verdict is a pure function of the robot,
    the point and the settings, so verdicts found by an earlier run are read
    from the on-disk cache (:func:`recall`) instead of probed again.

    Args:
        robot: the robot.
        points: ``(q, U, Vt, rank, s)`` per configuration, as the arguments of
            :func:`classify` (``s``: the singular values of the same SVD).
        generic_rank: the robot's generic rank.
        probe: reachability probe settings.

    Returns:
        One :class:`Classification` per point, in order.
    """
    known, keys = recall(robot, points, generic_rank, probe)
    todo = [i for i, c in enumerate(known) if c is None]
    fresh = probe_many(robot, [points[i] for i in todo], generic_rank, probe)
    remember([keys[i] for i in todo], fresh)
    for i, c in zip(todo, fresh):
        known[i] = c
    return known  # type: ignore[return-value]


def probe_many(
    robot: Robot,
    points: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]],
    generic_rank: int,
    probe: ProbeSettings = ProbeSettings(),
) -> list[Classification]:
    """:func:`classify_many` without the cache: every singular point is probed."""
    out: list[Classification] = []
    for lo in range(0, len(points), BATCH_POINTS):
        batch = points[lo : lo + BATCH_POINTS]
        pending = [
            None
            if rank >= generic_rank
            else _prepare(robot, q, U, Vt, rank, generic_rank, probe, s)
            for q, U, Vt, rank, s in batch
        ]
        requests = [r for p in pending if p is not None for r in p.requests]
        attempts = search_many(robot, requests, probe) if requests else []
        at = 0
        for p in pending:
            if p is None:
                out.append(_regular(robot))
                continue
            out.append(_conclude(robot, p, attempts[at : at + len(p.requests)], probe))
            at += len(p.requests)
    return out


#: The on-disk cache's name for verdicts (``singscan._util.cache``).
VERDICTS = "verdict"


def _verdict_keys(
    robot: Robot,
    points: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]],
    generic_rank: int,
    probe: ProbeSettings,
) -> list[bytes | None]:
    """The cache key of each singular point's verdict (``None``: not cached).

    A key holds everything the verdict depends on: the SHA-256 of the pickled
    robot (its whole model, frame, task, scales and limits), the generic rank,
    the probe settings and the digest of singscan's sources
    (``singscan._util.cache.source_digest``, so an edited probe never reads a
    verdict of the old code), then the point's ``q``, SVD factors, rank and σ
    (their exact bits).  Regular points are
    not cached (their verdict costs nothing).
    """
    import hashlib
    import pickle

    from singscan._util.cache import directory, source_digest

    if directory() is None or not any(p[3] < generic_rank for p in points):
        return [None] * len(points)
    try:
        whole = pickle.dumps((source_digest(), robot, int(generic_rank), probe))
    except Exception:  # a robot that refuses to be serialised: no cache
        return [None] * len(points)
    # The digest of the robot and settings, not their ~20 kB: each entry keeps its key.
    head = hashlib.sha256(whole).digest()
    keys: list[bytes | None] = []
    for q, U, Vt, rank, s in points:
        if rank >= generic_rank:
            keys.append(None)
            continue
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (q, U, Vt, s)]
        body = b"".join(repr(a.shape).encode() + a.tobytes() for a in arrays)
        keys.append(head + b"\0" + repr(int(rank)).encode() + b"\0" + body)
    return keys


def recall(
    robot: Robot,
    points: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray]],
    generic_rank: int,
    probe: ProbeSettings,
) -> tuple[list[Classification | None], list[bytes | None]]:
    """The verdicts of ``points`` known already: regular points, and singular
    ones an earlier run classified (the on-disk cache).

    Returns:
        ``(verdicts, keys)``: per point its :class:`Classification` or ``None``
        (to be probed), and its cache key for :func:`remember` (``None``: not kept).
    """
    from singscan._util.cache import load

    keys = _verdict_keys(robot, points, generic_rank, probe)
    known: list[Classification | None] = []
    for (_, _, _, rank, _), key in zip(points, keys):
        if rank >= generic_rank:
            known.append(_regular(robot))
            continue
        value = load(VERDICTS, key) if key is not None else None
        known.append(value if isinstance(value, Classification) else None)
    return known, keys


def remember(keys: Sequence[bytes | None], verdicts: Sequence[Classification]) -> None:
    """Keep each verdict under its key (from :func:`recall`) for later runs."""
    from singscan._util.cache import store

    for key, verdict in zip(keys, verdicts):
        if key is not None and verdict.kind != "regular":
            store(VERDICTS, key, verdict)


def classify(
    robot: Robot,
    q: np.ndarray,
    U: np.ndarray,
    Vt: np.ndarray,
    rank: int,
    generic_rank: int,
    probe: ProbeSettings = ProbeSettings(),
    *,
    s: np.ndarray | None = None,
) -> Classification:
    """Classify ``q`` given the SVD ``J = U Σ Vᵀ`` of its unit-free task Jacobian.

    Args:
        robot: the robot.
        q: configuration ``(n,)`` (rad / m).
        U, Vt: SVD factors of ``robot.jacobian(q)``.
        rank: numerical rank of that Jacobian; generic_rank: the robot's.
        probe: reachability probe settings.
        s: the singular values of that SVD (the probe's displacement is sized
            from ``σ_rank``); default: computed again from ``robot.jacobian(q)``.

    Returns:
        The :class:`Classification`, with its evidence.
    """
    if s is None:
        s = np.linalg.svd(robot.jacobian(q), compute_uv=False)
    return classify_many(robot, [(q, U, Vt, rank, s)], generic_rank, probe)[0]
