"""Batched evaluation of many configurations: task Jacobians and their
singular-value measures, for sweeps and dense path checks.

``evaluate(robot, Q, generic_rank, tol, backend=None)`` is the one batched
entry point.  Its result agrees with the per-configuration definitions of
:mod:`singscan.measures.metrics` (σ within 1e-6 relative of LAPACK's SVD, or within
~1e-14·σ_1 where σ is that small; the same ranks, except a σ within that noise of the
rank threshold, which no SVD decides).

How it is fast: the kinematics of a serial chain are rewritten once per robot
(:mod:`~singscan.kernels.chain`), the singular values come from the Gram
matrix's eigenvalues, accepted only where their error bound certifies them
(:mod:`~singscan.kernels.screen`), with a full SVD for the rest
(:mod:`~singscan.kernels.reference`).  The modules, from the bottom up:

* :mod:`~singscan.kernels.backend` -- ``backend=`` and ``$SINGSCAN_BACKEND``;
* :mod:`~singscan.kernels.trig` -- vectorised sin/cos polynomials;
* :mod:`~singscan.kernels.folding` -- arithmetic that folds exact 0 and ±1;
* :mod:`~singscan.kernels.batch` -- :class:`Batch`, the result;
* :mod:`~singscan.kernels.reference` -- Pinocchio loop + SVD;
* :mod:`~singscan.kernels.chain` -- :class:`ChainKernel`, joint axes, its cache;
* :mod:`~singscan.kernels.screen` -- the Gram/Jacobi screen, :func:`fast_measures`;
* :mod:`~singscan.kernels.evaluation` -- kernel + screen + SVD per fast backend;
* :mod:`~singscan.kernels.compiled` -- the numba kernels (optional extra ``fast``).
"""

from __future__ import annotations

import numpy as np

from singscan.kernels.backend import (
    BACKENDS,
    NUMBA_MIN_SAMPLES,
    backend_for,
    numba_module,
    requested_backend,
    resolve_backend,
)
from singscan.kernels.batch import Batch
from singscan.kernels.chain import ChainKernel, UnsupportedChain, chain_kernel, unsupported_reason
from singscan.kernels.evaluation import evaluate_numba, evaluate_numpy
from singscan.kernels.reference import evaluate_reference, jacobians_pinocchio, measures
from singscan.kernels.screen import fast_measures
from singscan.model.robot import Robot

__all__ = [
    "BACKENDS",
    "NUMBA_MIN_SAMPLES",
    "Batch",
    "ChainKernel",
    "UnsupportedChain",
    "backend_for",
    "chain_kernel",
    "evaluate",
    "evaluate_reference",
    "fast_measures",
    "jacobians",
    "jacobians_from",
    "jacobians_pinocchio",
    "jacobian_source",
    "measures",
    "prepare",
    "resolve_backend",
    "row_jacobians",
    "singular_values",
    "stack_singular_values",
    "unsupported_reason",
]

#: Below this many configurations the numpy backend uses Pinocchio + SVD
#: (hundreds of small numpy calls cost more than a few Pinocchio calls).
NUMPY_MIN_BATCH = 96


def _kernel_for(robot: Robot, name: str, N: int) -> ChainKernel | None:
    """The chain kernel to use for ``N`` rows with backend ``name``, or ``None``
    for the reference (backend pinocchio, unsupported chain, small numpy batch)."""
    kernel = chain_kernel(robot) if name != "pinocchio" else None
    if kernel is None or (name == "numpy" and N < NUMPY_MIN_BATCH):
        return None
    return kernel


def jacobian_source(robot: Robot, backend: str | None, rows: int) -> str:
    """The backend :func:`jacobians` uses for a batch of ``rows`` configurations:
    ``numba``, ``numpy`` (the chain kernel) or ``pinocchio``.

    Passing it to :func:`jacobians_from` makes a batch of any size compute its
    rows exactly as a batch of ``rows`` would (each row of a kernel depends on
    its own configuration only), so that a point's numbers do not depend on how
    many other points share its batch.

    Args:
        robot: the robot.
        backend: as in :func:`jacobians`.
        rows: the batch size the choice is made for (≥ 0).

    Returns:
        The backend name.

    Raises:
        OptionError: unknown backend name.
    """
    name = backend_for(backend, rows, reuse_loaded=True)
    return name if _kernel_for(robot, name, rows) is not None else "pinocchio"


