"""One step of a scripted human motion, and where the human starts.

A :class:`MotionStep` names an :class:`Intention` and the few parameters that intention uses
(``STEP_FIELDS`` lists them per intention; giving any other field is an error, so a typo in a
scenario file is caught). Omitted optional fields take the defaults in ``STEP_DEFAULTS``.
All positions are in the world frame (z up, origin at the robot base), metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from robots.human.errors import HumanParameterError
from robots.human.motion.gait import MAX_WALK_SPEED_MPS
from robots.human.motion.intentions import Intention

__all__ = [
    "MAX_HAND_SPEED_MPS",
    "MAX_WALK_SPEED_MPS",
    "MIN_SPEED_MPS",
    "MAX_STEP_TIME_S",
    "WORKSPACE_RADIUS_M",
    "STEP_FIELDS",
    "STEP_DEFAULTS",
    "HAND_INTENTIONS",
    "WALK_INTENTIONS",
    "MotionStep",
    "HumanStart",
]

MAX_HAND_SPEED_MPS = 2.0  # SaRA / ISO 13855 hand speed
MIN_SPEED_MPS = 0.05
MAX_STEP_TIME_S = 60.0
WORKSPACE_RADIUS_M = 10.0  # any point farther from the robot base than this is a mistake

HAND_INTENTIONS = frozenset(
    {
        Intention.REACH,
        Intention.GRASP,
        Intention.HANDOVER,
        Intention.PUSH,
        Intention.PLACE,
        Intention.POINT,
        Intention.WAVE,
    }
)
WALK_INTENTIONS = frozenset({Intention.APPROACH, Intention.RETREAT, Intention.WALK_BY})

# Fields each intention uses (besides `intention`); "required" ones must be given.
STEP_FIELDS: dict[Intention, dict[str, bool]] = {
    Intention.IDLE: {"duration_s": False},
    Intention.REACH: {"target_m": True, "hand": False, "speed_mps": False, "hold_s": False},
    Intention.GRASP: {"target_m": True, "hand": False, "speed_mps": False, "hold_s": False, "lift_m": False},
    Intention.HANDOVER: {"target_m": False, "hand": False, "speed_mps": False, "hold_s": False},
    Intention.PUSH: {
        "target_m": True,
        "hand": False,
        "speed_mps": False,
        "hold_s": False,
        "push_m": False,
        "push_direction": False,
    },
    Intention.PLACE: {"target_m": True, "hand": False, "speed_mps": False, "hold_s": False},
    Intention.POINT: {"target_m": True, "hand": False, "speed_mps": False, "hold_s": False},
    Intention.INSPECT: {"target_m": True, "hold_s": False, "lean_rad": False},
    Intention.APPROACH: {"to_xy_m": True, "speed_mps": False, "face_xy_m": False},
    Intention.RETREAT: {"to_xy_m": True, "speed_mps": False, "face_xy_m": False},
    Intention.WALK_BY: {"to_xy_m": True, "speed_mps": False, "face_xy_m": False},
    Intention.WAVE: {"hand": False, "speed_mps": False, "duration_s": False},
}

_HAND = {"hand": "right", "speed_mps": 1.0}
STEP_DEFAULTS: dict[Intention, dict[str, object]] = {
    Intention.IDLE: {"duration_s": 2.0},
    Intention.REACH: {**_HAND, "hold_s": 0.5},
    Intention.GRASP: {**_HAND, "hold_s": 0.5, "lift_m": 0.08},
    Intention.HANDOVER: {**_HAND, "hold_s": 1.5},
    Intention.PUSH: {**_HAND, "hold_s": 0.5, "push_m": 0.15},
    Intention.PLACE: {**_HAND, "hold_s": 0.0},
    Intention.POINT: {**_HAND, "hold_s": 1.0},
    Intention.INSPECT: {"hold_s": 1.5, "lean_rad": 0.45},
    Intention.APPROACH: {"speed_mps": 1.2, "face_xy_m": (0.0, 0.0)},
    Intention.RETREAT: {"speed_mps": 1.2},
    Intention.WALK_BY: {"speed_mps": 1.2},
    Intention.WAVE: {"hand": "right", "speed_mps": 1.0, "duration_s": 2.0},
}

_VECTOR_SIZE = {"target_m": 3, "to_xy_m": 2, "face_xy_m": 2, "push_direction": 3}
_RANGES = {
    "duration_s": (0.1, MAX_STEP_TIME_S),
    "hold_s": (0.0, MAX_STEP_TIME_S),
    "lift_m": (0.0, 0.4),
    "push_m": (0.0, 0.5),
    "lean_rad": (0.0, 1.0),
}


def _as_vector(field: str, value: object) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (_VECTOR_SIZE[field],):
        raise HumanParameterError(field, f"must be {_VECTOR_SIZE[field]} numbers, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise HumanParameterError(field, f"must be finite, got {value!r}")
    if np.linalg.norm(arr[:2]) > WORKSPACE_RADIUS_M and field != "push_direction":
        raise HumanParameterError(field, f"{value!r} is more than {WORKSPACE_RADIUS_M} m from the robot base")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class MotionStep:
    """One scripted step of the human's motion.

    Attributes:
        intention: what the person does (its label for every frame of the step).
        hand: ``"left"`` or ``"right"``: the hand a hand intention uses.
        target_m: ``(3,)`` world point [m]: palm-centre target (reach, grasp, handover, push
            contact, place, point at, inspect look-at). Handover defaults to a point between
            the person and the robot, 0.35 m below the shoulder.
        to_xy_m: ``(2,)`` world ground point [m] a walk (approach, retreat, walk_by) ends at.
        face_xy_m: ``(2,)`` world ground point [m] to turn towards after a walk (approach
            defaults to the robot base; retreat and walk_by keep the walking direction).
        speed_mps: peak hand speed of the minimum-jerk moves [m/s] (<= 2.0), or the walking
            cruise speed [m/s] (<= 1.6, ISO 13855) for walks.
        duration_s: idle time after lowering the hands (idle), or waving time (wave) [s].
        hold_s: time the final pose is held [s].
        lift_m: how far a grasp lifts the object [m].
        push_m: how far a push moves the hand [m].
        push_direction: ``(3,)`` world direction of the push (default: the heading).
        lean_rad: forward trunk lean while inspecting [rad].
    """

    intention: Intention
    hand: str | None = None
    target_m: tuple[float, float, float] | None = None
    to_xy_m: tuple[float, float] | None = None
    face_xy_m: tuple[float, float] | None = None
    speed_mps: float | None = None
    duration_s: float | None = None
    hold_s: float | None = None
    lift_m: float | None = None
    push_m: float | None = None
    push_direction: tuple[float, float, float] | None = None
    lean_rad: float | None = None

    def __post_init__(self) -> None:
        try:
            intention = Intention(self.intention)
        except ValueError as e:
            raise HumanParameterError(
                "intention", f"{self.intention!r} is not one of {[i.name for i in Intention]}"
            ) from e
        object.__setattr__(self, "intention", intention)
        allowed = STEP_FIELDS[intention]
        for f in fields(self):
            if f.name == "intention":
                continue
            value = getattr(self, f.name)
            if value is None:
                if allowed.get(f.name, False):
                    raise HumanParameterError(f.name, f"is required for {intention.name}")
                default = STEP_DEFAULTS[intention].get(f.name)
                if default is not None:
                    object.__setattr__(self, f.name, default)
                continue
            if f.name not in allowed:
                raise HumanParameterError(
                    f.name, f"is not used by {intention.name} (it uses: {', '.join(allowed) or 'nothing'})"
                )
            object.__setattr__(self, f.name, self._checked(f.name, value))

    def _checked(self, name: str, value: object) -> object:
        if name == "hand":
            if value not in ("left", "right"):
                raise HumanParameterError("hand", f"must be 'left' or 'right', got {value!r}")
            return value
        if name in _VECTOR_SIZE:
            vec = _as_vector(name, value)
            if name == "push_direction" and np.linalg.norm(vec) < 1e-6:
                raise HumanParameterError(name, "must be a non-zero direction")
            return vec
        if not np.isscalar(value) or not math.isfinite(float(value)):
            raise HumanParameterError(name, f"must be a finite number, got {value!r}")
        x = float(value)
        if name == "speed_mps":
            limit = MAX_WALK_SPEED_MPS if self.intention in WALK_INTENTIONS else MAX_HAND_SPEED_MPS
            if not MIN_SPEED_MPS <= x <= limit:
                raise HumanParameterError(
                    name, f"{x} m/s is outside [{MIN_SPEED_MPS}, {limit}] m/s for {self.intention.name}"
                )
            return x
        lo, hi = _RANGES[name]
        if not lo <= x <= hi:
            raise HumanParameterError(name, f"{x} is outside [{lo}, {hi}]")
        return x


@dataclass(frozen=True)
class HumanStart:
    """Where the human stands at time 0.

    Attributes:
        xy_m: ``(2,)`` world ground point under the pelvis [m].
        heading_rad: body yaw about world z [rad] (0 = facing +x); default: facing the robot base.
    """

    xy_m: tuple[float, float]
    heading_rad: float | None = None

    def __post_init__(self) -> None:
        arr = np.asarray(self.xy_m, dtype=float)
        if arr.shape != (2,) or not np.all(np.isfinite(arr)):
            raise HumanParameterError("xy_m", f"must be 2 finite numbers, got {self.xy_m!r}")
        if np.linalg.norm(arr) > WORKSPACE_RADIUS_M:
            raise HumanParameterError(
                "xy_m", f"{self.xy_m!r} is more than {WORKSPACE_RADIUS_M} m from the robot"
            )
        object.__setattr__(self, "xy_m", (float(arr[0]), float(arr[1])))
        if self.heading_rad is None:
            object.__setattr__(self, "heading_rad", math.atan2(-arr[1], -arr[0]))
        elif not np.isscalar(self.heading_rad) or not math.isfinite(float(self.heading_rad)):
            raise HumanParameterError(
                "heading_rad", f"must be a finite angle in rad, got {self.heading_rad!r}"
            )
        else:
            object.__setattr__(self, "heading_rad", float(self.heading_rad))
