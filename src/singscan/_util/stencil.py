"""The central-difference Hessian: one stencil for every second derivative singscan takes.

For a function ``f`` of ``q`` and ``d`` step vectors ``s_a = h·e_a`` (``e_a``
unit-free directions scaled to joint units), with ``h`` the unit-free step,

    ∂²f/∂a² ≈ (f(q + s_a) + f(q − s_a) − 2 f(q)) / h²
    ∂²f/∂a∂b ≈ (f(q + s_a + s_b) − f(q + s_a − s_b) − f(q − s_a + s_b) + f(q − s_a − s_b)) / (4h²)

(error O(h²)), from ``1 + 2d + 4·d(d−1)/2`` points.  :mod:`singscan.singular_set.normal_space`
takes it of ``σ_{r_g}²`` along the joint axes (many points at once),
:mod:`singscan.classify.secondorder` of the task error along the null space.  The points
are formed as ``(q + first) + second``, in one fixed order, so a Hessian is the
same, bit for bit, whichever caller or batch it is taken in.

Where a Hessian only steers a step (the second-order refinement step of
:mod:`singscan.singular_set.refinement`), the forward stencil is cheaper:

    ∂²f/∂a∂b ≈ (f(q + s_a + s_b) − f(q + s_a) − f(q + s_b) + f(q)) / h²    (a ≤ b)
    ∂f/∂a ≈ (f(q + s_a) − f(q)) / h − (h/2) ∂²f/∂a²

(error O(h)), from ``1 + d + d(d+1)/2`` points (36 for 7 joints, against 99).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Signs of the four corner points of each pair (a, b), in stencil order.
_CORNERS = ((1, 1), (1, -1), (-1, 1), (-1, -1))


@dataclass(frozen=True)
class Stencil:
    """The difference points of a central Hessian along ``d`` step vectors.

    Attributes:
        single: ``(2d, n)`` offsets ``+s_0, −s_0, +s_1, −s_1, …``.
        first, second: ``(4p, n)`` offsets of the pair points ``(q + first) + second``
            (``±s_a`` then ``±s_b`` for every pair a < b, corners in the order
            ``++, +−, −+, −−``).
        pairs: the ``p = d(d−1)/2`` pairs (a, b), a < b.
        h: the unit-free step (the Hessian divides by ``h²``).
    """

    single: np.ndarray
    first: np.ndarray
    second: np.ndarray
    pairs: tuple[tuple[int, int], ...]
    h: float

    @property
    def size(self) -> int:
        """Points per configuration: ``1 + 2d + 4p``."""
        return 1 + len(self.single) + len(self.first)


def stencil(steps: np.ndarray, h: float) -> Stencil:
    """The stencil of the step vectors ``steps`` (rows, ``(d, n)``, each ``h`` times a
    unit-free direction in joint units) and unit-free step ``h``."""
    steps = np.asarray(steps, dtype=float)
    d, n = steps.shape
    pairs = tuple((a, b) for a in range(d) for b in range(a + 1, d))
    single = np.array([sgn * steps[a] for a in range(d) for sgn in (1, -1)]).reshape(2 * d, n)
    first = np.array([sa * steps[a] for a, _ in pairs for sa, _ in _CORNERS]).reshape(-1, n)
    second = np.array([sb * steps[b] for _, b in pairs for _, sb in _CORNERS]).reshape(-1, n)
    return Stencil(single, first, second, pairs, float(h))


def points(st: Stencil, Q: np.ndarray) -> np.ndarray:
    """``(P, size, n)`` difference points of configurations ``Q`` ``(P, n)``:
    ``q``, then ``q + single``, then ``(q + first) + second``."""
    Q = np.asarray(Q, dtype=float)
    return np.concatenate(
        [
            Q[:, None, :],
            Q[:, None, :] + st.single[None],
            (Q[:, None, :] + st.first[None]) + st.second[None],
        ],
        axis=1,
    )


def hessians(st: Stencil, f: np.ndarray) -> np.ndarray:
    """Central-difference Hessians from the values at the :func:`points`.

    Args:
        st: the stencil.
        f: ``(P, size, *shape)`` values of ``f`` (a scalar or an array per point).

    Returns:
        ``(P, d, d, *shape)``, symmetric in the two ``d`` axes.
    """
    f = np.asarray(f, dtype=float)
    P, d, h = f.shape[0], len(st.single) // 2, st.h
    H = np.zeros((P, d, d, *f.shape[2:]))
    idx = np.arange(d)
    H[:, idx, idx] = (f[:, 1 + 2 * idx] + f[:, 2 + 2 * idx] - 2 * f[:, :1]) / h**2
    if st.pairs:
        quad = f[:, 1 + 2 * d :].reshape(P, len(st.pairs), 4, *f.shape[2:])
        a, b, c, e = quad[:, :, 0], quad[:, :, 1], quad[:, :, 2], quad[:, :, 3]
        off = (a - b - c + e) / (4 * h * h)
        i, j = np.array(st.pairs).T
        H[:, i, j] = off
        H[:, j, i] = off
    return H


def forward_offsets(steps: np.ndarray) -> np.ndarray:
    """Offsets of the forward stencil: ``0``, ``s_a``, then ``s_a + s_b`` for every
    ``a ≤ b`` (``np.triu_indices`` order); ``steps`` as in :func:`stencil`.

    Returns:
        ``(1 + d + d(d+1)/2, n)`` offsets to add to a configuration.
    """
    steps = np.asarray(steps, dtype=float)
    a, b = np.triu_indices(len(steps))
    return np.concatenate([np.zeros((1, steps.shape[1])), steps, steps[a] + steps[b]])


def forward_derivatives(f: np.ndarray, d: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Gradients and Hessians from the values at :func:`forward_offsets` points.

    Args:
        f: ``(P, 1 + d + d(d+1)/2)`` values of a scalar ``f``.
        d: the number of step vectors; h: the unit-free step.

    Returns:
        ``(P, d)`` gradients and ``(P, d, d)`` symmetric Hessians.
    """
    f = np.asarray(f, dtype=float)
    a, b = np.triu_indices(d)
    f0, f1, f2 = f[:, :1], f[:, 1 : 1 + d], f[:, 1 + d :]
    H = np.zeros((len(f), d, d))
    H[:, a, b] = (f2 - f1[:, a] - f1[:, b] + f0) / h**2
    H[:, b, a] = H[:, a, b]
    grad = (f1 - f0) / h - 0.5 * h * np.einsum("pkk->pk", H)
    return grad, H
