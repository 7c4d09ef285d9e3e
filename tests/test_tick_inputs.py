"""The safety tick builds its QP inputs unchecked (`QpInputs.unchecked`); every tick's inputs of a
drive past a person must still pass the checks of construction."""

from __future__ import annotations

import numpy as np
import pytest
from loop_driver import DT, LATENCY_S, SPEED_SCALE, Driver, estimate, standing_person

import control.command_laws as command_laws
from control.controllers import SafeController, SsmStopController
from control.qp import QpInputs
from control.qp.errors import InvalidQpInputs
from robots.panda import HOME_Q_RAD


@pytest.mark.parametrize("shield", ["pfl", "ssm"])
def test_every_tick_builds_inputs_that_pass_the_checks(task, monkeypatch, shield):  # noqa: F811
    built: list[QpInputs] = []
    unchecked = QpInputs.unchecked

    def recording(**values):
        built.append(unchecked(**values))
        return built[-1]

    monkeypatch.setattr(command_laws.QpInputs, "unchecked", staticmethod(recording))
    controller = SafeController(
        task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S, shield=shield
    )
    driver = Driver(controller)
    keypoints = standing_person(1.25, -0.35)  # beside the pick station: rows of every kind
    outs = driver.run(90, lambda: (driver.fresh(keypoints),))
    assert not any(o.protective_stop for o in outs), [o.reasons for o in outs if o.reasons][:1]
    assert len(built) == 90 and max(b.n_pairs for b in built) > 100
    for inputs in built:
        checked = inputs.checked()
        np.testing.assert_array_equal(checked.J_point, inputs.J_point)


def test_unchecked_inputs_with_a_bad_field_fail_the_checks():
    inputs = QpInputs.unchecked(
        q_rad=HOME_Q_RAD, qd_radps=np.zeros(7), dt_s=DT, J_task=np.zeros((6, 7)),
        twist_task=np.full(6, np.nan), q_posture_rad=HOME_Q_RAD,
    )  # fmt: skip
    with pytest.raises(InvalidQpInputs, match="twist_task"):
        inputs.checked()
    with pytest.raises(TypeError, match="missing field 'qd_radps'"):
        QpInputs.unchecked(q_rad=HOME_Q_RAD)


@pytest.mark.parametrize("controller_cls", [SafeController, SsmStopController])
def test_people_sensed_at_different_times_are_one_occupancy(task, controller_cls):  # noqa: F811
    """After a lost frame or a latency spike, two people's newest frames have different sense
    times: both controllers take them together (ssm-stop once raised here and stopped)."""
    controller = controller_cls(
        task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S
    )
    driver = Driver(controller)
    near, far = standing_person(1.3, -0.35), standing_person(2.5, 1.0)
    outs = driver.run(
        30,
        lambda: (driver.fresh(near), estimate(driver.now_s - LATENCY_S - 0.2, far, track_id=1)),
    )
    assert not any(o.protective_stop for o in outs), [o.reasons for o in outs if o.reasons][:1]
