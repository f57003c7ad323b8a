"""The central-difference Hessian stencil against Hessians known in closed form."""

from __future__ import annotations

import numpy as np

from singscan._util.stencil import forward_derivatives, forward_offsets, hessians, points, stencil


def test_a_quadratic_form_along_arbitrary_directions():
    """f(q) = ½ qᵀAq + bᵀq: along u_a (steps s_a = h u_a) the Hessian is uᵀ A u,
    which central differences give exactly up to rounding."""
    rng = np.random.default_rng(4)
    n, d, h = 5, 3, 1e-3
    M = rng.standard_normal((n, n))
    A, b = M + M.T, rng.standard_normal(n)
    U = rng.standard_normal((d, n))
    st = stencil(h * U, h)
    Q = rng.standard_normal((4, n))
    pts = points(st, Q)
    assert pts.shape == (4, st.size, n) and st.size == 1 + 2 * d + 4 * 3
    f = 0.5 * np.einsum("pki,ij,pkj->pk", pts, A, pts) + pts @ b
    H = hessians(st, f)
    want = U @ A @ U.T
    scale = np.abs(f).max() / h**2
    for p in range(len(Q)):
        np.testing.assert_allclose(H[p], want, rtol=0, atol=1e-12 * scale)


def test_vector_values_and_second_order_accuracy():
    """f(q) = (sin q0 cos q1, q0² q1): the analytic Hessians, within O(h²)."""
    h = 1e-3
    st = stencil(h * np.eye(2), h)
    q = np.array([[0.7, -0.4]])
    pts = points(st, q)[0]
    f = np.stack([np.sin(pts[:, 0]) * np.cos(pts[:, 1]), pts[:, 0] ** 2 * pts[:, 1]], axis=1)
    H = hessians(st, f[None])[0]  # (2, 2, 2): d, d, value
    x, y = q[0]
    want0 = np.array(
        [
            [-np.sin(x) * np.cos(y), -np.cos(x) * np.sin(y)],
            [-np.cos(x) * np.sin(y), -np.sin(x) * np.cos(y)],
        ]
    )
    want1 = np.array([[2 * y, 2 * x], [2 * x, 0.0]])
    np.testing.assert_allclose(H[..., 0], want0, atol=1e-6)
    np.testing.assert_allclose(H[..., 1], want1, atol=1e-6)


def test_one_direction_has_no_pairs():
    st = stencil(np.array([[1e-4, 0.0]]), 1e-4)
    assert st.pairs == () and st.size == 3
    f = np.array([[1.0, 1.0 + 1e-8, 1.0 + 1e-8]])  # f = 1 + t²: second derivative 2
    np.testing.assert_allclose(hessians(st, f)[0], [[2.0]], rtol=1e-6)


def test_forward_stencil_is_exact_on_a_quadratic():
    """f(x) = ½ xᵀAx + bᵀx: the forward second difference along s_a, s_b is
    s_aᵀ A s_b exactly, and (f(q + s_a) − f(q))/h − (h/2)·H_aa is the directional
    derivative (A q + b)·s_a / h exactly (no third derivative), up to rounding."""
    rng = np.random.default_rng(4)
    n, h = 5, 1e-3
    M = rng.normal(size=(n, n))
    A, b = M @ M.T, rng.normal(size=n)
    dirs = rng.normal(size=(3, n))  # three directions in a 5-D space
    q = rng.normal(size=n)
    offsets = forward_offsets(h * dirs)
    assert offsets.shape == (1 + 3 + 6, n)
    x = q + offsets
    f = 0.5 * np.einsum("pi,ij,pj->p", x, A, x) + x @ b
    grad, H = forward_derivatives(f[None], 3, h)
    np.testing.assert_allclose(H[0], dirs @ A @ dirs.T, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(grad[0], dirs @ (A @ q + b), rtol=1e-6, atol=1e-6)
