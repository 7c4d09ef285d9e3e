"""Every robot-capsule x human-capsule pair at once: distances, witness points, normals.

The FCL broad phase (`fcl_distance.RobotHumanDistance`) answers "how close is each link to the
people" with one nearest volume per link. The QP needs more: one constraint per *close pair*,
because the direction toward a person's torso and toward their hand differ, and a motion that
is tangential to one can approach the other. Capsule-capsule distance has a closed form
(closest points of two segments, Ericson, *Real-Time Collision Detection*, 5.1.9, minus the
radii), so all L x V pairs are computed here in one compiled pass (numba, on the safety tick's
hot path); a test checks it against FCL on random configurations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

__all__ = ["CapsulePairs", "capsule_pairs"]

_EPS = 1e-12
_COINCIDENT_M = 1e-9  # axes closer than this intersect: the normal joins the capsules' centres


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


@numba.njit(cache=True)
def _clip01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@numba.njit(cache=True)
def _closest_parameters(p0, d1, q0, d2):
    """Parameters s, t in [0, 1] of the closest points p0 + s d1 and q0 + t d2 of two segments
    (either may be a point)."""
    r0, r1, r2 = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    f = d2[0] * r0 + d2[1] * r1 + d2[2] * r2
    c = d1[0] * r0 + d1[1] * r1 + d1[2] * r2
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    if a <= _EPS:  # the robot capsule is a ball
        return 0.0, (0.0 if e <= _EPS else _clip01(f / e))
    if e <= _EPS:  # the human capsule is a ball
        return _clip01(-c / a), 0.0
    denom = a * e - b * b
    s = _clip01((b * f - c * e) / denom) if denom > _EPS else 0.0  # both segments proper
    t = (b * s + f) / e
    if t < 0.0:
        s = _clip01(-c / a)
    elif t > 1.0:
        s = _clip01((b - c) / a)
    return s, _clip01(t)


@numba.njit(cache=True)
def _all_pairs(robot_ends, robot_radii, human_a, human_b, human_radii, distance, p_robot, p_human, normal):
    d1 = np.empty(3)
    d2 = np.empty(3)
    gap = np.empty(3)
    for i in range(robot_ends.shape[0]):
        p0 = robot_ends[i, 0]
        for k in range(3):
            d1[k] = robot_ends[i, 1, k] - p0[k]
        for j in range(human_a.shape[0]):
            q0 = human_a[j]
            for k in range(3):
                d2[k] = human_b[j, k] - q0[k]
            s, t = _closest_parameters(p0, d1, q0, d2)
            for k in range(3):
                gap[k] = (q0[k] + t * d2[k]) - (p0[k] + s * d1[k])
            axis_distance = np.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
            if axis_distance < _COINCIDENT_M:  # axes intersect: any direction serves; centre to centre
                for k in range(3):
                    gap[k] = 0.5 * (human_a[j, k] + human_b[j, k]) - 0.5 * (p0[k] + robot_ends[i, 1, k])
                norm = max(np.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2]), _EPS)
            else:
                norm = axis_distance
            for k in range(3):
                n = gap[k] / norm
                normal[i, j, k] = n
                p_robot[i, j, k] = p0[k] + s * d1[k] + robot_radii[i] * n
                p_human[i, j, k] = q0[k] + t * d2[k] - human_radii[j] * n
            distance[i, j] = axis_distance - robot_radii[i] - human_radii[j]


def capsule_pairs(
    robot_ends_m: np.ndarray,
    robot_radii_m: np.ndarray,
    human_a_m: np.ndarray,
    human_b_m: np.ndarray,
    human_radii_m: np.ndarray,
) -> CapsulePairs:
    """Distances of every robot capsule `robot_ends_m` (L, 2, 3), radii (L,), to every human
    capsule with axis `human_a_m`-`human_b_m` (V, 3) each and radii (V,)."""
    n_links, n_volumes = len(robot_radii_m), len(human_radii_m)
    distance = np.empty((n_links, n_volumes))
    p_robot, p_human, normal = (np.empty((n_links, n_volumes, 3)) for _ in range(3))
    as_f64 = lambda x: np.ascontiguousarray(x, dtype=np.float64)  # noqa: E731
    _all_pairs(
        as_f64(robot_ends_m), as_f64(robot_radii_m), as_f64(human_a_m), as_f64(human_b_m),
        as_f64(human_radii_m), distance, p_robot, p_human, normal,
    )  # fmt: skip
    return CapsulePairs(distance, p_robot, p_human, normal)
