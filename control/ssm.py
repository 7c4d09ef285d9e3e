"""Speed and separation monitoring per ISO/TS 15066:2016, clause 5.5.4.

The protective separation distance is

    S_p = S_h + S_r + S_s + C + Z_d + Z_r

with every term a function below, so each can be computed, logged and tested on its own.
Distances in metres, speeds in m/s, times in seconds. Every function accepts scalars or numpy
arrays (one entry per robot-human pair) and broadcasts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.config_model import NonNegativeFloat, config_model

__all__ = [
    "SsmParameters",
    "SsmTerms",
    "human_approach_speed",
    "human_travel",
    "pfl_speed_limit_toward",
    "protective_separation",
    "robot_reaction_travel",
    "speed_limit_toward",
]

# ISO 13855:2010, 6.2.3: human approach speed when it is not measured.
ISO13855_SPEED_FAR_MPS = 1.6
ISO13855_SPEED_NEAR_MPS = 2.0
ISO13855_NEAR_DISTANCE_M = 0.5


@config_model()  # a bad value raises robots.config_model.FieldError, a ValueError
class SsmParameters:
    """Constants of the separation check, each with its source.

    reaction_time_s: T_r, robot system reaction time (0.15 s: CNR-STIIMA-IRAS/ssm_safety); the
        loop adds its perception latency and one control period to it.
    intrusion_distance_m: C, ISO 13855 intrusion distance. 0: separation is measured to the
        body-part capsules, already sized to DIN 33402 95th-percentile thickness.
    human_uncertainty_m: Z_d, human position uncertainty (perception error bound).
    robot_uncertainty_m: Z_r, robot position uncertainty (Franka repeatability 0.1 mm plus
        capsule fitting and tracking error, rounded up).
    """

    reaction_time_s: NonNegativeFloat = 0.15
    intrusion_distance_m: NonNegativeFloat = 0.0
    human_uncertainty_m: NonNegativeFloat = 0.05
    robot_uncertainty_m: NonNegativeFloat = 0.01


@dataclass(frozen=True)
class SsmTerms:
    """The six terms of S_p [m] (floats, or arrays with one entry per pair) and their sum."""

    S_h: float | np.ndarray
    S_r: float | np.ndarray
    S_s: float | np.ndarray
    C: float
    Z_d: float
    Z_r: float

    @property
    def S_p(self) -> float | np.ndarray:
        return self.S_h + self.S_r + self.S_s + self.C + self.Z_d + self.Z_r

    def pick(self, i: int) -> SsmTerms:
        """The terms of pair `i` when the terms are arrays."""
        return SsmTerms(
            float(np.asarray(self.S_h)[i]),
            float(np.asarray(self.S_r)[i]),
            float(np.asarray(self.S_s)[i]),
            self.C,
            self.Z_d,
            self.Z_r,
        )


def human_approach_speed(distance_m, measured_mps=None):
    """v_h [m/s]: the measured speed toward the robot if known, else ISO 13855's 1.6 m/s, or
    2.0 m/s within 0.5 m."""
    if measured_mps is not None:
        return np.maximum(measured_mps, 0.0) if np.ndim(measured_mps) else max(float(measured_mps), 0.0)
    near = np.asarray(distance_m) <= ISO13855_NEAR_DISTANCE_M
    speed = np.where(near, ISO13855_SPEED_NEAR_MPS, ISO13855_SPEED_FAR_MPS)
    return speed if speed.ndim else float(speed)


def human_travel(v_h_mps, reaction_time_s, stopping_time_s):
    """S_h = v_h (T_r + T_s) [m]: how far the human approaches while the robot reacts and stops."""
    return v_h_mps * (reaction_time_s + stopping_time_s)


def robot_reaction_travel(v_r_mps, reaction_time_s):
    """S_r = v_r T_r [m]: the robot's travel toward the human before it starts braking (0 when
    the robot moves away)."""
    travel = np.maximum(v_r_mps, 0.0) * reaction_time_s
    return travel if np.ndim(travel) else float(travel)


def protective_separation(
    *,
    distance_m,
    robot_speed_toward_mps,
    stopping_distance_m,
    stopping_time_s: float,
    reaction_time_s: float,
    params: SsmParameters,
    human_speed_toward_mps=None,
) -> SsmTerms:
    """All six terms of S_p for one robot-human pair.

    `stopping_distance_m` (S_s) and `stopping_time_s` (T_s) come from the robot's braking
    trajectory; `reaction_time_s` is the total T_r (monitor + perception latency + control period).
    """
    v_h = human_approach_speed(distance_m, human_speed_toward_mps)
    return SsmTerms(
        S_h=human_travel(v_h, reaction_time_s, stopping_time_s),
        S_r=robot_reaction_travel(robot_speed_toward_mps, reaction_time_s),
        S_s=np.maximum(stopping_distance_m, 0.0)
        if np.ndim(stopping_distance_m)
        else max(float(stopping_distance_m), 0.0),
        C=params.intrusion_distance_m,
        Z_d=params.human_uncertainty_m,
        Z_r=params.robot_uncertainty_m,
    )


def speed_limit_toward(
    *,
    distance_m,
    stopping_time_s: float,
    reaction_time_s: float,
    params: SsmParameters,
    human_speed_toward_mps=None,
    robot_reaction_time_s: float | None = None,
):
    """The largest robot speed toward the human [m/s] (>= 0) that keeps d >= S_p.

    Inverts S_p for v_r with the stopping distance modelled as a linear deceleration over the
    braking time, S_s = v_r T_s / 2:

        d >= S_h + v_r T_r' + v_r T_s / 2 + C + Z_d + Z_r
        v_r <= (d - S_h - C - Z_d - Z_r) / (T_r' + T_s / 2)

    `stopping_time_s` is the braking time T_s of the arm from its current state (Ruckig), so
    S_h = v_h (T_r + T_s) is the same term the separation check uses. T_r' is
    `robot_reaction_time_s` (default T_r): the robot's travel may count a reaction time other
    than the human's (an occupancy already grown over the perception latency leaves it out of
    S_h, while S_r keeps it). 0 where d < S_p(v_r = 0): the robot may then not move toward the
    person at all (moving away stays allowed).
    """
    robot_reaction = reaction_time_s if robot_reaction_time_s is None else robot_reaction_time_s
    v_h = human_approach_speed(distance_m, human_speed_toward_mps)
    slack = (
        np.asarray(distance_m, dtype=float)
        - human_travel(v_h, reaction_time_s, stopping_time_s)
        - params.intrusion_distance_m
        - params.human_uncertainty_m
        - params.robot_uncertainty_m
    )
    limit = np.maximum(slack, 0.0) / (robot_reaction + 0.5 * stopping_time_s)
    return limit if limit.ndim else float(limit)


def pfl_speed_limit_toward(
    ssm_limit_mps,
    permissible_mps,
    *,
    distance_m,
    stopping_time_s: float,
    robot_reaction_time_s: float,
    deceleration_mps2: float,
    human_speed_toward_mps=None,
):
    """The speed limit toward a body part [m/s] under power and force limiting: never below its
    permissible contact speed v_c (`permissible_mps`), and above it only as fast as the robot can
    still shed the excess before the person is within S_p.

    `ssm_limit_mps` is `speed_limit_toward`'s limit (d >= S_p). Slowing from v to v_c at
    `deceleration_mps2` takes (v - v_c) / a, over which the person closes v_h (v - v_c) / a more,
    so above v_c the limit solves

        d >= S_h + v (T_r + T_s / 2) + C + Z_d + Z_r + v_h (v - v_c) / a
        v <= (slack + v_h v_c / a) / (T_r + T_s / 2 + v_h / a),   slack = v_ssm (T_r + T_s / 2)

    which lies between v_c and the SSM limit. Without this term the QP's limit could fall faster
    than the arm decelerates (a person charging at the robot), and the arm was within S_p at
    0.57 m/s (fast_approach, seed 4).
    """
    v_ssm = np.asarray(ssm_limit_mps, dtype=float)
    v_c = np.asarray(permissible_mps, dtype=float)
    v_h = human_approach_speed(distance_m, human_speed_toward_mps)
    den = robot_reaction_time_s + 0.5 * stopping_time_s
    buffered = (v_ssm * den + v_h * v_c / deceleration_mps2) / (den + v_h / deceleration_mps2)
    limit = np.where(v_ssm > v_c, buffered, v_c)
    return limit if limit.ndim else float(limit)
