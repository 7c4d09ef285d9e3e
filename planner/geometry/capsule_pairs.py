"""Every robot-capsule x human-capsule pair at once: distances, witness points, normals (numpy).

The FCL broad phase (`fcl_distance.RobotHumanDistance`) answers "how close is each link to the
people" with one nearest volume per link. The QP needs more: one constraint per *close pair*,
because the direction toward a person's torso and toward their hand differ, and a motion that
is tangential to one can approach the other. Capsule-capsule distance has a closed form
(closest points of two segments, Ericson, *Real-Time Collision Detection*, 5.1.9, minus the
radii), so all L x V pairs are computed here in one vectorised pass; a test checks it against
FCL on random configurations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CapsulePairs", "capsule_pairs"]

_EPS = 1e-12


@dataclass(frozen=True)
class CapsulePairs:
    """All pairs, robot capsule l (rows) x human capsule v (columns), world frame.

    distance_m (L, V): surface distance [m], negative when overlapping (minus the depth);
    p_robot_world_m, p_human_world_m (L, V, 3): witness points on the two surfaces [m];
    normal_world (L, V, 3): unit vector from the robot's axis point toward the human's axis
    point (the direction of approach; well defined when overlapping too).
    """

    distance_m: np.ndarray
    p_robot_world_m: np.ndarray
    p_human_world_m: np.ndarray
    normal_world: np.ndarray


def _closest_parameters(p0, d1, q0, d2):
    """Parameters s, t in [0, 1] of the closest points p0 + s d1 and q0 + t d2 (broadcast)."""
    r = p0 - q0
    a = np.einsum("...k,...k->...", d1, d1)
    e = np.einsum("...k,...k->...", d2, d2)
    f = np.einsum("...k,...k->...", d2, r)
    c = np.einsum("...k,...k->...", d1, r)
    b = np.einsum("...k,...k->...", d1, d2)
    denom = a * e - b * b
    safe_a = np.where(a > _EPS, a, 1.0)
    safe_e = np.where(e > _EPS, e, 1.0)
    # general case: both segments proper
    s = np.where(denom > _EPS, np.clip((b * f - c * e) / np.where(denom > _EPS, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / safe_e
    s = np.where(
        t < 0.0, np.clip(-c / safe_a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / safe_a, 0.0, 1.0), s)
    )
    t = np.clip(t, 0.0, 1.0)
    # the human capsule is a ball (its segment a point)
    point_2 = e <= _EPS
    s = np.where(point_2, np.clip(-c / safe_a, 0.0, 1.0), s)
    t = np.where(point_2, 0.0, t)
    # the robot capsule is a ball
    point_1 = a <= _EPS
    t = np.where(point_1, np.where(point_2, 0.0, np.clip(f / safe_e, 0.0, 1.0)), t)
    s = np.where(point_1, 0.0, s)
    return s, t


def capsule_pairs(
    robot_ends_m: np.ndarray,
    robot_radii_m: np.ndarray,
    human_a_m: np.ndarray,
    human_b_m: np.ndarray,
    human_radii_m: np.ndarray,
) -> CapsulePairs:
    """Distances of every robot capsule `robot_ends_m` (L, 2, 3), radii (L,), to every human
    capsule with axis `human_a_m`-`human_b_m` (V, 3) each and radii (V,)."""
    p0 = robot_ends_m[:, None, 0, :]  # (L, 1, 3)
    d1 = (robot_ends_m[:, 1, :] - robot_ends_m[:, 0, :])[:, None, :]  # (L, 1, 3)
    q0 = human_a_m[None, :, :]  # (1, V, 3)
    d2 = (human_b_m - human_a_m)[None, :, :]  # (1, V, 3)
    p0, d1, q0, d2 = np.broadcast_arrays(p0, d1, q0, d2)
    s, t = _closest_parameters(p0, d1, q0, d2)
    c_robot = p0 + s[..., None] * d1  # (L, V, 3)
    c_human = q0 + t[..., None] * d2
    gap = c_human - c_robot
    axis_distance = np.linalg.norm(gap, axis=-1)  # (L, V)
    normal = gap / np.maximum(axis_distance, _EPS)[..., None]
    coincident = axis_distance < 1e-9
    if np.any(coincident):  # axes intersect: any direction is as good; use robot -> human centre
        human_centres = 0.5 * (human_a_m + human_b_m)  # (V, 3)
        robot_centres = 0.5 * (robot_ends_m[:, 0] + robot_ends_m[:, 1])  # (L, 3)
        centre_gap = human_centres[None] - robot_centres[:, None]
        fallback = centre_gap / np.maximum(np.linalg.norm(centre_gap, axis=-1, keepdims=True), _EPS)
        normal = np.where(coincident[..., None], fallback, normal)
    r_robot = robot_radii_m[:, None]
    r_human = human_radii_m[None, :]
    distance = axis_distance - r_robot - r_human
    p_robot = c_robot + r_robot[..., None] * normal
    p_human = c_human - r_human[..., None] * normal
    return CapsulePairs(distance, p_robot, p_human, normal)
