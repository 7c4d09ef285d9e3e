"""Jerk-limited smoothing of the QP's joint velocities with Ruckig's velocity interface.

Each control tick `VelocitySmoother.track` moves the commanded joint state one period toward the
QP's target velocity *and* target acceleration (feeding only a velocity with zero acceleration
makes the output come to rest in acceleration every tick: MoveIt's Ruckig filter stalled that
way, DESIGN.md). `brake` is the protective stop (ISO 10218 category 2 style): Ruckig drives the
velocity to zero within the acceleration and jerk limits, from wherever the state is, so the
switch from tracking to braking is continuous in position, velocity and acceleration.

No exceptions in the real-time path: every call returns a `SmoothingStep` with a
`SmoothingStatus`; on a Ruckig error the setpoint is the last valid one. Tolerances are
Ruckig's (1e-8 on targets, 1e-12 on limits, per its README).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import ruckig

from control.braking import BrakingProfile, brake_profile
from robots.interface import JointSetpoint

__all__ = ["SmoothingStatus", "SmoothingStep", "VelocitySmoother"]

_N = 7
_OK = (ruckig.Result.Working, ruckig.Result.Finished)


class SmoothingStatus(enum.Enum):
    """TRACKING: on the way to the target. TARGET_REACHED: at the target velocity and
    acceleration. BRAKING: protective stop in progress. STOPPED: braked to rest. ERROR: Ruckig
    rejected the input; the setpoint is the last valid one (the loop should protective-stop)."""

    TRACKING = "tracking"
    TARGET_REACHED = "target_reached"
    BRAKING = "braking"
    STOPPED = "stopped"
    ERROR = "error"


@dataclass(frozen=True)
class SmoothingStep:
    """One tick of the smoother: the setpoint to reach at `setpoint.stamp_s`, its status, and
    Ruckig's result (`ruckig_result`, its name) for the log."""

    setpoint: JointSetpoint
    status: SmoothingStatus
    ruckig_result: str

    @property
    def ok(self) -> bool:
        return self.status is not SmoothingStatus.ERROR


def _vector(value, name: str) -> np.ndarray:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (_N,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"VelocitySmoother: {name} must be a finite ({_N},) vector, got shape {arr.shape}")
    return arr