def prepare(robot: Robot, backend: str | None = None) -> str:
    """Build the robot's kernel and load the compiled code now rather than at
    the first :func:`evaluate` (numba: ~1 s from the on-disk cache, ~10 s the
    very first time).  Call it before forking worker processes, which then
    inherit both.

    Args:
        robot: the robot whose kernel to build.
        backend: ``auto``, ``numba``, ``numpy``, ``pinocchio`` or ``None``
            (``$SINGSCAN_BACKEND``, else auto).

    Returns:
        The backend in use (``numba``, ``numpy`` or ``pinocchio``).

    Raises:
        OptionError: unknown backend name.
        MissingExtraError: ``numba`` asked for but not importable.
    """
    name = resolve_backend(backend)
    kernel = chain_kernel(robot) if name != "pinocchio" else None
    if kernel is not None:
        Q = robot.sample(np.random.default_rng(0), 2)
        rg = min(robot.m, robot.n)
        evaluate(robot, Q, rg, 1e-6, backend=name)
        if name == "numba":
            # Every compiled function a sweep calls is loaded here, where an
            # interrupt waits (singscan.engines.driver), not at its first use:
            # an interrupt inside numba's loading leaves a half-made LLVM
            # object whose clean-up prints a traceback.
            J, _, _ = kernel.jacobians_numba(Q)
            stack_singular_values(J, name)
            fast_measures(J, rg, 1e-6, backend=name)
    return name


