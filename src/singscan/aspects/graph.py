"""The neighbour graph of the samples and the certified joins along its edges.

Candidate joins are the ``k`` nearest neighbours of each regular sample among
the samples of the same label (:mod:`.factors`: a different label proves a
different aspect, so no walk is tried).  Distances are Euclidean on the torus
of circle joints: a ``cKDTree`` with periodic ``boxsize`` on circle joints and
a box twice the range on intervals (so that no distance wraps there).  Edges
are walked cheapest first (length over the sum of the end radii), and only
between samples not joined yet, so the union-find sees a spanning forest.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from singscan.aspects.components import UnionFind
from singscan.aspects.domain import Domain
from singscan.aspects.joins import MAX_STEPS, walk
from singscan.model.robot import Robot

#: Edges walked per batch.
BATCH = 1024
#: Steps a walk from a fragment (or an IK solution) may take: few walks, long ones.
LONG_STEPS = 12000
#: Lengths (rad) an escape step from a point near the singular set may take.
ESCAPES = (0.02, 0.05, 0.1, 0.2, 0.4)


def tree(domain: Domain, X: np.ndarray) -> cKDTree:
    """A k-d tree of unit-free points with the torus metric on circle joints."""
    span = domain.upper - domain.lower
    box = np.where(domain.circle, span, 2.0 * span + 1.0)
    Y = np.mod(X - domain.lower, box)
    return cKDTree(np.minimum(Y, np.nextafter(box, 0)), boxsize=box)


def query(domain: Domain, t: cKDTree, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Distances and indices of the ``k`` nearest tree points of each row of ``X``."""
    span = domain.upper - domain.lower
    box = np.where(domain.circle, span, 2.0 * span + 1.0)
    Y = np.minimum(np.mod(X - domain.lower, box), np.nextafter(box, 0))
    d, i = t.query(Y, k=min(k, t.n))
    return np.atleast_2d(d).reshape(X.shape[0], -1), np.atleast_2d(i).reshape(X.shape[0], -1)


