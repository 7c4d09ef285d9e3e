"""Analytic two-link inverse kinematics (arm or leg), vectorised.

Given a root (shoulder or hip), a target for the end (palm or ankle), the two link lengths and
a pole vector that says which way the middle joint (elbow or knee) points, the middle joint lies
on the circle of points at distance ``l1`` from the root and ``l2`` from the end. A target out of
reach is clamped onto the line from the root towards it, at the nearest reachable distance, so
the links always keep their lengths exactly (a rigid skeleton).
"""

from __future__ import annotations

import numpy as np

__all__ = ["two_link_ik"]

_STRAIGHT_MARGIN = 1e-9


def two_link_ik(
    root_m: np.ndarray,
    target_m: np.ndarray,
    l1_m: float,
    l2_m: float,
    pole: np.ndarray,
    soft_reach: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Middle joint and end point of a two-link chain, ``(mid (..., 3), end (..., 3))`` [m].

    Args:
        root_m: ``(..., 3)`` root joint positions [m].
        target_m: ``(..., 3)`` desired end positions [m].
        l1_m: root-to-middle length [m].
        l2_m: middle-to-end length [m].
        pole: ``(..., 3)`` direction the middle joint bends towards (need not be unit or
            perpendicular; its component perpendicular to root->target is used).
        soft_reach: optional ``(start, limit)`` fractions of ``l1 + l2``: distances beyond
            ``start`` are compressed smoothly (tanh) towards ``limit`` instead of being clipped,
            so the middle joint never snaps through the straight-limb singularity (used for
            legs, where a straight knee would otherwise move at several m/s).

    Returns:
        ``mid`` with ``|mid - root| = l1`` and ``end`` with ``|end - mid| = l2``; ``end`` equals
        the target when it is reachable (``|l1 - l2| <= |target - root| <= l1 + l2``).
    """
    v = target_m - root_m
    d = np.linalg.norm(v, axis=-1, keepdims=True)
    u = v / np.maximum(d, 1e-12)
    if soft_reach is not None:
        d0, d1 = soft_reach[0] * (l1_m + l2_m), soft_reach[1] * (l1_m + l2_m)
        d = np.where(d > d0, d0 + (d1 - d0) * np.tanh((d - d0) / (d1 - d0)), d)
    d_c = np.clip(d, abs(l1_m - l2_m) + 1e-9, (l1_m + l2_m) * (1.0 - _STRAIGHT_MARGIN))
    a = (l1_m * l1_m - l2_m * l2_m + d_c * d_c) / (2.0 * d_c)
    r = np.sqrt(np.maximum(l1_m * l1_m - a * a, 0.0))
    n = pole - np.sum(pole * u, axis=-1, keepdims=True) * u
    n_norm = np.linalg.norm(n, axis=-1, keepdims=True)
    # Degenerate pole (parallel to root->target): fall back to any perpendicular direction.
    alt = np.cross(u, np.array([0.0, 1.0, 0.0]))
    alt = np.where(np.linalg.norm(alt, axis=-1, keepdims=True) < 1e-6, np.cross(u, [1.0, 0.0, 0.0]), alt)
    n = np.where(n_norm < 1e-6, alt, n)
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    mid = root_m + a * u + r * n
    end = root_m + d_c * u
    return mid, end
