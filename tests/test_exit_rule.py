"""The monitor's exit rule (`control.monitor.has_left`): which stale tracks have left the zone."""

from __future__ import annotations

import numpy as np

from agorp.estimate import NUM_INTENTIONS, HumanEstimate
from control.monitor import MonitorParams, has_left

PARAMS = MonitorParams()  # exit 2.0 m, 5 measured joints, inferred joints 0.7 m nearer at most


def person_at(x_m: float, occluded=(), inferred_x_m: float | None = None, missing=()) -> HumanEstimate:
    """A skeleton whose joints all lie at x = `x_m` (spread in y and z), the joints `occluded`
    inferred at `inferred_x_m` instead, the joints `missing` not located (NaN)."""
    kp = np.column_stack([np.full(17, x_m), np.linspace(-0.2, 0.2, 17), np.linspace(-0.8, 0.8, 17)])
    hidden = np.zeros(17, dtype=bool)
    hidden[list(occluded)] = True
    if inferred_x_m is not None:
        kp[hidden, 0] = inferred_x_m
    kp[list(missing)] = np.nan
    return HumanEstimate(
        1.0, kp, np.ones(17), hidden, np.full((17, 3), np.nan),
        np.full(NUM_INTENTIONS, 1.0 / NUM_INTENTIONS), 0, "test",
    )  # fmt: skip


def test_a_person_measured_beyond_the_exit_distance_has_left():
    assert has_left(person_at(2.5), PARAMS)


def test_a_person_measured_within_the_exit_distance_has_not_left():
    assert not has_left(person_at(1.9), PARAMS)


def test_too_few_located_joints_do_not_show_a_person_leaving():
    """Cut off at the image border: 4 located joints (the others NaN) are too few to trust."""
    assert not has_left(person_at(3.0, missing=range(4, 17)), PARAMS)
    assert has_left(person_at(3.0, missing=range(5, 17)), PARAMS)


def test_inferred_joints_count_as_measured_only_within_an_arm_of_the_body():
    """A hidden joint the temporal model placed 1.0 m nearer than the measured body (1.6 m from
    the base, 0.4 m inside the exit distance) is a guess within the 0.7 m margin's bound: the
    person has left; one placed at 1.2 m (0.8 m inside) could be a real reach: not left."""
    assert has_left(person_at(2.6, occluded=(9, 10), inferred_x_m=1.6), PARAMS)
    assert not has_left(person_at(2.6, occluded=(9, 10), inferred_x_m=1.2), PARAMS)


def test_a_person_mostly_inferred_has_left_when_the_measured_joints_are_far():
    """three measured joints 3.2 m away, the rest inferred at 2.1 m (two_people's inspector
    walking off behind the table): left."""
    assert has_left(person_at(3.2, occluded=range(3, 17), inferred_x_m=2.1), PARAMS)
    assert not has_left(person_at(1.9, occluded=range(3, 17), inferred_x_m=2.1), PARAMS)


def test_with_nothing_measured_every_joint_must_be_beyond_the_exit_distance():
    """All 17 joints inferred (no measured body to bound them): the margin does not apply."""
    assert not has_left(person_at(3.0, occluded=range(17), inferred_x_m=1.6), PARAMS)
    assert has_left(person_at(3.0, occluded=range(17), inferred_x_m=2.1), PARAMS)