def jacobians(
    robot: Robot, Q: np.ndarray, backend: str | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Task Jacobians and end-effector poses of many configurations: the chain
    kernel when the robot allows, Pinocchio otherwise.

    Args:
        robot: the robot.
        Q: ``(N, n)`` joint values (rad for revolute, m for prismatic joints).
        backend: as in :func:`prepare`; ``auto`` (or ``None``) is numpy below
            :data:`~singscan.kernels.backend.NUMBA_MIN_SAMPLES` rows unless
            numba is loaded already
            (:func:`~singscan.kernels.backend.backend_for`).

    Returns:
        ``(J, R, p)``: ``J`` ``(N, m, n)`` the unit-free task Jacobians
        (linear rows divided by the length scale L, prismatic columns
        multiplied by it, in ``LOCAL_WORLD_ALIGNED``), ``R`` ``(N, 3, 3)`` the
        frame rotations, ``p`` ``(N, 3)`` the frame positions in metres.

    Raises:
        OptionError: unknown backend name.
        MissingExtraError: ``numba`` asked for but not importable.
    """
    Q = np.asarray(Q, dtype=float)
    return jacobians_from(robot, Q, jacobian_source(robot, backend, Q.shape[0]))


def jacobians_from(
    robot: Robot, Q: np.ndarray, source: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`jacobians` from one source at any batch size.

    Args:
        robot: the robot; Q: ``(N, n)`` joint values (rad / m).
        source: ``numba``, ``numpy`` or ``pinocchio``, as :func:`jacobian_source`
            names it; ``numba`` and ``numpy`` need the robot's chain kernel.

    Returns:
        ``(J, R, p)`` as :func:`jacobians`.
    """
    Q = np.asarray(Q, dtype=float)
    kernel = chain_kernel(robot) if source != "pinocchio" else None
    if kernel is None:
        return jacobians_pinocchio(robot, Q)
    if source == "numba":
        return kernel.jacobians_numba(Q)
    return kernel.jacobians_numpy(Q)


def stack_singular_values(J: np.ndarray, backend: str) -> np.ndarray:
    """Every singular value of a stack of Jacobians ``(N, m, n)``, descending.

    The compiled one-sided Jacobi SVD (:func:`singscan.kernels.compiled.singular_values`)
    when ``backend`` is ``numba``, LAPACK's (``numpy.linalg.svd``) otherwise; both
    backward stable, ``|Δσ_i| ≲ n·eps·σ_1``.

    Args:
        J: ``(N, m, n)`` Jacobians.
        backend: the backend the Jacobians came from (:func:`jacobian_source`).

    Returns:
        ``(N, min(m, n))`` singular values.
    """
    J = np.asarray(J, dtype=float)
    if J.shape[0] == 0:
        return np.zeros((0, min(J.shape[1], J.shape[2])))
    nb = numba_module() if backend == "numba" else None
    return nb.singular_values(J) if nb is not None else np.linalg.svd(J, compute_uv=False)


def singular_values(robot: Robot, Q: np.ndarray, backend: str | None = None) -> np.ndarray:
    """Every singular value of the task Jacobians of ``Q``, from a full SVD (no screen).

    For configurations next to the singular set, which the Gram screen of
    :func:`evaluate` rejects anyway: its kinematics, Gram matrix and Jacobi
    solve would be computed and thrown away before the SVD
    (:func:`stack_singular_values`).

    Args:
        robot: the robot; Q: ``(N, n)`` joint values (rad / m).
        backend: as in :func:`jacobians`.

    Returns:
        ``(N, min(m, n))`` singular values, descending.

    Raises:
        ValueError: ``Q`` is not ``(N, n)``.
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.n:
        raise ValueError(f"Q must have shape (N, {robot.n}), got {Q.shape}")
    name = jacobian_source(robot, backend, Q.shape[0])
    J, _, _ = jacobians(robot, Q, name)
    return stack_singular_values(J, name)


def row_jacobians(
    robot: Robot, Q: np.ndarray, backend: str | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`jacobians` whose every row is the same whatever batch it is computed in.

    For iterative searches that solve many problems together (the reachability
    probe): a configuration's Jacobian, and so the search's path, must not depend
    on what else is in the batch, nor on its size, nor on whether numba happens to
    be loaded.  The numpy chain kernel (elementwise over the batch) is used when
    the robot has one, Pinocchio (one call per row) otherwise or when the backend
    is ``pinocchio``.

    Args:
        robot: the robot.
        Q: ``(N, n)`` joint values (rad / m).
        backend: ``pinocchio`` for the reference; any other value (or ``None``,
            ``$SINGSCAN_BACKEND``) uses the numpy kernel.  Never imports numba.

    Returns:
        ``(J, R, p)`` as :func:`jacobians`.

    Raises:
        OptionError: unknown backend name.
    """
    Q = np.asarray(Q, dtype=float)
    kernel = chain_kernel(robot) if requested_backend(backend) != "pinocchio" else None
    if kernel is None:
        return jacobians_pinocchio(robot, Q)
    return kernel.jacobians_numpy(Q)


def evaluate(
    robot: Robot, Q: np.ndarray, generic_rank: int, tol: float, backend: str | None = None
) -> Batch:
    """Singular-value measures and end-effector poses of every row of ``Q``.

    With σ_1 ≥ σ_2 ≥ … the singular values of the unit-free task Jacobian
    ``J(q)`` (see :func:`jacobians`): σ_1, σ_{r_g}, Π_{i≤r_g} σ_i, the
    numerical rank #{i : σ_i > tol·max(σ_1, 1)}, and the frame's pose.  Uses the
    chain kernel and the Gram screen when the robot allows (σ within 1e-6
    relative of LAPACK's SVD or ~1e-14·σ_1, ranks as in the module docstring),
    Pinocchio and a full SVD otherwise.

    Args:
        robot: the robot.
        Q: ``(N, n)`` joint values (rad for revolute, m for prismatic joints).
        generic_rank: r_g, the rank of ``J`` at a generic configuration
            (0 ≤ r_g ≤ min(m, n)); σ_min is σ_{r_g}.
        tol: relative rank tolerance in (0, 1).
        backend: as in :func:`jacobians`.

    Returns:
        A :class:`Batch` of ``N`` rows.

    Raises:
        ValueError: ``Q`` is not ``(N, n)``.
        OptionError: unknown backend name.
        MissingExtraError: ``numba`` asked for but not importable.
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.n:
        raise ValueError(f"Q must have shape (N, {robot.n}), got {Q.shape}")
    name = backend_for(backend, Q.shape[0], reuse_loaded=True)
    kernel = _kernel_for(robot, name, Q.shape[0])
    if kernel is None:
        return evaluate_reference(robot, Q, generic_rank, tol)
    if name == "numba":
        return evaluate_numba(kernel, Q, generic_rank, tol)
    return evaluate_numpy(kernel, Q, generic_rank, tol)
