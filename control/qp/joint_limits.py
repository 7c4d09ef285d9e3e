"""Joint limits of the velocity QP as box bounds on the next tick's joint velocity x [rad/s] (7,).

Three limits, one object each (`JointVelocityLimit`, `JointAccelerationLimit`,
`JointPositionLimit`), each a per-joint interval from the commanded state; their intersection
is `lb <= x <= ub` (`joint_velocity_bounds`):

1. velocity:      -qd_max <= x <= qd_max
2. acceleration:  qd - qdd_max dt <= x <= qd + qdd_max dt   (qd: current commanded velocity)
3. position, braking-aware: moving at x for one tick and then braking at qdd_max must stop
   before the limit shrunk by `margin`. With D = (q_max - margin) - q >= 0 the distance left,

       x dt + x^2 / (2 qdd_max) <= D   <=>   x <= s(D) = -qdd_max dt + sqrt((qdd_max dt)^2 + 2 qdd_max D)

   and symmetrically x >= -s(q - (q_min + margin)). This implies the plain position limit
   q + x dt <= q_max - margin. It is recursively feasible: if x_k satisfies it, then braking at
   full deceleration, x_{k+1} = max(x_k - qdd_max dt, 0), satisfies it at the next tick (both
   within the acceleration limit), so these bounds alone never become empty from a state they
   produced. Inside the margin (D < 0) the bound is the plain one, s(D) = D / dt (back to the
   margin within one tick; C1 continuous with the braking form at D = 0), which may conflict
   with the acceleration limit: the box is then empty and the QP is infeasible (protective stop).

The margin covers Ruckig's jerk-limited ramps (a few ms at the Panda's jerk limits) and the
difference between a constant-velocity tick and the smoothed one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "JointAccelerationLimit",
    "JointPositionLimit",
    "JointVelocityLimit",
    "joint_velocity_bounds",
    "stoppable_speed_radps",
]


def stoppable_speed_radps(distance_rad: np.ndarray, qdd_max_radps2: np.ndarray, dt_s: float) -> np.ndarray:
    """s(D) [rad/s] (7,): the largest speed toward a limit `distance_rad` (7,) away from which one
    tick at that speed plus braking at `qdd_max_radps2` (7,) stops in time; D / dt for D < 0."""
    a_dt = qdd_max_radps2 * dt_s  # (7,) [rad/s]
    inside = np.maximum(distance_rad, 0.0)
    braking = -a_dt + np.sqrt(a_dt * a_dt + 2.0 * qdd_max_radps2 * inside)
    return np.where(distance_rad >= 0.0, braking, distance_rad / dt_s)


@dataclass(frozen=True)
class JointVelocityLimit:
    """1. -qd_max <= x <= qd_max; `qd_max_radps` (7,) [rad/s]."""

    qd_max_radps: np.ndarray

    def bounds(self, q_rad: np.ndarray, qd_radps: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        return -self.qd_max_radps, self.qd_max_radps


@dataclass(frozen=True)
class JointAccelerationLimit:
    """2. within `qdd_max_radps2` (7,) [rad/s^2] x dt of the commanded velocity `qd_radps`."""

    qdd_max_radps2: np.ndarray

    def bounds(self, q_rad: np.ndarray, qd_radps: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        dqd = self.qdd_max_radps2 * dt_s  # (7,) largest velocity change in one tick [rad/s]
        return qd_radps - dqd, qd_radps + dqd


@dataclass(frozen=True)
class JointPositionLimit:
    """3. braking-aware position limit: one tick at x, then braking at `qdd_max_radps2`, stops
    `margin_rad` inside [q_min_rad, q_max_rad] (7,) [rad] (see the module docstring)."""

    q_min_rad: np.ndarray
    q_max_rad: np.ndarray
    qdd_max_radps2: np.ndarray
    margin_rad: float

    def bounds(self, q_rad: np.ndarray, qd_radps: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        dqd = self.qdd_max_radps2 * dt_s  # (7,) [rad/s]
        to_upper = (self.q_max_rad - self.margin_rad) - q_rad  # (7,) [rad]
        to_lower = q_rad - (self.q_min_rad + self.margin_rad)  # (7,) [rad]
        # Inside the margin the position bound asks to move back out at D / dt, which the
        # acceleration limit may not allow from rest: ask at most for what one tick of
        # acceleration gives (never for more than stopping), so a joint at rest in the margin can
        # leave it. A joint still moving toward the limit keeps the conflict (lb > ub once
        # intersected with the acceleration limit): that is a protective stop.
        upper = np.maximum(
            stoppable_speed_radps(to_upper, self.qdd_max_radps2, dt_s), np.minimum(qd_radps - dqd, 0.0)
        )
        lower = np.minimum(
            -stoppable_speed_radps(to_lower, self.qdd_max_radps2, dt_s), np.maximum(qd_radps + dqd, 0.0)
        )
        return lower, upper


def joint_velocity_bounds(
    *,
    q_rad: np.ndarray,
    qd_radps: np.ndarray,
    dt_s: float,
    q_min_rad: np.ndarray,
    q_max_rad: np.ndarray,
    qd_max_radps: np.ndarray,
    qdd_max_radps2: np.ndarray,
    position_margin_rad: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(lb, ub) [rad/s], each (7,): the intersection of the velocity, acceleration and
    braking-aware position limits above. `lb > ub` at a joint means the limits conflict."""
    limits = (
        JointVelocityLimit(qd_max_radps),
        JointAccelerationLimit(qdd_max_radps2),
        JointPositionLimit(q_min_rad, q_max_rad, qdd_max_radps2, position_margin_rad),
    )
    lb, ub = limits[0].bounds(q_rad, qd_radps, dt_s)
    for limit in limits[1:]:
        lower, upper = limit.bounds(q_rad, qd_radps, dt_s)
        lb, ub = np.maximum(lb, lower), np.minimum(ub, upper)
    return lb, ub
