"""The robot interface the control loop drives: joint state in, jerk-limited setpoints out.

The loop runs at the control rate (30 Hz). Each tick it reads a `RobotState` and sends one
`JointSetpoint`: the joint state the robot should reach at the *end* of the tick. The
interface's fast inner side (MuJoCo's 1.2 kHz physics here, the Franka 1 kHz servo on hardware)
interpolates between setpoints. Implementations: `robots.simulation.MujocoRobot` (simulation);
real hardware will implement the same protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["JointSetpoint", "RobotInterface", "RobotState", "hermite_interpolate"]


@dataclass(frozen=True)
class RobotState:
    """Measured arm state at `stamp_s` [s]: joint positions [rad] and velocities [rad/s], (7,).
    `collision_reflex`: the arm's collision reflex has stopped it (as the Franka's does on a
    contact); it holds where it stopped and executes no setpoint until the reflex clears."""

    stamp_s: float
    q_rad: np.ndarray  # (7,)
    qd_radps: np.ndarray  # (7,)
    collision_reflex: bool = False


@dataclass(frozen=True)
class JointSetpoint:
    """Commanded joint state to reach at `stamp_s` [s]: position [rad], velocity [rad/s],
    acceleration [rad/s^2], each (7,). Produced by Ruckig, so it is within the joint limits."""

    stamp_s: float
    q_rad: np.ndarray  # (7,)
    qd_radps: np.ndarray  # (7,)
    qdd_radps2: np.ndarray  # (7,)


class RobotInterface(Protocol):
    """What the loop needs from a robot, simulated or real."""

    def read_state(self) -> RobotState:
        """Latest measured joint state."""
        ...

    def send(self, setpoint: JointSetpoint) -> None:
        """Queue the setpoint to reach at `setpoint.stamp_s`; never blocks the loop."""
        ...


def hermite_interpolate(
    start: JointSetpoint, end: JointSetpoint, times_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite interpolation of joint positions and velocities between two setpoints.

    Matches positions and velocities at both ends (C1), which is exact for a Ruckig segment
    with one jerk phase per tick. `times_s` (n,) absolute times in [start.stamp_s, end.stamp_s].
    Returns positions [rad] and velocities [rad/s], each (n, 7).
    """
    h = end.stamp_s - start.stamp_s
    s = ((np.asarray(times_s, dtype=np.float64) - start.stamp_s) / h)[:, None]  # (n, 1)
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    q = h00 * start.q_rad + h10 * h * start.qd_radps + h01 * end.q_rad + h11 * h * end.qd_radps
    dh00, dh10, dh01, dh11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    qd = (dh00 * start.q_rad + dh01 * end.q_rad) / h + dh10 * start.qd_radps + dh11 * end.qd_radps
    return q, qd
