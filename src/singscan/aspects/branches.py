"""IK branches per aspect and the cuspidality verdict.

For each sampled pose (the pose of a random configuration) the many-start
solver of :mod:`.ik` finds IK solutions; each is joined by a certified walk
(:mod:`.joins`) to a sample of a counted aspect with the same proven label.
An arm is **cuspidal** when one aspect holds two solutions of one pose: the
witness is the pose, the two solutions and the chain of certified segments
between them (solution → samples → solution), so that verdict is proven.
"Not cuspidal" rests on the poses tried, the solutions found and their
spread over the aspects; it is evidence, not proof (a solution the starts did
not reach, or a pose not tried, could hold a pair).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from singscan.aspects.domain import Domain
from singscan.aspects.factors import Separators
from singscan.aspects.graph import LONG_STEPS, JoinGraph, query, tree
from singscan.aspects.ik import pose_of, solve
from singscan.aspects.regular import measure
from singscan.aspects.result import Branches, Witness
from singscan.model.robot import Robot

if TYPE_CHECKING:
    from singscan.aspects.settings import AspectSettings

#: Samples of the same label a solution tries to join, nearest first.
CANDIDATES = 16
#: Escape steps (:meth:`~.graph.JoinGraph.escape`) a solution may take before giving up.
ESCAPES = 3


def locate(
    robot: Robot,
    domain: Domain,
    graph: JoinGraph,
    comp: np.ndarray,
    labels: np.ndarray,
    seps: Separators,
    rg: int,
    settings: AspectSettings,
    x: np.ndarray,
) -> tuple[int, int]:
    """The aspect of the unit-free point ``x`` (-1 if no certified walk reached one).

    Returns:
        ``(aspect, node)``: the aspect index and ``x``'s node in the join graph (-1 if singular).
    """
    m = measure(robot, domain, x[None, :], rg, settings.tol, settings.backend)
    if m.radius[0] <= 0:
        return -1, -1
    lab = seps.labels(domain, x[None, :], m.det)[0]
    same = np.nonzero((comp >= 0) & np.all(labels == lab[None, :], axis=1))[0]
    if same.shape[0] == 0:
        return -1, -1
    node = graph.add_point(x, float(m.radius[0]))
    start, t = node, tree(domain, graph.X[same])
    for _ in range(ESCAPES + 1):
        _, nn = query(domain, t, graph.X[start][None, :], CANDIDATES)
        cand = same[np.unique(nn[0])]
        pairs = np.stack([np.full(cand.shape[0], start), cand], axis=1)
        joined = graph.run(
            robot, domain, pairs, rg, settings.tol, settings.backend, True, LONG_STEPS
        )
        hit = cand[joined]
        if hit.shape[0]:
            return int(comp[hit[0]]), node
        # Near a wall every segment to a neighbour may run along it: step away first.
        moved = graph.escape(robot, domain, np.array([start]), rg, settings.tol, settings.backend)
        if moved.shape[0] == 0:
            break
        start = int(moved[0])
    return -1, node


def map_branches(
    robot: Robot,
    domain: Domain,
    graph: JoinGraph,
    comp: np.ndarray,
    labels: np.ndarray,
    seps: Separators,
    rg: int,
    settings: AspectSettings,
    rng: np.random.Generator,
) -> Branches:
    """IK solutions of ``settings.poses`` poses, their aspects, and the verdict.

    Args:
        robot, domain, rg: the robot, its joint domain and generic rank.
        graph: the join graph of the aspect search (solutions are added to it).
        comp: ``(N,)`` the aspect of each sample (-1: none).
        labels: ``(N, k)`` the samples' proven labels; seps: their separators.
        settings: the :class:`~singscan.aspects.scan.AspectSettings`.
        rng: the random generator.

    Returns:
        The :class:`~singscan.aspects.result.Branches`.
    """
    count = int(comp.max()) + 1
    per_aspect = np.zeros(count, dtype=np.int64)
    found, unassigned, most = [], 0, 0
    witness: Witness | None = None
    for _ in range(settings.poses):
        pose = pose_of(robot, domain, domain.sample(rng, 1)[0])
        sols = solve(robot, domain, pose, domain.sample(rng, settings.starts))
        found.append(int(sols.shape[0]))
        where: dict[int, list[int]] = {}
        for x in sols:
            a, node = locate(robot, domain, graph, comp, labels, seps, rg, settings, x)
            if a < 0:
                unassigned += 1
                continue
            per_aspect[a] += 1
            where.setdefault(a, []).append(node)
        for a, nodes in where.items():
            most = max(most, len(nodes))
            if len(nodes) >= 2 and witness is None:
                chain = graph.path(nodes[0], nodes[1])
                if chain:
                    witness = Witness(
                        position=pose.position,
                        rotation=pose.rotation,
                        aspect=a,
                        solutions=(domain.to_q(graph.X[nodes[0]]), domain.to_q(graph.X[nodes[1]])),
                        path=tuple(domain.to_q(graph.X[i]) for i in chain),
                    )
    total = sum(found)
    if witness is not None:
        verdict, certain = "cuspidal", True
        rests = "a witness: two IK solutions of one pose joined by certified segments"
    elif total and unassigned == 0 and most <= 1:
        verdict, certain = "not cuspidal", False
        rests = (
            f"{settings.poses} poses, {total} IK solutions from {settings.starts} starts each: "
            "no two solutions of one pose in one aspect (evidence, not proof)"
        )
    else:
        verdict, certain = "undecided", False
        rests = (
            f"{unassigned} of {total} IK solutions could not be joined to a counted aspect"
            if unassigned
            else "two solutions of one pose share an aspect but no certified chain links them"
            if most > 1
            else "no IK solution found"
        )
    return Branches(
        poses=settings.poses,
        starts=settings.starts,
        solutions=tuple(found),
        per_aspect=tuple(int(v) for v in per_aspect),
        unassigned=unassigned,
        max_in_one_aspect=most,
        verdict=verdict,
        certain=certain,
        witness=witness,
        rests_on=rests,
    )
