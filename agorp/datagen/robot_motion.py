"""Smooth random Panda motion during a sequence, so the arm moves through the view and occludes.

A ``RobotTrajectory`` is one minimum-jerk joint move (Flash & Hogan profile, as the human motion
uses) from ``q_start_rad`` to ``q_end_rad`` over ``duration_s``, starting ``t_start_s`` before or
after the sequence's first frame, so a window may catch the arm at rest, accelerating, cruising
or braking. Joint positions stay inside a "plausible" box within the Franka datasheet limits
(``PANDA_LIMITS``): the full range would often fold the arm through itself, which the simulator
does not check (self-collision is not modelled). The peak joint speed is at most
``SPEED_FRACTION`` of the datasheet's velocity limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.human.motion import MIN_JERK_PEAK_SPEED_FACTOR, min_jerk
from robots.panda import HOME_Q_RAD, PANDA_LIMITS

__all__ = [
    "PLAUSIBLE_Q_MAX_RAD",
    "PLAUSIBLE_Q_MIN_RAD",
    "SPEED_FRACTION",
    "RobotTrajectory",
    "sample_robot_trajectory",
]

# Joint boxes [rad] (panda_joint1..7) for sampled configurations: all within PANDA_LIMITS; joint 2
# and 4 away from the table and from full folding, joint 6 keeping the hand off the forearm.
PLAUSIBLE_Q_MIN_RAD = np.maximum(PANDA_LIMITS.q_min_rad + 0.05, (-2.8, -1.2, -1.8, -2.8, -2.2, 0.4, -2.8))
PLAUSIBLE_Q_MAX_RAD = np.minimum(PANDA_LIMITS.q_max_rad - 0.05, (2.8, 1.2, 1.8, -0.5, 2.2, 3.4, 2.8))
SPEED_FRACTION = 0.5  # peak joint speed / datasheet limit


@dataclass(frozen=True)
class RobotTrajectory:
    """A minimum-jerk move of the 7 arm joints.

    Attributes:
        q_start_rad, q_end_rad: (7,) joint positions [rad] at the move's start and end.
        t_start_s: time of the move's start relative to the sequence's first frame [s].
        duration_s: duration of the move [s]; before and after it the arm holds still.
    """

    q_start_rad: tuple[float, ...]
    q_end_rad: tuple[float, ...]
    t_start_s: float
    duration_s: float

    def q(self, t_s: np.ndarray) -> np.ndarray:
        """(N, 7) joint positions [rad] at times ``t_s`` (N,) [s] from the sequence's first frame."""
        s = min_jerk((np.asarray(t_s, dtype=float).reshape(-1) - self.t_start_s) / self.duration_s)
        q0, q1 = np.asarray(self.q_start_rad), np.asarray(self.q_end_rad)
        return q0[None] + s[:, None] * (q1 - q0)[None]

    @property
    def peak_speed_radps(self) -> np.ndarray:
        """(7,) peak joint speed of the move [rad/s]."""
        delta = np.abs(np.subtract(self.q_end_rad, self.q_start_rad))
        return MIN_JERK_PEAK_SPEED_FACTOR * delta / self.duration_s


def sample_robot_trajectory(
    rng: np.random.Generator, window_s: float, still_prob: float = 0.15
) -> RobotTrajectory:
    """A random move overlapping a sequence window of ``window_s`` [s] (seeded by ``rng``).

    With probability ``still_prob`` the arm holds one configuration (near the ready pose half of
    the time); otherwise it moves for 1-3 windows, starting up to one window before the first frame.
    """
    lo, hi = PLAUSIBLE_Q_MIN_RAD, PLAUSIBLE_Q_MAX_RAD
    if rng.random() < 0.5:
        q0 = np.clip(HOME_Q_RAD + rng.normal(0.0, 0.35, 7), lo, hi)
    else:
        q0 = rng.uniform(lo, hi)
    if rng.random() < still_prob:
        return RobotTrajectory(tuple(q0.tolist()), tuple(q0.tolist()), 0.0, max(window_s, 1e-3))
    duration = float(rng.uniform(1.0, 3.0)) * max(window_s, 0.1)
    max_step = SPEED_FRACTION * PANDA_LIMITS.qd_max_radps * duration / MIN_JERK_PEAK_SPEED_FACTOR
    q1 = np.clip(q0 + rng.uniform(-1.0, 1.0, 7) * max_step, lo, hi)
    t_start = float(rng.uniform(-window_s, 0.5 * window_s))
    return RobotTrajectory(tuple(q0.tolist()), tuple(q1.tolist()), t_start, duration)