class VelocitySmoother:
    """Ruckig (velocity interface) between the QP and the robot, one `period_s` per call.

    Args:
        period_s: control period [s] (each `track`/`brake` advances this much).
        qd_max_radps, qdd_max_radps2, qddd_max_radps3: (7,) limit magnitudes; targets are clipped
            to the velocity and acceleration limits.
        q_rad, qd_radps, qdd_radps2: (7,) initial commanded state.
        stamp_s: time of the initial state [s].

    Raises (at construction only, outside the loop):
        ValueError: a vector is not finite (7,), a limit is not > 0, or period_s <= 0.
    """

    def __init__(
        self,
        period_s: float,
        qd_max_radps: np.ndarray,
        qdd_max_radps2: np.ndarray,
        qddd_max_radps3: np.ndarray,
        q_rad: np.ndarray,
        qd_radps: np.ndarray | None = None,
        qdd_radps2: np.ndarray | None = None,
        stamp_s: float = 0.0,
    ):
        if not period_s > 0.0:
            raise ValueError(f"VelocitySmoother: period_s must be > 0, got {period_s}")
        self.period_s = float(period_s)
        self.qd_max_radps = _vector(qd_max_radps, "qd_max_radps")
        self.qdd_max_radps2 = _vector(qdd_max_radps2, "qdd_max_radps2")
        self.qddd_max_radps3 = _vector(qddd_max_radps3, "qddd_max_radps3")
        for name in ("qd_max_radps", "qdd_max_radps2", "qddd_max_radps3"):
            if np.any(getattr(self, name) <= 0.0):
                raise ValueError(f"VelocitySmoother: {name} must be > 0")
        q = _vector(q_rad, "q_rad")
        qd = np.zeros(_N) if qd_radps is None else _vector(qd_radps, "qd_radps")
        qdd = np.zeros(_N) if qdd_radps2 is None else _vector(qdd_radps2, "qdd_radps2")
        self._otg = ruckig.Ruckig(_N, self.period_s)
        self._input = ruckig.InputParameter(_N)
        self._output = ruckig.OutputParameter(_N)
        self._input.control_interface = ruckig.ControlInterface.Velocity
        self._input.max_velocity = self.qd_max_radps.tolist()
        self._input.max_acceleration = self.qdd_max_radps2.tolist()
        self._input.max_jerk = self.qddd_max_radps3.tolist()
        self._setpoint = JointSetpoint(float(stamp_s), q, qd, qdd)
        self._set_current(self._setpoint)

    @property
    def setpoint(self) -> JointSetpoint:
        """The last commanded setpoint."""
        return self._setpoint

    def reset(self, setpoint: JointSetpoint) -> None:
        """Restart from `setpoint` (e.g. the measured state after a fault is cleared)."""
        self._setpoint = setpoint
        self._set_current(setpoint)

    def track(
        self, target_qd_radps: np.ndarray, target_qdd_radps2: np.ndarray, stamp_s: float
    ) -> SmoothingStep:
        """Advance one period toward the target velocity (7,) [rad/s] and acceleration (7,)
        [rad/s^2]; the setpoint is the state at `stamp_s`. The velocity is clipped to its limit,
        the acceleration to its limit and to what still stops at the velocity limit."""
        target_qd = np.asarray(target_qd_radps, dtype=np.float64)
        target_qdd = np.asarray(target_qdd_radps2, dtype=np.float64)
        if (
            target_qd.shape != (_N,)
            or target_qdd.shape != (_N,)
            or not (np.all(np.isfinite(target_qd)) and np.all(np.isfinite(target_qdd)))
        ):
            return SmoothingStep(self._setpoint, SmoothingStatus.ERROR, "invalid target")
        v = np.clip(target_qd, -self.qd_max_radps, self.qd_max_radps)
        # Ruckig's velocity interface does not enforce max_velocity: a target acceleration a at
        # velocity v carries the velocity on by a|a| / (2 j) while the acceleration ramps down,
        # so a is limited to keep v + a|a| / (2 j) within the velocity limits.
        two_j = 2.0 * self.qddd_max_radps3
        a_hi = np.minimum(self.qdd_max_radps2, np.sqrt(two_j * (self.qd_max_radps - v)))
        a_lo = -np.minimum(self.qdd_max_radps2, np.sqrt(two_j * (self.qd_max_radps + v)))
        self._input.target_velocity = v.tolist()
        self._input.target_acceleration = np.clip(target_qdd, a_lo, a_hi).tolist()
        return self._step(stamp_s, SmoothingStatus.TRACKING, SmoothingStatus.TARGET_REACHED)

    def brake(self, stamp_s: float) -> SmoothingStep:
        """Protective stop: advance one period of braking to zero velocity and acceleration."""
        self._input.target_velocity = [0.0] * _N
        self._input.target_acceleration = [0.0] * _N
        return self._step(stamp_s, SmoothingStatus.BRAKING, SmoothingStatus.STOPPED)

    def braking_profile(self) -> BrakingProfile:
        """Time to rest [s] and rest position (7,) [rad] of a protective stop from the current
        setpoint (control.braking, the same limits as `brake`). Fail-safe: if Ruckig cannot
        compute it, the duration is +inf (the separation check then demands a stop)."""
        sp = self._setpoint
        try:
            return brake_profile(
                sp.q_rad,
                sp.qd_radps,
                sp.qdd_radps2,
                max_acceleration_radps2=self.qdd_max_radps2,
                max_jerk_radps3=self.qddd_max_radps3,
            )
        except RuntimeError:
            return BrakingProfile(math.inf, sp.q_rad.copy())

    def _step(self, stamp_s: float, working: SmoothingStatus, finished: SmoothingStatus) -> SmoothingStep:
        try:
            result = self._otg.update(self._input, self._output)
        except Exception as e:  # noqa: BLE001 - never raise in the real-time path
            self._set_current(self._setpoint)
            return SmoothingStep(self._setpoint, SmoothingStatus.ERROR, f"{type(e).__name__}: {e}")
        if result not in _OK:
            self._set_current(self._setpoint)
            return SmoothingStep(self._setpoint, SmoothingStatus.ERROR, result.name)
        out = self._output
        setpoint = JointSetpoint(
            float(stamp_s),
            np.array(out.new_position),
            np.array(out.new_velocity),
            np.array(out.new_acceleration),
        )
        out.pass_to_input(self._input)
        self._setpoint = setpoint
        status = finished if result == ruckig.Result.Finished else working
        return SmoothingStep(setpoint, status, result.name)

    def _set_current(self, setpoint: JointSetpoint) -> None:
        self._input.current_position = np.asarray(setpoint.q_rad, dtype=np.float64).tolist()
        self._input.current_velocity = np.asarray(setpoint.qd_radps, dtype=np.float64).tolist()
        self._input.current_acceleration = np.clip(
            np.asarray(setpoint.qdd_radps2, dtype=np.float64), -self.qdd_max_radps2, self.qdd_max_radps2
        ).tolist()