@dataclass
class JoinGraph:
    """The accumulator of the join search: union-find, certified edges, tries.

    Mutable while the search runs (:func:`singscan.aspects.scan.find_aspects`
    owns it); its figures are copied into frozen results.
    """

    X: np.ndarray
    radius: np.ndarray
    uf: UnionFind
    edges: dict[int, list[int]] = field(default_factory=dict)
    tried: set[tuple[int, int]] = field(default_factory=set)
    walks: int = 0
    certified: int = 0
    evaluations: int = 0

    def add_point(self, x: np.ndarray, r: float) -> int:
        """Append one point (an IK solution) and return its index."""
        self.X = np.vstack([self.X, x[None, :]])
        self.radius = np.append(self.radius, r)
        self.uf.grow(self.X.shape[0])
        return self.X.shape[0] - 1

    def run(
        self,
        robot: Robot,
        domain: Domain,
        pairs: np.ndarray,
        rg: int,
        tol: float,
        backend: str | None,
        first_only: bool = False,
        max_steps: int = MAX_STEPS,
    ) -> np.ndarray:
        """Walk the candidate ``(P, 2)`` pairs (cheapest first), union the certified ones.

        Args:
            robot, domain, rg, tol, backend: as in :func:`.joins.walk`.
            pairs: candidate index pairs.
            first_only: stop at the first certified pair (mapping one point).
            max_steps: steps after which a walk fails.

        Returns:
            ``(P,)`` whether each pair ended joined (walked now or already joined).
        """
        joined = np.zeros(pairs.shape[0], dtype=bool)
        if pairs.shape[0] == 0:
            return joined
        d = np.linalg.norm(domain.delta(self.X[pairs[:, 0]], self.X[pairs[:, 1]]), axis=1)
        cost = d / np.maximum(self.radius[pairs[:, 0]] + self.radius[pairs[:, 1]], 1e-300)
        order = np.argsort(cost, kind="stable")
        batch = 64 if first_only else BATCH
        queue = [int(e) for e in order]
        while queue:
            # A pair whose two components another pair of the batch already tries
            # waits for the next round: tried again only if that one failed.
            deferred: list[int] = []
            for s in range(0, len(queue), batch):
                todo = self._batch(pairs, queue[s : s + batch], joined, deferred)
                if not todo:
                    continue
                t = np.array(todo)
                a, b = pairs[t, 0], pairs[t, 1]
                flip = self.radius[a] > self.radius[b]  # walk out from the end nearer the wall
                a, b = np.where(flip, b, a), np.where(flip, a, b)
                ok, steps = walk(
                    robot,
                    domain,
                    self.X[a],
                    self.radius[a],
                    self.X[b],
                    self.radius[b],
                    rg,
                    tol,
                    backend,
                    max_steps,
                )
                self.walks += t.shape[0]
                self.certified += int(ok.sum())
                self.evaluations += int(steps.sum())
                for e, i, j in zip(t[ok], a[ok], b[ok]):
                    self.uf.union(int(i), int(j))
                    self.edges.setdefault(int(i), []).append(int(j))
                    self.edges.setdefault(int(j), []).append(int(i))
                    joined[e] = True
                if first_only and ok.any():
                    deferred = []
                    break
            queue = deferred
        for e in range(pairs.shape[0]):
            joined[e] = joined[e] or self.uf.find(int(pairs[e, 0])) == self.uf.find(
                int(pairs[e, 1])
            )
        return joined

    def _batch(
        self, pairs: np.ndarray, sel: list[int], joined: np.ndarray, deferred: list[int]
    ) -> list[int]:
        """The pairs of ``sel`` to walk now: one per pair of components, none tried before."""
        todo, seen = [], set()
        for e in sel:
            a, b = int(pairs[e, 0]), int(pairs[e, 1])
            ra, rb = self.uf.find(a), self.uf.find(b)
            key, roots = (min(a, b), max(a, b)), (min(ra, rb), max(ra, rb))
            if ra == rb:
                joined[e] = True
            elif key in self.tried:
                continue
            elif roots in seen:
                deferred.append(e)
            else:
                seen.add(roots)
                self.tried.add(key)
                todo.append(e)
        return todo

    def escape(
        self,
        robot: Robot,
        domain: Domain,
        nodes: np.ndarray,
        rg: int,
        tol: float,
        backend: str | None,
    ) -> np.ndarray:
        """Certified steps away from the singular set: a new node up to ``max(ESCAPES)`` rad from
        each of ``nodes`` along the gradient of σ_{r_g}, joined to it when the walk
        certifies the segment.  A point near a wall has a small radius, and a segment
        from it to a neighbour that runs along the wall takes thousands of steps;
        one leaving the wall first takes tens.

        Returns:
            The new nodes, one per node of ``nodes`` whose escape walk succeeded.
        """
        from singscan.aspects.regular import measure

        nodes = np.asarray(nodes, dtype=np.int64)
        if nodes.shape[0] == 0:
            return nodes
        n = domain.n
        X0 = self.X[nodes]
        h = np.minimum(0.5 * self.radius[nodes], 1e-4)[:, None, None] * np.eye(n)[None]
        P = (X0[:, None, :] + h).reshape(-1, n)
        s0 = measure(robot, domain, X0, rg, tol, backend, with_det=False).sigma_min
        sp = measure(robot, domain, P, rg, tol, backend, with_det=False).sigma_min
        g = (sp.reshape(-1, n) - s0[:, None]) / np.diagonal(h, axis1=1, axis2=2)
        norm = np.linalg.norm(g, axis=1)
        good = np.isfinite(norm) & (norm > 0)
        u = g[good] / norm[good, None]
        # The radius along the gradient may rise and fall again (another singular
        # value takes over): the target is the length of the largest radius.
        tries = [X0[good] + length * u for length in ESCAPES]
        tries = [np.where(domain.circle, Y, np.clip(Y, domain.lower, domain.upper)) for Y in tries]
        radii = [measure(robot, domain, Y, rg, tol, backend, with_det=False).radius for Y in tries]
        best = np.argmax(np.stack(radii), axis=0)
        rows = np.arange(best.shape[0])
        Y = np.stack(tries)[best, rows]
        rY = np.stack(radii)[best, rows]
        src = nodes[good]
        ok, steps = walk(robot, domain, self.X[src], self.radius[src], Y, rY, rg, tol, backend)
        self.walks += int(ok.shape[0])
        self.certified += int(ok.sum())
        self.evaluations += int(steps.sum())
        new = []
        for i, y, r in zip(src[ok], Y[ok], rY[ok]):
            k = self.add_point(y, float(r))
            self.uf.union(int(i), k)
            self.edges.setdefault(int(i), []).append(k)
            self.edges.setdefault(k, []).append(int(i))
            new.append(k)
        return np.array(new, dtype=np.int64)

    def path(self, a: int, b: int) -> list[int]:
        """The sample indices of a chain of certified segments from ``a`` to ``b`` (BFS)."""
        prev = {a: a}
        queue = deque([a])
        while queue:
            u = queue.popleft()
            if u == b:
                break
            for v in self.edges.get(u, []):
                if v not in prev:
                    prev[v] = u
                    queue.append(v)
        if b not in prev:
            return []
        chain = [b]
        while chain[-1] != a:
            chain.append(prev[chain[-1]])
        return chain[::-1]
