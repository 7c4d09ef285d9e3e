"""The safety monitor: a watchdog on every input of the loop, and the protective-stop latch.

Every tick the monitor checks what perception delivered (age, finiteness, plausibility of the
skeleton), the robot state (finite, within the joint limits) and what the controller's solver
returned. Any fault latches a protective stop with its reasons; the stop is released only after
`release_hold_s` of fault-free ticks in which the controller also reports the separation safe.
The monitor never raises: bad input is a fault, not an exception.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Annotated, Self

import numba
import numpy as np
from pydantic import Field, model_validator

from agorp.estimate import BONE_LENGTH_RANGE_M, SKELETON_BONES, HumanEstimate
from robots.config_model import FieldError, NonNegativeFloat, PositiveFloat, Probability, config_model
from robots.human import NUM_KEYPOINTS

__all__ = ["Fault", "FaultCode", "MonitorParams", "SafetyMonitor", "StopState", "has_left"]


class FaultCode(StrEnum):
    STALE_PERCEPTION = "stale_perception"
    NONFINITE_PERCEPTION = "nonfinite_perception"
    IMPOSSIBLE_SKELETON = "impossible_skeleton"
    NONFINITE_ROBOT_STATE = "nonfinite_robot_state"
    JOINT_LIMIT = "joint_limit"
    OVERSPEED = "overspeed"
    TRACKING_ERROR = "tracking_error"
    QP_INFEASIBLE = "qp_infeasible"
    SOLVER_FAILED = "solver_failed"
    SEPARATION = "separation"
    CONTROLLER_ERROR = "controller_error"
    COLLISION_REFLEX = "collision_reflex"


@dataclass(frozen=True)
class Fault:
    code: FaultCode
    detail: str

    def __str__(self) -> str:
        return f"{self.code.value}: {self.detail}"


@config_model()  # a bad value raises robots.config_model.FieldError, a ValueError
class MonitorParams:
    """max_perception_age_s: oldest acceptable sense time for a tracked person near the robot [s];
    exit_distance_m: a person last seen farther than this from the robot base who is no longer
        reported has left the monitored zone (their track is dropped instead of going stale) [m];
    min_joints_to_exit: that last report must locate at least this many joints, every measured one
        beyond the exit distance (the others may be NaN, e.g. cut off at the image border);
    inferred_joint_margin_m: its inferred (occluded) joints, the temporal model's guesses, may lie
        this much nearer than the exit distance: about one arm's reach from the measured body (a
        1.85 m person's shoulder to fingertip) [m];
    release_hold_s: fault-free time before a protective stop is released [s];
    confidence_for_checks: joints below this confidence are not used for plausibility checks;
    workspace_half_extent_m: keypoints farther than this from the robot base are implausible [m];
    joint_limit_tolerance_rad: allowed excursion beyond a position limit [rad];
    overspeed_factor: a measured joint speed above this times the datasheet limit is a fault;
    tracking_error_rad: a measured joint this far from its command is a fault (the servos track
        to about 1 mrad; a contact or a failing drive shows up here) [rad]."""

    max_perception_age_s: PositiveFloat = 0.5
    exit_distance_m: PositiveFloat = 2.0
    min_joints_to_exit: Annotated[int, Field(ge=1, le=NUM_KEYPOINTS)] = 5
    inferred_joint_margin_m: NonNegativeFloat = 0.7
    release_hold_s: PositiveFloat = 0.5
    confidence_for_checks: Probability = 0.5
    workspace_half_extent_m: PositiveFloat = 15.0
    joint_limit_tolerance_rad: NonNegativeFloat = 0.01
    overspeed_factor: PositiveFloat = 1.1
    tracking_error_rad: PositiveFloat = 0.1

    @model_validator(mode="after")
    def _margin_within_exit_distance(self) -> Self:
        if not self.inferred_joint_margin_m < self.exit_distance_m:
            raise FieldError(
                "inferred_joint_margin_m",
                f"must be in [0, exit_distance_m), got {self.inferred_joint_margin_m}",
            )
        return self


@dataclass
class StopState:
    """The protective-stop latch: active, since when [s], why, and how many stops so far."""

    active: bool = False
    since_s: float = 0.0
    reasons: tuple[str, ...] = ()
    clear_since_s: float | None = None
    stops: int = 0
    history: list[tuple[float, tuple[str, ...]]] = field(default_factory=list)


_BONE_A, _BONE_B = (np.array(ends) for ends in zip(*SKELETON_BONES, strict=True))
_NO_BONE = -1


@numba.njit(cache=True)
def _skeleton_check(kp, confidence, probs, stamp_s, confident_above, extent_m, lo_m, hi_m, bone_a, bone_b):
    """One estimate's checks in one pass: (finite, a confident keypoint beyond the extent, the first
    bone with both ends confident outside [lo, hi] (or -1) and its length [m], the intention
    probabilities invalid, a confidence outside [0, 1])."""
    finite = np.isfinite(stamp_s) and np.all(np.isfinite(kp)) and np.all(np.isfinite(confidence))
    if not (finite and np.all(np.isfinite(probs))):
        return False, False, _NO_BONE, 0.0, False, False
    confident = confidence >= confident_above
    far = False
    for k in range(len(kp)):
        far |= confident[k] and np.sqrt(kp[k, 0] ** 2 + kp[k, 1] ** 2 + kp[k, 2] ** 2) > extent_m
    bone, length = _NO_BONE, 0.0
    for i in range(len(bone_a)):
        a, b = bone_a[i], bone_b[i]
        if confident[a] and confident[b]:
            d = kp[a] - kp[b]
            length = np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
            if not lo_m <= length <= hi_m:
                bone = i
                break
    bad_probs = np.any(probs < -1e-9) or abs(probs.sum() - 1.0) > 1e-3
    bad_confidence = np.any((confidence < 0.0) | (confidence > 1.0))
    return True, far, bone, length, bad_probs, bad_confidence


def skeleton_faults(estimate: HumanEstimate, params: MonitorParams) -> list[Fault]:
    """Non-finite values and physically impossible skeletons in one estimate."""
    finite, far, bone, length, bad_probs, bad_confidence = _skeleton_check(
        estimate.keypoints_world_m, estimate.confidence, estimate.intention_probs, float(estimate.stamp_s),
        params.confidence_for_checks, params.workspace_half_extent_m, *BONE_LENGTH_RANGE_M, _BONE_A, _BONE_B,
    )  # fmt: skip
    track = f"track {estimate.track_id}"
    if not finite:
        return [Fault(FaultCode.NONFINITE_PERCEPTION, f"{track}: non-finite values")]
    faults = []
    if far:
        faults.append(Fault(FaultCode.IMPOSSIBLE_SKELETON, f"{track}: keypoint outside the cell"))
    if bone != _NO_BONE:  # the first such bone, in SKELETON_BONES order
        what = f"{track}: bone {_BONE_A[bone]}-{_BONE_B[bone]} is {length:.3f} m long"
        faults.append(Fault(FaultCode.IMPOSSIBLE_SKELETON, what))
    if bad_probs:
        faults.append(Fault(FaultCode.IMPOSSIBLE_SKELETON, f"{track}: intention probabilities"))
    if bad_confidence:
        faults.append(Fault(FaultCode.IMPOSSIBLE_SKELETON, f"{track}: confidence outside [0, 1]"))
    return faults


def has_left(estimate: HumanEstimate, params: MonitorParams) -> bool:
    """Whether a person whose reports stopped was last seen leaving the monitored zone: at least
    `min_joints_to_exit` located joints, every measured one beyond `exit_distance_m` of the robot
    base, and every inferred one beyond `exit_distance_m - inferred_joint_margin_m` (a person
    leaving the camera's view is often cut off at the image border, and the joints hidden there
    are guesses that the measured body bounds). With nothing measured, every located joint must
    lie beyond the exit distance."""
    kp = estimate.keypoints_world_m
    reach_m = np.linalg.norm(kp, axis=1)  # (17,) [m], NaN where not located
    located = np.isfinite(reach_m)
    measured = located & ~estimate.occluded
    inferred = located & estimate.occluded
    margin_m = params.inferred_joint_margin_m if np.any(measured) else 0.0
    return bool(
        np.count_nonzero(located) >= params.min_joints_to_exit
        and np.all(reach_m[measured] > params.exit_distance_m)
        and np.all(reach_m[inferred] > params.exit_distance_m - margin_m)
    )


class SafetyMonitor:
    """Checks the loop's inputs and latches protective stops (see the module docstring)."""

    def __init__(
        self,
        params: MonitorParams,
        q_min_rad: np.ndarray,
        q_max_rad: np.ndarray,
        qd_max_radps: np.ndarray | None = None,
    ) -> None:
        self.params = params
        self._q_min = np.asarray(q_min_rad, float) - params.joint_limit_tolerance_rad
        self._q_max = np.asarray(q_max_rad, float) + params.joint_limit_tolerance_rad
        self._qd_max = np.full(7, np.inf) if qd_max_radps is None else np.asarray(qd_max_radps, float)
        self.state = StopState()

    def check_perception(self, now_s: float, tracks: dict[int, HumanEstimate]) -> list[Fault]:
        """Faults of the newest estimate of every tracked person (`tracks`, by track id)."""
        faults = []
        for track_id, estimate in tracks.items():
            faults.extend(skeleton_faults(estimate, self.params))
            age = now_s - estimate.stamp_s
            if age > self.params.max_perception_age_s:
                faults.append(
                    Fault(FaultCode.STALE_PERCEPTION, f"track {track_id}: newest frame is {age:.2f} s old")
                )
            elif age < -1e-9:
                faults.append(
                    Fault(FaultCode.STALE_PERCEPTION, f"track {track_id}: stamp {age:.3f} s in the future")
                )
        return faults

    def check_robot(
        self, q_rad: np.ndarray, qd_radps: np.ndarray, q_commanded_rad: np.ndarray | None = None
    ) -> list[Fault]:
        """Faults of the measured joint state (7,): non-finite, beyond a position limit, faster than
        the velocity limit (times `overspeed_factor`), or farther than `tracking_error_rad` from
        the commanded position `q_commanded_rad` (7,) when given."""
        if not (np.all(np.isfinite(q_rad)) and np.all(np.isfinite(qd_radps))):
            return [Fault(FaultCode.NONFINITE_ROBOT_STATE, "joint state is not finite")]
        faults = []
        outside = np.flatnonzero((q_rad < self._q_min) | (q_rad > self._q_max))
        if outside.size:
            j = int(outside[0])
            faults.append(
                Fault(
                    FaultCode.JOINT_LIMIT, f"panda_joint{j + 1} at {q_rad[j]:.4f} rad is outside its limits"
                )
            )
        fast = np.flatnonzero(np.abs(qd_radps) > self._qd_max * self.params.overspeed_factor)
        if fast.size:
            j = int(fast[0])
            faults.append(Fault(FaultCode.OVERSPEED, f"panda_joint{j + 1} at {qd_radps[j]:.3f} rad/s"))
        if q_commanded_rad is not None:
            error = np.abs(np.asarray(q_rad) - q_commanded_rad)
            if np.max(error) > self.params.tracking_error_rad:
                j = int(np.argmax(error))
                faults.append(
                    Fault(
                        FaultCode.TRACKING_ERROR, f"panda_joint{j + 1} is {error[j]:.3f} rad from its command"
                    )
                )
        return faults

    def update(self, now_s: float, faults: list[Fault], separation_safe: bool) -> StopState:
        """Latch or release the protective stop for this tick."""
        state = self.state
        if faults:
            reasons = tuple(str(f) for f in faults)
            if not state.active:
                state.active, state.since_s, state.stops = True, now_s, state.stops + 1
                state.history.append((now_s, reasons))
            state.reasons, state.clear_since_s = reasons, None
            return state
        if state.active:
            if not separation_safe:
                state.clear_since_s = None
            elif state.clear_since_s is None:
                state.clear_since_s = now_s
            elif now_s - state.clear_since_s >= self.params.release_hold_s - 1e-9:
                state.active, state.reasons, state.clear_since_s = False, (), None
        return state
