"""Robot-human separation constraints of the velocity QP: one row per pair, G_k x <= h_k.

Pair k joins a witness point on a robot link capsule to the closest point of a human swept
capsule, `distance_m` d apart, along the unit normal n (world, from the robot point toward the
human). The robot point moves at v_r = J_point x [m/s] (J_point (3,7), linear, world frame);
the human's point approaches the robot point at `human_speed_toward_mps` v_h (the component of
its velocity along -n; >= 0 approaching). The separation's rate is

    d_dot = -n . (J_point x) - v_h                                              [m/s]

Two limits act on the same quantity, the robot's speed toward the human n . (J_point x):

1. Velocity damper (Faverjon & Tournassoud 1987, in the form of NEO, Haviland & Corke 2021, and
   robotics-toolbox-python), active when d < d_i:

       d_dot >= -xi (d - d_s) / (d_i - d_s)
       <=>  n . (J_point x) <= xi (d - d_s) / (d_i - d_s) - max(v_h, 0)

   xi [m/s] (`damper_gain_mps`) is the approach speed allowed at the influence distance d_i; it
   falls linearly to 0 at the security distance d_s, and below d_s the robot must move away.
   The human's own approach is absorbed by the robot (DESIGN.md: "including the human's own
   velocity"). A receding human (v_h < 0) does not loosen the damper: it is clipped at 0, so a
   noisy velocity estimate can only make the constraint stricter.
2. SSM speed limit (ISO/TS 15066, inverted in `control.ssm` by the loop), every pair:

       n . (J_point x) <= ssm_speed_limit_mps

Both are direction-aware: moving away from the human (n . J x < 0) is never restricted
(unlike MoveIt Servo's collision scaling, moveit2 #409). The row is g_k = n_k^T J_point_k (7,)
with h_k the smaller of the two right-hand sides, so every pair gives exactly one row.
"""

from __future__ import annotations

import numpy as np

__all__ = ["damper_speed_limit_mps", "separation_rows"]


def damper_speed_limit_mps(
    distance_m: np.ndarray,
    human_speed_toward_mps: np.ndarray,
    *,
    influence_distance_m: float,
    security_distance_m: float,
    damper_gain_mps: float,
) -> np.ndarray:
    """Right-hand side of the velocity damper [m/s] (K,); +inf where d >= d_i (inactive)."""
    ratio = (distance_m - security_distance_m) / (influence_distance_m - security_distance_m)  # (K,)
    limit = damper_gain_mps * ratio - np.maximum(human_speed_toward_mps, 0.0)
    return np.where(distance_m < influence_distance_m, limit, np.inf)


def separation_rows(
    *,
    normal_world: np.ndarray,
    J_point: np.ndarray,
    distance_m: np.ndarray,
    human_speed_toward_mps: np.ndarray,
    ssm_speed_limit_mps: np.ndarray,
    influence_distance_m: float,
    security_distance_m: float,
    damper_gain_mps: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(G (K,7) [m/rad], h (K,) [m/s]): n_k^T J_point_k x <= min(SSM limit, damper limit)."""
    G = np.einsum("ki,kij->kj", normal_world, J_point)  # (K, 7)
    damper = damper_speed_limit_mps(
        distance_m,
        human_speed_toward_mps,
        influence_distance_m=influence_distance_m,
        security_distance_m=security_distance_m,
        damper_gain_mps=damper_gain_mps,
    )
    h = np.minimum(ssm_speed_limit_mps, damper)  # (K,)
    return G, h
