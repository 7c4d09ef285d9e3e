"""Walking gait: progression along a path, step length and cadence from speed, foot and arm swing.

Sources and choices:

* Step length. The common rule "step length = 0.413 x body height" (the pedometer rule, e.g.
  as quoted in ACSM guidance) holds at an ordinary walking speed, taken here as
  ``NORMAL_WALK_SPEED_MPS`` = 1.3 m/s. Away from it, step length is scaled with the square
  root of speed (this module's assumption: a simple fit that keeps cadence rising with speed),
  so ``step = 0.413 H sqrt(v / 1.3)``; at 1.75 m and 1.3 m/s this gives 0.72 m and a cadence of
  108 steps/min, within the 100-120 steps/min of normal adult gait (Perry & Burnfield, *Gait
  Analysis: Normal and Pathological Function*, 2nd ed., 2010).
* Phases. Stance 60 % and swing 40 % of the gait cycle (Perry & Burnfield). The gait phase
  advances with the distance walked (one cycle per stride), so a stance foot stays in place on
  the floor relative to the pelvis' progression.
* Start and stop. The walking speed ramps up and down with minimum-jerk velocity profiles of
  mean acceleration ``WALK_MEAN_ACCEL_MPS2`` = 1.0 m/s^2 (steady speed within about 1-2 steps).
* Arm swing opposite to the legs. Its amplitude is capped so that the hand's speed relative to
  the shoulder, added to the walking speed, stays under ``HAND_SPEED_CAP_MPS`` = 1.85 m/s: the
  human model's reachable-set assumption is v_max = 2 m/s for every joint (SaRA), and the motion
  generator keeps the simulated person within it.

Frames: offsets are in the pelvis' heading frame (x forward, z up), metres; phases in cycles.
"""

from __future__ import annotations

import math

import numpy as np

from robots.human.errors import HumanParameterError
from robots.human.motion.minimum_jerk import min_jerk

__all__ = [
    "MAX_WALK_SPEED_MPS",
    "NORMAL_WALK_SPEED_MPS",
    "STEP_LENGTH_FRACTION_OF_HEIGHT",
    "STANCE_FRACTION",
    "WALK_MEAN_ACCEL_MPS2",
    "HAND_SPEED_CAP_MPS",
    "step_length_m",
    "stride_length_m",
    "cadence_steps_per_s",
    "WalkProfile",
    "foot_offsets",
    "pelvis_drop_m",
    "arm_swing_amplitude_rad",
]

MAX_WALK_SPEED_MPS = 1.6  # ISO 13855 walking approach speed
NORMAL_WALK_SPEED_MPS = 1.3
STEP_LENGTH_FRACTION_OF_HEIGHT = 0.413
STANCE_FRACTION = 0.6
WALK_MEAN_ACCEL_MPS2 = 1.0
MIN_RAMP_S = 0.3
HAND_SPEED_CAP_MPS = 1.85
NATURAL_ARM_SWING_RAD = 0.30  # shoulder flexion amplitude at normal speed
FOOT_LIFT_FRACTION = 0.045  # peak ankle lift in swing / height
PELVIS_DROP_FRACTION = 0.011  # mean pelvis lowering while walking / height
PELVIS_BOB_FRACTION = 0.017  # extra lowering at double support / height


def _check_speed(speed_mps: float) -> float:
    if not np.isfinite(speed_mps) or not 0.0 < speed_mps <= MAX_WALK_SPEED_MPS:
        raise HumanParameterError(
            "speed_mps", f"walking speed must be in (0, {MAX_WALK_SPEED_MPS}] m/s, got {speed_mps}"
        )
    return float(speed_mps)


def step_length_m(speed_mps: float, height_m: float) -> float:
    """Step length [m] (one foot strike to the other's) at a walking speed [m/s]."""
    v = _check_speed(speed_mps)
    return STEP_LENGTH_FRACTION_OF_HEIGHT * height_m * math.sqrt(v / NORMAL_WALK_SPEED_MPS)


def stride_length_m(speed_mps: float, height_m: float) -> float:
    """Stride length [m]: two steps, one full gait cycle."""
    return 2.0 * step_length_m(speed_mps, height_m)


def cadence_steps_per_s(speed_mps: float, height_m: float) -> float:
    """Cadence [steps/s] = speed / step length."""
    return _check_speed(speed_mps) / step_length_m(speed_mps, height_m)


def _ramp_integral(u: np.ndarray) -> np.ndarray:
    """Integral of the minimum-jerk profile from 0 to u (u in [0, 1]): 2.5u^4 - 3u^5 + u^6."""
    return u**4 * (2.5 + u * (-3.0 + u))


