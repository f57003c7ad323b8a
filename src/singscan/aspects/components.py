"""Union-find over samples: the connected components of the certified-join graph."""

from __future__ import annotations

import numpy as np


class UnionFind:
    """Disjoint sets over ``0..n-1`` with path halving and union by size.

    Mutable by design (it is the accumulator of the join search); the result
    values that leave :mod:`singscan.aspects` are frozen.
    """

    def __init__(self, n: int) -> None:
        self.parent = np.arange(n, dtype=np.int64)
        self.size = np.ones(n, dtype=np.int64)

    def grow(self, n: int) -> None:
        """Add singleton sets up to ``n`` elements."""
        old = self.parent.shape[0]
        if n > old:
            self.parent = np.concatenate([self.parent, np.arange(old, n, dtype=np.int64)])
            self.size = np.concatenate([self.size, np.ones(n - old, dtype=np.int64)])

    def find(self, i: int) -> int:
        """The representative of ``i``'s set."""
        p = self.parent
        while p[i] != i:
            p[i] = p[p[i]]
            i = int(p[i])
        return i

    def union(self, i: int, j: int) -> bool:
        """Merge the sets of ``i`` and ``j``; whether they were apart."""
        a, b = self.find(i), self.find(j)
        if a == b:
            return False
        if self.size[a] < self.size[b]:
            a, b = b, a
        self.parent[b] = a
        self.size[a] += self.size[b]
        return True

    def roots(self) -> np.ndarray:
        """``(n,)`` the representative of every element."""
        return np.array([self.find(i) for i in range(self.parent.shape[0])], dtype=np.int64)

    def labels(self) -> tuple[np.ndarray, np.ndarray]:
        """Component labels ``0..k-1`` ordered by decreasing size, and the sizes."""
        roots = self.roots()
        uniq, inv, counts = np.unique(roots, return_inverse=True, return_counts=True)
        order = np.argsort(-counts, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(order.shape[0])
        return rank[inv], counts[order]
