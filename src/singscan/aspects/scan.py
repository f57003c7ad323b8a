"""``find_aspects``: sample the regular set, join by certified walks, count, map IK branches.

The pipeline (one way): the joint domain (:mod:`.domain`) → the proven
separators (:mod:`.factors`) → samples and their radii (:mod:`.regular`) →
certified joins over the neighbour graph (:mod:`.graph`, :mod:`.joins`) in
stages of growing sample count → components (:mod:`.components`) → aspects →
IK branches and the cuspidality verdict (:mod:`.branches`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict

import numpy as np

from singscan.aspects.adjacency import bounds
from singscan.aspects.branches import locate, map_branches
from singscan.aspects.components import UnionFind
from singscan.aspects.domain import Domain, joint_domain
from singscan.aspects.factors import Separators, find_separators
from singscan.aspects.graph import LONG_STEPS, JoinGraph, query, tree
from singscan.aspects.regular import measure
from singscan.aspects.result import Aspect, AspectsResult, Evidence
from singscan.aspects.settings import AspectSettings
from singscan.classify.analysis import generic_rank
from singscan.kernels import jacobians, prepare
from singscan.model.robot import Robot

#: Stages of the search, as shares of the samples (the count after each is the history).
STAGES = (0.25, 0.5, 1.0)
#: Candidate joins of a sample left in a small component after a stage.
FRAGMENT_NEIGHBOURS = 8


def _stage_edges(
    domain: Domain, X: np.ndarray, labels: np.ndarray, idx: np.ndarray, k: int
) -> np.ndarray:
    """Nearest-neighbour pairs among the samples ``idx``, within each label group."""
    pairs = []
    keys = [tuple(r) for r in labels[idx]]
    groups: dict[tuple[int, ...], list[int]] = {}
    for i, key in zip(idx, keys):
        groups.setdefault(key, []).append(int(i))
    for members in groups.values():
        g = np.array(members)
        if g.shape[0] < 2:
            continue
        _, nn = query(domain, tree(domain, X[g]), X[g], k + 1)
        a = np.repeat(g, nn.shape[1])
        b = g[nn.ravel()]
        keep = a < b
        pairs.append(np.stack([a[keep], b[keep]], axis=1))
    return np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=np.int64)


def _fragments(
    robot: Robot,
    domain: Domain,
    graph: JoinGraph,
    labels: np.ndarray,
    idx: np.ndarray,
    rg: int,
    s: AspectSettings,
) -> None:
    """Join the samples left in small components: each escapes the singular set
    (:meth:`JoinGraph.escape`), then tries its ``FRAGMENT_NEIGHBOURS`` nearest
    samples of the same label in other components, from the escape node."""
    roots = np.array([graph.uf.find(int(i)) for i in idx])
    uniq, counts = np.unique(roots, return_counts=True)
    small = set(uniq[counts < max(2.0, s.min_share * idx.shape[0])].tolist())
    lonely = np.array([i for i, root in zip(idx, roots) if int(root) in small], dtype=np.int64)
    if lonely.shape[0] == 0:
        return
    escaped = graph.escape(robot, domain, lonely, rg, s.tol, s.backend)
    pairs = []
    for i in np.concatenate([lonely, escaped]):
        root = graph.uf.find(int(i))
        lab = labels[i] if i < labels.shape[0] else labels[_origin(graph, int(i))]
        same = idx[np.all(labels[idx] == lab[None, :], axis=1) & (roots != root)]
        if same.shape[0] == 0:
            continue
        _, nn = query(domain, tree(domain, graph.X[same]), graph.X[i][None, :], FRAGMENT_NEIGHBOURS)
        pairs += [(int(i), int(j)) for j in same[np.unique(nn[0])]]
    pairs_a = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    graph.run(robot, domain, pairs_a, rg, s.tol, s.backend, max_steps=LONG_STEPS)


def _origin(graph: JoinGraph, k: int) -> int:
    """The sample an escape node was made from (its first certified neighbour)."""
    return graph.edges[k][0]


def _note(robot: Robot, rg: int, square: bool) -> str:
    if square:
        return "square Jacobian: det J changes sign across every crossing of the singular set"
    if robot.n > robot.m and rg == robot.m:
        return (
            f"redundant ({robot.n} joints, {robot.m} task rows): the rank-deficient set has "
            f"codimension {robot.n - robot.m + 1} for generic geometry and then cuts nothing; "
            "special geometries (a 7-DOF SRS arm's straight elbow) have codimension-1 sets, "
            "which the certified joins see as walls; no cuspidality verdict (the IK solutions "
            "of a pose form self-motion manifolds, not finitely many postures)"
        )
    return f"J is {robot.m}x{robot.n} with generic rank {rg}: no det J, no proven lower bound"


def find_aspects(
    robot: Robot, settings: AspectSettings | None = None, points: np.ndarray | None = None
) -> AspectsResult:
    """Count and describe the aspects of ``robot`` within its joint limits.

    Args:
        robot: the robot (its task rows, frame and moving joints).
        settings: the :class:`AspectSettings` (defaults when omitted).
        points: ``(P, n)`` configurations (rad / m) whose aspect to find
            (:attr:`AspectsResult.located`).

    Returns:
        The :class:`~singscan.aspects.result.AspectsResult`.
    """
    s = settings or AspectSettings()
    t0 = time.perf_counter()
    rng = np.random.default_rng(s.seed)
    domain = joint_domain(robot)
    rg = generic_rank(robot, s.tol)
    prepare(robot, s.backend)  # numba (when installed) for the walks' many small batches
    square = robot.m == robot.n and rg == robot.n

    def det_of(X: np.ndarray) -> np.ndarray:
        # det J̃ alone (measure's det, without the radii the separators do not need).
        return np.linalg.det(jacobians(robot, np.atleast_2d(X) * domain.scale, s.backend)[0])

    seps = find_separators(robot, domain, det_of if square else None, rng)
    names = seps.names(robot, domain)
    X = domain.sample(rng, s.samples)
    M = measure(robot, domain, X, rg, s.tol, s.backend)
    det = M.det if square else None
    labels = seps.labels(domain, X, det)
    regular = M.radius > 0
    graph = JoinGraph(X, M.radius.copy(), UnionFind(s.samples))
    history = []
    done = 0
    for share in STAGES:
        upto = max(2, int(round(share * s.samples)))
        idx = np.nonzero(regular[:upto])[0]
        pairs = _stage_edges(domain, X, labels, idx, s.neighbours)
        if done:  # pairs among earlier samples were tried in earlier stages
            pairs = pairs[(pairs[:, 0] >= done) | (pairs[:, 1] >= done)]
        graph.run(robot, domain, pairs, rg, s.tol, s.backend)
        _fragments(robot, domain, graph, labels, idx, rg, s)
        roots = {graph.uf.find(int(i)) for i in idx}
        lb = len({tuple(r) for r in labels[idx]})
        history.append((upto, len(roots), lb))
        done = upto
    aspects, comp = _aspects(
        robot, domain, graph, regular, labels, names, det, s, seps, det_of if square else None, rg
    )
    n_reg = int(regular.sum())
    lower = len({tuple(r) for r in labels[regular]})
    minor = history[-1][1] - len(aspects)
    certain = (
        history[-1][1] == lower
        and len(aspects) == lower
        and all(h[1] == lower for h in history[1:])
    )
    evidence = Evidence(
        samples=s.samples,
        regular=n_reg,
        walks=graph.walks,
        certified=graph.certified,
        evaluations=graph.evaluations,
        components=history[-1][1],
        minor=minor,
        unassigned=int(np.sum(regular & (comp < 0))),
        history=tuple(history),
        lower_bound=lower,
        separators=tuple(names),
    )
    located = tuple(
        locate(robot, domain, graph, comp, labels, seps, rg, s, domain.to_x(q))[0]
        for q in (np.zeros((0, robot.n)) if points is None else np.atleast_2d(points))
    )
    branches = (
        map_branches(robot, domain, graph, comp, labels, seps, rg, s, rng)
        # Finitely many IK solutions only when rank = joints: a redundant arm's solutions
        # of one pose form self-motion manifolds, and "two in one aspect" means nothing.
        if s.poses > 0 and aspects and rg == robot.n
        else None
    )
    return AspectsResult(
        robot=robot.summary(),
        domain=tuple(domain.describe()),
        generic_rank=rg,
        square=square,
        count=max(len(aspects), lower),
        certain=bool(certain),
        note=_note(robot, rg, square),
        aspects=tuple(aspects),
        evidence=evidence,
        branches=branches,
        located=located,
        settings={k: v for k, v in asdict(s).items()},
        elapsed=time.perf_counter() - t0,
        samples=domain.to_q(X),
        sample_aspect=comp,
    )


def _aspects(
    robot: Robot,
    domain: Domain,
    graph: JoinGraph,
    regular: np.ndarray,
    labels: np.ndarray,
    names: list[str],
    det: np.ndarray | None,
    s: AspectSettings,
    seps: Separators,
    det_of,
    rg: int,
) -> tuple[list[Aspect], np.ndarray]:
    """The counted aspects and each sample's aspect (-1: singular or in a fragment)."""
    N = s.samples
    roots = graph.uf.roots()[:N]
    comp = np.full(N, -1, dtype=np.int64)
    reg = np.nonzero(regular)[0]
    uniq, counts = np.unique(roots[reg], return_counts=True)
    order = np.argsort(-counts, kind="stable")
    floor = max(2.0, s.min_share * reg.shape[0])
    kept = [int(uniq[o]) for o in order if counts[o] >= floor]
    index = {root: a for a, root in enumerate(kept)}
    for i in reg:
        comp[i] = index.get(int(roots[i]), -1)
    adjacent = bounds(
        robot,
        domain,
        graph.X[:N],
        labels,
        comp,
        names,
        seps,
        det_of,
        rg,
        s.tol,
        s.backend,
        s.neighbours,
    )
    out = []
    for a, _root in enumerate(kept):
        members = np.nonzero(comp == a)[0]
        best = members[int(np.argmax(graph.radius[members]))]
        frac = members.shape[0] / N
        b = adjacent.get(a, {})
        out.append(
            Aspect(
                index=a,
                samples=int(members.shape[0]),
                volume_fraction=float(frac),
                volume_stderr=float(math.sqrt(frac * (1 - frac) / N)),
                det_sign=(int(np.sign(det[best])) if det is not None else None),
                label={names[c]: int(labels[best, c]) for c in range(labels.shape[1])},
                representative=domain.to_q(graph.X[best]),
                representative_radius=float(graph.radius[best]),
                bounded_by=tuple(
                    (o, sep, c) for (o, sep), c in sorted(b.items(), key=lambda kv: -kv[1])
                ),
            )
        )
    return out, comp
