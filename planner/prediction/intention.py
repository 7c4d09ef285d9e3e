"""Intention-conditioned prediction of the active hand (or body), used only to PRE-EMPT.

The safety layer verifies against :class:`planner.prediction.SweptVolumes` (worst-case reachable
occupancy) and nothing else. This module's :class:`IntentionPrediction` says where the person is
*probably* going so the controller can slow down earlier; it is a different type on purpose:
``RobotHumanDistance.query`` rejects it, so a prediction can never replace or shrink a safety
volume. Use it to add cost or lower a speed target, never to relax a constraint.

Model:

* hand intentions (reach, grasp, handover, push, place): the active hand is the faster wrist;
  it is assumed to be at the peak of a minimum-jerk reach and to decelerate to rest over
  ``stop_time_s`` (the second half of a minimum-jerk profile ``s(tau) = 10 tau^3 - 15 tau^4 +
  6 tau^5``; at its peak ``s' = 1.875``, so the remaining distance is ``|v| T_stop / 1.875``);
  the path is clipped to the arm's reach ``reach_m`` from the shoulder.
* approach: the body (mid-hip) moves on at its horizontal velocity for the horizon.
* anything else, or a wrist slower than ``min_speed_mps``: no motion (the path stays put).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import numpy as np
from pydantic import Field

from agorp.estimate import HumanEstimate
from planner.prediction.errors import InvalidEstimate, InvalidOccupancyParameter
from robots.config_model import NonNegativeFloat, PositiveFloat, Probability, config_model, named_field
from robots.human import Keypoint
from robots.human.motion.intentions import Intention

__all__ = [
    "HAND_INTENTIONS",
    "IntentionPrediction",
    "IntentionPredictor",
    "PredictionParameters",
    "min_jerk_stop_fraction",
]

HAND_INTENTIONS = frozenset(
    {Intention.REACH, Intention.GRASP, Intention.HANDOVER, Intention.PUSH, Intention.PLACE}
)
_PEAK_SPEED = 1.875  # d/dtau of the minimum-jerk profile at tau = 1/2


def min_jerk_stop_fraction(t_s: np.ndarray, stop_time_s: float) -> np.ndarray:
    """Fraction (in [0, 1]) of the remaining distance covered after ``t_s`` (T,) of a stop.

    The second half of a minimum-jerk profile, rescaled: starts at peak speed with zero
    acceleration, ends at rest with zero acceleration after ``stop_time_s``.
    """
    tau = 0.5 + 0.5 * np.clip(np.asarray(t_s, dtype=float) / stop_time_s, 0.0, 1.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return (s - 0.5) / 0.5


@config_model(named_field(InvalidOccupancyParameter, owner=False))
class PredictionParameters:
    """Constants of the intention prediction.

    Attributes:
        min_probability: the top intention must have at least this probability.
        min_speed_mps: a slower active point is treated as not moving.
        stop_time_s: deceleration time of a reaching hand (half of a 0.5-1.5 s reach).
        reach_m: arm reach from the shoulder (SaRA's extremity reach 0.825 m).
        hand_radius_m: radius of the predicted hand capsules (DIN hand length, as in occupancy).
        body_radius_m: radius of the predicted body capsule (DIN torso thickness / 2).
        num_samples: samples of the predicted path over the horizon.
    """

    min_probability: Probability = 0.4
    min_speed_mps: NonNegativeFloat = 0.1
    stop_time_s: PositiveFloat = 0.4
    reach_m: PositiveFloat = 0.825
    hand_radius_m: NonNegativeFloat = 0.206
    body_radius_m: NonNegativeFloat = 0.217
    num_samples: Annotated[int, Field(ge=2)] = 8


@dataclass(frozen=True)
class IntentionPrediction:
    """Predicted motion of one person's active point over ``[now_s, now_s + horizon_s]``.

    NOT a safety volume: see the module docstring.

    Attributes:
        track_id: the person.
        intention: the most likely ``Intention``.
        probability: its probability.
        active_part: ``"left_hand"``, ``"right_hand"``, ``"torso"`` or ``""`` (no motion predicted).
        moving: True when a motion towards the workspace is predicted.
        times_s: (T,) absolute sample times [s].
        path_world_m: (T, 3) predicted position of the active point [m] (wrist or mid-hip).
        goal_world_m: (3,) predicted resting point (end of the path) [m].
        a_world_m: (T-1, 3), b_world_m: (T-1, 3), radius_m: (T-1,): capsules along the path.
    """

    track_id: int
    intention: Intention
    probability: float
    active_part: str
    moving: bool
    times_s: np.ndarray  # (T,)
    path_world_m: np.ndarray  # (T, 3)
    goal_world_m: np.ndarray  # (3,)
    a_world_m: np.ndarray  # (T-1, 3)
    b_world_m: np.ndarray  # (T-1, 3)
    radius_m: np.ndarray  # (T-1,)


class IntentionPredictor:
    """Turns a ``HumanEstimate`` into an :class:`IntentionPrediction` (pre-emption only)."""

    def __init__(self, params: PredictionParameters | None = None):
        self.params = PredictionParameters() if params is None else params

    def predict(self, estimate: HumanEstimate, now_s: float, horizon_s: float) -> IntentionPrediction:
        """Predict the active point's path from ``now_s`` for ``horizon_s`` [s]."""
        if not estimate.is_finite() or not np.isfinite([now_s, horizon_s]).all() or horizon_s < 0:
            raise InvalidEstimate(estimate.track_id, "keypoints_world_m", "non-finite estimate or times")
        prm = self.params
        probs = estimate.intention_probs
        intention = Intention(int(np.argmax(probs)))
        probability = float(probs[intention])
        kp = estimate.keypoints_world_m
        vel = np.where(np.isfinite(estimate.velocity_world_mps), estimate.velocity_world_mps, 0.0)
        latency_s = max(float(now_s) - estimate.stamp_s, 0.0)
        t_rel = np.linspace(0.0, float(horizon_s), prm.num_samples)  # from now
        confident = probability >= prm.min_probability
        part, point, path, radius = "", kp[Keypoint.LEFT_WRIST], None, prm.hand_radius_m
        if confident and intention in HAND_INTENTIONS:
            wrists = (Keypoint.LEFT_WRIST, Keypoint.RIGHT_WRIST)
            speeds = np.linalg.norm(vel[list(wrists)], axis=1)
            side = int(np.argmax(speeds))
            wrist = wrists[side]
            point = kp[wrist]
            if speeds[side] >= prm.min_speed_mps:
                part = ("left_hand", "right_hand")[side]
                v = vel[wrist]
                remaining_m = speeds[side] * prm.stop_time_s / _PEAK_SPEED
                direction = v / speeds[side]
                # The stop started at the sensing time: evaluate from the latency onwards.
                frac = min_jerk_stop_fraction(latency_s + t_rel, prm.stop_time_s)
                path = point + (remaining_m * frac)[:, None] * direction
                shoulder = kp[(Keypoint.LEFT_SHOULDER, Keypoint.RIGHT_SHOULDER)[side]]
                offset = path - shoulder
                dist = np.linalg.norm(offset, axis=1, keepdims=True)
                path = np.where(dist > prm.reach_m, shoulder + offset * (prm.reach_m / dist), path)
        elif confident and intention == Intention.APPROACH:
            point = 0.5 * (kp[Keypoint.LEFT_HIP] + kp[Keypoint.RIGHT_HIP])
            v = 0.5 * (vel[Keypoint.LEFT_HIP] + vel[Keypoint.RIGHT_HIP])
            v = np.array([v[0], v[1], 0.0])
            radius = prm.body_radius_m
            if np.linalg.norm(v) >= prm.min_speed_mps:
                part = "torso"
                path = point + (latency_s + t_rel)[:, None] * v
        moving = path is not None
        if path is None:
            path = np.repeat(point[None, :], prm.num_samples, axis=0)
        return IntentionPrediction(
            track_id=estimate.track_id,
            intention=intention,
            probability=probability,
            active_part=part,
            moving=moving,
            times_s=float(now_s) + t_rel,
            path_world_m=path,
            goal_world_m=path[-1].copy(),
            a_world_m=path[:-1].copy(),
            b_world_m=path[1:].copy(),
            radius_m=np.full(prm.num_samples - 1, radius),
        )
