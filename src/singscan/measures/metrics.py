"""Singular-value measures of a task Jacobian, one definition for every command.

All measures use the unit-free Jacobian (see :mod:`singscan.model.robot`) and the
robot's *generic rank* ``r_g``: the rank at almost every configuration.  Only
the first ``r_g`` singular values ``σ_1 ≥ … ≥ σ_{r_g}`` can be non-zero
generically (a planar 2R asked for a full 6-D task has ``r_g = 2``), so:

* numerical rank ``r = #{σ_i > tol · max(σ_1, 1)}`` (``tol`` relative, the
  floor 1 being the unit-free Jacobian's unit, see ``RANK_FLOOR``);
* singular ⇔ ``r < r_g``;
* ``σ_min = σ_{r_g}``; condition number ``κ = σ_1 / σ_{r_g}`` (∞ when singular);
* Yoshikawa manipulability ``w = Π_{i ≤ r_g} σ_i``, which is ``√det(J Jᵀ)``
  whenever ``r_g = m`` (J of full row rank generically);
* undamped pseudoinverse norm ``1/σ_{r_g}`` (what an IK step that trusts the
  generic rank sees; ∞ when singular) and the rank-truncated ``‖J⁺‖₂ = 1/σ_r``;
* damped least squares, variable damping (Nakamura & Hanafusa 1986;
  Chiaverini 1997): ``λ² = 0`` if ``σ_min ≥ ε`` else ``λ² = (1 - (σ_min/ε)²) λ_max²``;
  the damped inverse ``Σ_λ⁺ = diag(σ_i / (σ_i² + λ²))`` has norm
  ``max_i σ_i / (σ_i² + λ²)`` (at most ``1/(2λ)``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from singscan.defaults import DEFAULT_KAPPA, DEFAULT_TOL  # noqa: F401 (metrics.DEFAULT_KAPPA)

#: The least σ_1 the rank tolerance is relative to: σ_i counts when
#: σ_i > tol · max(σ_1, RANK_FLOOR).  The unit-free Jacobian's natural unit
#: (a revolute joint's angular column, or its linear column at one length
#: scale from the frame, has norm 1); without it a Jacobian with a single
#: non-zero singular value (one joint, or one task row) would never lose rank.
RANK_FLOOR = 1.0
#: Width ε of the singular region for variable damping (unit-free σ).
DEFAULT_DLS_EPSILON = 0.05
#: Largest damping λ_max for variable damping (unit-free σ).
DEFAULT_DLS_LAMBDA_MAX = 0.05
#: Samples used to estimate the generic rank.
GENERIC_RANK_SAMPLES = 64


def numerical_rank(s: np.ndarray, tol: float = DEFAULT_TOL) -> np.ndarray | int:
    """Numerical rank: the count of singular values above ``tol · max(σ_1, RANK_FLOOR)``.

    Args:
        s: ``(..., k)`` singular values, sorted descending (unit-free).
        tol: relative tolerance in (0, 1).

    Returns:
        An int for one set of singular values, an int array for a stack.
    """
    s = np.asarray(s)
    top = np.maximum(s[..., :1], RANK_FLOOR)
    out = np.sum(s > tol * top, axis=-1)
    return int(out) if out.ndim == 0 else out


def sigma_min(s: np.ndarray, generic_rank: int) -> float:
    """``σ_{r_g}``, the smallest generically non-zero singular value.

    Args:
        s: ``(k,)`` singular values, sorted descending (unit-free).
        generic_rank: ``r_g`` ≥ 0.

    Returns:
        ``σ_{r_g}`` (unit-free); 0 when ``r_g = 0``.
    """
    return float(s[generic_rank - 1]) if generic_rank > 0 else 0.0


def condition_number(s: np.ndarray, generic_rank: int, tol: float = DEFAULT_TOL) -> float:
    """``σ_1 / σ_{r_g}``; ``inf`` when the configuration is singular (rank < r_g).

    At a singular configuration σ_{r_g} is rounding noise (~1e-17), so its
    inverse would be a meaningless, unit-dependent huge number.

    Args:
        s: ``(k,)`` singular values, sorted descending (unit-free).
        generic_rank: ``r_g``.
        tol: relative rank tolerance.

    Returns:
        κ ≥ 1 (unit-free), or ``inf``.
    """
    smin = sigma_min(s, generic_rank)
    if smin <= tol * max(float(s[0]), RANK_FLOOR) or smin <= 0:
        return math.inf
    return float(s[0] / smin)


def manipulability(s: np.ndarray, generic_rank: int) -> float:
    """Yoshikawa's manipulability.

    Args:
        s: ``(k,)`` singular values, sorted descending (unit-free).
        generic_rank: ``r_g``.

    Returns:
        ``w = Π_{i ≤ r_g} σ_i`` (unit-free).
    """
    return float(np.prod(s[:generic_rank]))


def dls_damping(
    smin: float, epsilon: float = DEFAULT_DLS_EPSILON, lambda_max: float = DEFAULT_DLS_LAMBDA_MAX
) -> float:
    """Variable damping for damped least squares.

    Args:
        smin: σ_min (unit-free).
        epsilon: width ε of the singular region.
        lambda_max: largest damping λ_max.

    Returns:
        ``λ = λ_max √(1 - (σ_min/ε)²)`` inside the region, 0 outside.
    """
    if smin >= epsilon:
        return 0.0
    return float(lambda_max * math.sqrt(1.0 - (smin / epsilon) ** 2))


def damped_norm(s: np.ndarray, lam: float) -> float:
    """``‖V Σ_λ⁺ Uᵀ‖₂ = max_i σ_i / (σ_i² + λ²)`` over the given σ (pass the first r_g);
    ``1/σ_min`` for λ = 0 (∞ when a σ is zero)."""
    s = np.asarray(s, dtype=float)
    if lam == 0.0:
        return float(1.0 / s.min()) if s.min() > 0 else math.inf
    return float(np.max(s / (s * s + lam * lam)))


def generic_rank(
    jacobian, sampler, tol: float = DEFAULT_TOL, samples: int = GENERIC_RANK_SAMPLES
) -> int:
    """Generic rank: the maximum numerical rank over ``samples`` random configurations.

    Singular sets have measure zero, so random configurations are regular
    with probability one; the maximum guards against an unlucky draw.
    ``jacobian(q)`` returns the task Jacobian, ``sampler(k)`` k configurations.
    """
    best = 0
    for q in sampler(samples):
        best = max(best, int(numerical_rank(np.linalg.svd(jacobian(q), compute_uv=False), tol)))
    return best


def sigma_ratio(sigma_min: npt.ArrayLike, sigma_max: npt.ArrayLike) -> np.ndarray:
    """The unit-free distance to singularity ``σ_{r_g} / σ_1``, element-wise.

    Args:
        sigma_min: σ_{r_g}, any shape.
        sigma_max: σ_1, the same shape.

    Returns:
        The ratio in [0, 1]; 0 where σ_1 = 0 (a Jacobian that is all zeros).
    """
    smin = np.asarray(sigma_min, dtype=float)
    smax = np.asarray(sigma_max, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(smax > 0, smin / np.where(smax > 0, smax, 1.0), 0.0)


def floored_ratio(sigma_min: npt.ArrayLike, sigma_max: npt.ArrayLike) -> np.ndarray:
    """``σ_{r_g} / max(σ_1, RANK_FLOOR)``: the distance to singularity the rank test sees.

    Equal to :func:`sigma_ratio` whenever ``σ_1 ≥ 1`` (any task with angular
    rows and a revolute joint); unlike it, it falls to 0 near the singular
    set of a Jacobian with a single singular value (``r_g = 1``: one joint or
    one task row), where ``σ_1/σ_1`` is 1 everywhere.

    Args:
        sigma_min: σ_{r_g}, any shape.
        sigma_max: σ_1, the same shape.

    Returns:
        The ratio in [0, 1].
    """
    smin = np.asarray(sigma_min, dtype=float)
    return smin / np.maximum(np.asarray(sigma_max, dtype=float), RANK_FLOOR)


def condition_numbers(
    sigma_max: np.ndarray, sigma_min: np.ndarray, singular: np.ndarray
) -> np.ndarray:
    """``κ = σ_1 / σ_{r_g}`` element-wise, ∞ where the configuration is singular.

    The array form of :func:`condition_number` for batches whose rank is known.

    Args:
        sigma_max: σ_1 (unit-free), any shape.
        sigma_min: σ_{r_g} (unit-free), the same shape.
        singular: booleans, the same shape: rank < r_g.

    Returns:
        κ ≥ 1 (unit-free); ``inf`` where ``singular``.
    """
    smax = np.asarray(sigma_max, dtype=float)
    smin = np.asarray(sigma_min, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(singular, np.inf, smax / np.maximum(smin, 1e-300))
