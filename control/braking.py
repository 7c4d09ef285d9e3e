"""The robot's braking trajectory: Ruckig's velocity interface driven to zero within the limits.

This is both the protective stop (ISO 10218 category 2 style: controlled braking, power kept)
and the source of the stopping time T_s and stopping distance S_s in the separation check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ruckig

__all__ = ["BrakingProfile", "brake_profile", "brake_samples"]


@dataclass(frozen=True)
class BrakingProfile:
    """Braking from a joint state: time to rest `duration_s` [s], rest position `q_stop_rad` (7,)."""

    duration_s: float
    q_stop_rad: np.ndarray  # (7,)


class _Brake:
    def __init__(self, max_acceleration: np.ndarray, max_jerk: np.ndarray):
        self.otg = ruckig.Ruckig(7)
        self.input = ruckig.InputParameter(7)
        self.input.control_interface = ruckig.ControlInterface.Velocity
        self.input.max_velocity = [1e3] * 7  # unused by the velocity interface's braking
        self.input.max_acceleration = np.asarray(max_acceleration, float).tolist()
        self.input.max_jerk = np.asarray(max_jerk, float).tolist()
        self.input.target_velocity = [0.0] * 7
        self.input.target_acceleration = [0.0] * 7
        self.trajectory = ruckig.Trajectory(7)


_BRAKES: dict[tuple, _Brake] = {}


def _braking(q_rad, qd_radps, qdd_radps2, max_acceleration_radps2, max_jerk_radps3) -> ruckig.Trajectory:
    key = (tuple(np.asarray(max_acceleration_radps2, float)), tuple(np.asarray(max_jerk_radps3, float)))
    brake = _BRAKES.get(key)
    if brake is None:
        brake = _BRAKES[key] = _Brake(max_acceleration_radps2, max_jerk_radps3)
    brake.input.current_position = np.asarray(q_rad, float).tolist()
    brake.input.current_velocity = np.asarray(qd_radps, float).tolist()
    brake.input.current_acceleration = np.clip(
        np.asarray(qdd_radps2, float), -np.asarray(max_acceleration_radps2), max_acceleration_radps2
    ).tolist()
    result = brake.otg.calculate(brake.input, brake.trajectory)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise RuntimeError(f"Ruckig braking failed: {result}")
    return brake.trajectory


def brake_profile(
    q_rad: np.ndarray,
    qd_radps: np.ndarray,
    qdd_radps2: np.ndarray,
    *,
    max_acceleration_radps2: np.ndarray,
    max_jerk_radps3: np.ndarray,
) -> BrakingProfile:
    """Time-synchronised jerk-limited braking of all 7 joints from (q, qd, qdd) to rest."""
    trajectory = _braking(q_rad, qd_radps, qdd_radps2, max_acceleration_radps2, max_jerk_radps3)
    duration = trajectory.duration
    q_stop, _, _ = trajectory.at_time(duration)
    return BrakingProfile(float(duration), np.array(q_stop))


def brake_samples(
    q_rad: np.ndarray,
    qd_radps: np.ndarray,
    qdd_radps2: np.ndarray,
    step_s: float,
    *,
    max_acceleration_radps2: np.ndarray,
    max_jerk_radps3: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same braking every `step_s` [s]: times after the start (n,) [s], positions (n, 7)
    [rad] and velocities (n, 7) [rad/s], the end at rest included."""
    trajectory = _braking(q_rad, qd_radps, qdd_radps2, max_acceleration_radps2, max_jerk_radps3)
    duration = trajectory.duration
    times = np.append(np.arange(step_s, duration, step_s), duration) if duration > 0 else np.zeros(1)
    q, qd = np.zeros((len(times), 7)), np.zeros((len(times), 7))
    for k, t in enumerate(times):
        q[k], qd[k], _ = trajectory.at_time(float(t))
    return times, q, qd
