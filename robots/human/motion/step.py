"""One step of a scripted human motion, and where the human starts.

A :class:`MotionStep` names an :class:`Intention` and the few parameters that intention uses
(``STEP_FIELDS`` lists them per intention; giving any other field is an error, so a typo in a
scenario file is caught). Omitted optional fields take the defaults in ``STEP_DEFAULTS``.
All positions are in the world frame (z up, origin at the robot base), metres.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Annotated, Any, Literal, Self

import numpy as np
from pydantic import AfterValidator, BeforeValidator, Field, model_validator

from robots.config_model import FieldError, FiniteFloat, config_model, named_field, vector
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

_config = config_model(named_field(HumanParameterError, owner=False))


def _intention(value: Any) -> Any:
    """An ``Intention`` given by its number as the ``Intention`` itself."""
    if isinstance(value, int) and not isinstance(value, bool | Intention):
        try:
            return Intention(value)
        except ValueError:
            raise ValueError(f"is not one of {[i.name for i in Intention]}") from None
    return value


def _in_workspace(point: tuple[float, ...]) -> tuple[float, ...]:
    if np.linalg.norm(point[:2]) > WORKSPACE_RADIUS_M:
        raise ValueError(f"is more than {WORKSPACE_RADIUS_M} m from the robot base")
    return point


def _non_zero(direction: tuple[float, ...]) -> tuple[float, ...]:
    if np.linalg.norm(direction) < 1e-6:
        raise ValueError("must be a non-zero direction")
    return direction


StepIntention = Annotated[Intention, BeforeValidator(_intention)]
Hand = Literal["left", "right"]
WorldPoint = Annotated[vector(3), AfterValidator(_in_workspace)]  # [m]
GroundPoint = Annotated[vector(2), AfterValidator(_in_workspace)]  # [m]
Direction = Annotated[vector(3), AfterValidator(_non_zero)]
StepTime = Annotated[float, Field(ge=0.1, le=MAX_STEP_TIME_S)]  # [s]
HoldTime = Annotated[float, Field(ge=0.0, le=MAX_STEP_TIME_S)]  # [s]
Lift = Annotated[float, Field(ge=0.0, le=0.4)]  # [m]
PushDistance = Annotated[float, Field(ge=0.0, le=0.5)]  # [m]
Lean = Annotated[float, Field(ge=0.0, le=1.0)]  # [rad]


@_config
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

    intention: StepIntention
    hand: Hand | None = None
    target_m: WorldPoint | None = None
    to_xy_m: GroundPoint | None = None
    face_xy_m: GroundPoint | None = None
    speed_mps: FiniteFloat | None = None
    duration_s: StepTime | None = None
    hold_s: HoldTime | None = None
    lift_m: Lift | None = None
    push_m: PushDistance | None = None
    push_direction: Direction | None = None
    lean_rad: Lean | None = None

    @model_validator(mode="after")
    def _fields_of_the_intention(self) -> Self:
        """The intention's required fields are given, no other is; its speed limit; its defaults."""
        intention = self.intention
        allowed = STEP_FIELDS[intention]
        for f in fields(self):
            if f.name == "intention":
                continue
            if getattr(self, f.name) is None:
                if allowed.get(f.name, False):
                    raise FieldError(f.name, f"is required for {intention.name}")
            elif f.name not in allowed:
                raise FieldError(
                    f.name, f"is not used by {intention.name} (it uses: {', '.join(allowed) or 'nothing'})"
                )
        if self.speed_mps is not None:
            limit = MAX_WALK_SPEED_MPS if intention in WALK_INTENTIONS else MAX_HAND_SPEED_MPS
            if not MIN_SPEED_MPS <= self.speed_mps <= limit:
                raise FieldError(
                    "speed_mps",
                    f"{self.speed_mps} m/s is outside [{MIN_SPEED_MPS}, {limit}] m/s for {intention.name}",
                )
        for name, default in STEP_DEFAULTS[intention].items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, default)
        return self


@_config
class HumanStart:
    """Where the human stands at time 0.

    Attributes:
        xy_m: ``(2,)`` world ground point under the pelvis [m].
        heading_rad: body yaw about world z [rad] (0 = facing +x); default: facing the robot base.
    """

    xy_m: GroundPoint
    heading_rad: FiniteFloat | None = None

    @model_validator(mode="after")
    def _facing_the_robot_by_default(self) -> Self:
        if self.heading_rad is None:
            object.__setattr__(self, "heading_rad", math.atan2(-self.xy_m[1], -self.xy_m[0]))
        return self