class WalkProfile:
    """Arc length along a straight walk with smooth start and stop.

    The speed rises from 0 to the cruise speed with a minimum-jerk profile over the ramp time,
    cruises, and falls back symmetrically. For short walks the cruise speed is lowered so
    that the ramps fit (``cruise_speed_mps`` reports the speed actually reached).

    Args:
        distance_m: length of the walk [m] (> 0).
        speed_mps: requested cruise speed [m/s], at most ``MAX_WALK_SPEED_MPS``.
    """

    def __init__(self, distance_m: float, speed_mps: float) -> None:
        if not np.isfinite(distance_m) or distance_m <= 0.0:
            raise HumanParameterError("distance_m", f"must be finite and > 0, got {distance_m}")
        v = min(_check_speed(speed_mps), math.sqrt(distance_m * WALK_MEAN_ACCEL_MPS2))
        ramp = max(v / WALK_MEAN_ACCEL_MPS2, MIN_RAMP_S)
        if v * ramp > distance_m:
            v = distance_m / ramp
        self.distance_m = float(distance_m)
        self.cruise_speed_mps = float(v)
        self.ramp_s = float(ramp)
        self.duration_s = float(distance_m / v + ramp)

    def arc_length(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(s [m], v [m/s])`` at times ``t_s`` since the start (clipped to the walk)."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.duration_s)
        v, ta, d, tt = self.cruise_speed_mps, self.ramp_s, self.distance_m, self.duration_s
        s = 0.5 * v * ta + v * (t - ta)
        speed = np.full_like(t, v)
        up = t < ta
        s[up] = v * ta * _ramp_integral(t[up] / ta)
        speed[up] = v * min_jerk(t[up] / ta)
        down = t > tt - ta
        s[down] = d - v * ta * _ramp_integral((tt - t[down]) / ta)
        speed[down] = v * min_jerk((tt - t[down]) / ta)
        return s, speed


def foot_offsets(
    phase_cycles: np.ndarray, amplitude: np.ndarray, stride_m: np.ndarray, height_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ankle offsets from standing, in the heading frame: ``(x_left, z_left, x_right, z_right)`` [m].

    Args:
        phase_cycles: ``(N,)`` gait phase in cycles (left heel strike at integer values).
        amplitude: ``(N,)`` gait amplitude in [0, 1] (current / cruise speed); 0 = feet together.
        stride_m: ``(N,)`` stride length [m].
        height_m: body height [m] (scales the foot lift).
    """
    out = []
    for offset in (0.0, 0.5):
        phi = np.mod(np.asarray(phase_cycles, dtype=float) + offset, 1.0)
        stance = phi < STANCE_FRACTION
        x = stride_m * (0.5 * STANCE_FRACTION - phi)
        u = (phi - STANCE_FRACTION) / (1.0 - STANCE_FRACTION)
        x_swing = stride_m * STANCE_FRACTION * (min_jerk(u) - 0.5)
        x = np.where(stance, x, x_swing)
        z = np.where(stance, 0.0, FOOT_LIFT_FRACTION * height_m * np.sin(np.pi * np.clip(u, 0.0, 1.0)) ** 2)
        out += [amplitude * x, amplitude * z]
    return out[0], out[1], out[2], out[3]


def pelvis_drop_m(phase_cycles: np.ndarray, amplitude: np.ndarray, height_m: float) -> np.ndarray:
    """Pelvis lowering [m] while walking: a mean drop plus a bob, lowest at double support."""
    bob = 0.5 * (1.0 + np.cos(4.0 * np.pi * np.asarray(phase_cycles, dtype=float)))
    return amplitude * height_m * (PELVIS_DROP_FRACTION + PELVIS_BOB_FRACTION * bob)


def arm_swing_amplitude_rad(speed_mps: float, height_m: float, arm_reach_m: float) -> float:
    """Shoulder flexion amplitude [rad] of the arm swing at a cruise speed [m/s].

    The natural amplitude (``NATURAL_ARM_SWING_RAD`` at 1.3 m/s, proportional to speed) is
    capped so that ``speed + reach * amplitude * 2 pi * stride frequency <= HAND_SPEED_CAP_MPS``.
    """
    v = _check_speed(speed_mps)
    natural = NATURAL_ARM_SWING_RAD * min(v / NORMAL_WALK_SPEED_MPS, 1.2)
    stride_hz = v / stride_length_m(v, height_m)
    cap = max(HAND_SPEED_CAP_MPS - v, 0.0) / (arm_reach_m * 2.0 * np.pi * stride_hz)
    return float(min(natural, cap))
