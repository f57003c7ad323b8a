"""Joint units for display and input: revolute joints in degrees on request,
prismatic joints always in their model's length unit.

singscan computes in radians; ``--deg`` only changes how revolute joint values
are read and printed.  These two functions are the one place that conversion
happens, so a prismatic joint is never scaled by 180/π by mistake.
"""

from __future__ import annotations

import numpy as np

DEG_PER_RAD = 180.0 / np.pi


def degree_factor(prismatic: np.ndarray, deg: bool) -> np.ndarray:
    """Display factor per joint: 180/π for revolute joints when ``deg``, else 1.

    Args:
        prismatic: ``(n,)`` booleans, True where the joint is prismatic.
        deg: whether revolute joints are shown in degrees.

    Returns:
        ``(n,)`` floats f such that ``f * q`` is q in display units (° or rad, m).
    """
    prismatic = np.asarray(prismatic, dtype=bool)
    return np.where(prismatic | (not deg), 1.0, DEG_PER_RAD)


def from_degrees(values: np.ndarray, prismatic: np.ndarray) -> np.ndarray:
    """Joint values given with revolute joints in degrees, in radians.

    Args:
        values: ``(..., n)`` joint values (° for revolute joints, length unit for prismatic).
        prismatic: ``(n,)`` booleans.

    Returns:
        ``(..., n)`` floats in rad (revolute) and length unit (prismatic).
    """
    return np.asarray(values, dtype=float) / degree_factor(prismatic, True)


def to_degrees(values: np.ndarray, prismatic: np.ndarray) -> np.ndarray:
    """Joint values in rad / length unit, with revolute joints turned into degrees.

    Args:
        values: ``(..., n)`` joint values in rad (revolute) and length unit (prismatic).
        prismatic: ``(n,)`` booleans.

    Returns:
        ``(..., n)`` floats, ° for revolute joints.
    """
    return np.asarray(values, dtype=float) * degree_factor(prismatic, True)
