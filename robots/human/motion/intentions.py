"""The 12 intention classes, in the fixed order of the intention classifier's output.

The AGORP paper names reach, handover, push, grasp and idle; the other seven are chosen for
collaborative manipulation at a workbench shared with a robot arm. The integer value of each
member is its index in ``HumanEstimate.intention_probs (12,)``; never reorder.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["Intention", "NUM_INTENTIONS", "INTENTION_DEFINITIONS"]


class Intention(IntEnum):
    """What the person is doing (classifier output index)."""

    IDLE = 0
    REACH = 1
    GRASP = 2
    HANDOVER = 3
    PUSH = 4
    PLACE = 5
    POINT = 6
    INSPECT = 7
    APPROACH = 8
    RETREAT = 9
    WALK_BY = 10
    WAVE = 11


NUM_INTENTIONS = len(Intention)

INTENTION_DEFINITIONS: dict[Intention, str] = {
    Intention.IDLE: (
        "Stands in place with both hands lowered, swaying and breathing slightly; any raised "
        "hand is first lowered; typically 1-10 s."
    ),
    Intention.REACH: (
        "Moves one hand (left or right) on a minimum-jerk path to a target point, leaning the "
        "torso forward if the point is far, and holds it there; typically 0.5-1.5 s plus the hold."
    ),
    Intention.GRASP: (
        "Reaches one hand to an object, pauses to close the hand, and lifts the object a few "
        "centimetres, holding it; typically 1.5-3 s."
    ),
    Intention.HANDOVER: (
        "Extends one hand, holding an object, to a point in the space between the person and the "
        "robot and holds it there for the robot to take; typically 1-4 s."
    ),
    Intention.PUSH: (
        "Brings one hand to a contact point and moves it forward along a line by 0.1-0.3 m "
        "while leaning the body into the push, then holds; typically 1.5-3 s."
    ),
    Intention.PLACE: (
        "Carries one hand to above a target point, lowers it onto the point, pauses to release "
        "and withdraws the hand to the side of the body; typically 2-4 s."
    ),
    Intention.POINT: (
        "Raises one arm almost straight towards a target and looks at it, holds, then lowers "
        "the arm; typically 1.5-3 s."
    ),
    Intention.INSPECT: (
        "Leans the torso forward with both hands lowered and looks down at a target point, "
        "holds, then straightens up; typically 2-5 s."
    ),
    Intention.APPROACH: (
        "Turns towards a goal closer to the robot, walks there (up to 1.6 m/s), stops and turns "
        "to face the robot; typically 1-5 s."
    ),
    Intention.RETREAT: (
        "Turns away and walks to a goal farther from the robot, stopping there with its back "
        "to the robot or facing the walking direction; typically 1-5 s."
    ),
    Intention.WALK_BY: (
        "Walks past the robot's cell along a path without turning towards or interacting with "
        "it; typically 2-8 s."
    ),
    Intention.WAVE: (
        "Raises one hand beside the head and waves it side to side (about 1.5 Hz, +-0.1 m), "
        "then lowers it; typically 1.5-4 s."
    ),
}
