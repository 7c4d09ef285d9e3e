"""The `safe` controller's PFL shield against its SSM shield, tick by tick (no simulation), and the
assessor's verdict on contacts."""

from __future__ import annotations

import numpy as np
import pytest
from loop_driver import DT, LATENCY_S, SPEED_SCALE, Driver, standing_person

from control.controllers import SafeController
from control.ground_truth_ssm import UNPERMITTED_CONTACT_MPS, GroundTruthSeparation
from control.scenario import load_scenario
from control.scenario.build import build_world
from planner.geometry.fixed_surfaces import FixedSurfaces
from robots.cell.contacts import ContactEvent
from robots.panda import HOME_Q_RAD, PANDA_LIMITS


def _drive(task, shield: str, person_x_m: float, ticks: int = 150):  # noqa: F811
    controller = SafeController(
        task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S, shield=shield
    )
    driver = Driver(controller)
    keypoints = standing_person(person_x_m, -0.35)  # beside the pick station
    outs = driver.run(ticks, lambda: (driver.fresh(keypoints),))
    travelled = sum(np.abs(o.setpoint.qd_radps).sum() * DT for o in outs)
    return outs, travelled


def test_pfl_keeps_working_where_ssm_holds(task):  # noqa: F811
    # 1.25 m from the base: the SSM shield holds the whole 5 s (head and body within S_p)
    ssm_outs, ssm_travel = _drive(task, "ssm", 1.25)
    pfl_outs, pfl_travel = _drive(task, "pfl", 1.25)
    assert not any(o.protective_stop for o in ssm_outs + pfl_outs)
    ssm_still = sum(o.status == "holding" for o in ssm_outs)
    pfl_still = sum(o.status == "holding" for o in pfl_outs)
    assert ssm_still > 100 and pfl_still < ssm_still / 2, (ssm_still, pfl_still)
    assert pfl_travel > 1.0 + 1.5 * ssm_travel  # [rad] summed over the joints
    assert any(o.info["pfl_pairs"] > 0 for o in pfl_outs)  # rows the PFL floor relaxed
    assert all(o.info["pfl_pairs"] == 0 for o in ssm_outs)


def test_shields_agree_with_nobody_near(task):  # noqa: F811
    ssm_outs, _ = _drive(task, "ssm", 3.5, ticks=60)
    pfl_outs, _ = _drive(task, "pfl", 3.5, ticks=60)
    for a, b in zip(ssm_outs, pfl_outs, strict=True):
        np.testing.assert_array_equal(a.setpoint.q_rad, b.setpoint.q_rad)


def test_unknown_shield_is_rejected(task):  # noqa: F811
    with pytest.raises(ValueError, match="shield 'iso'"):
        SafeController(
            task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=0.1, shield="iso"
        )


@pytest.fixture(scope="module")
def separation():
    world = build_world(load_scenario("handover"))
    cell = world.cell
    data = cell.new_data(world.q_start_rad)
    import mujoco

    mujoco.mj_forward(cell.model, data)
    limits = world.braking_limits
    gt = GroundTruthSeparation(
        cell, reaction_time_s=0.3, max_acceleration_radps2=limits[0], max_jerk_radps3=limits[1]
    )
    return cell, data, gt


def _event(cell, part: str, toward_mps: float, speed_mps: float | None = None) -> ContactEvent:
    human_geom = next(g for g, o in cell.geom_owner.items() if o.part == part)
    robot_geom = next(g for g in cell.robot_geom_ids if cell.model.geom(g).name.startswith("panda_hand"))
    speed = abs(toward_mps) if speed_mps is None else speed_mps
    return ContactEvent(
        1.0, "operator", part, "panda_hand", np.array([0.5, 0.0, 0.3]), speed, 0.001, speed, 0.001,
        frozenset({part}), frozenset({"panda_hand"}), None, toward_mps, np.array([1.0, 0.0, 0.0]),
        human_geom, robot_geom,
    )  # fmt: skip


def test_contact_verdict_against_the_region_limit(separation):
    cell, data, gt = separation
    slow = gt.judge_contact(data, _event(cell, "left_forearm", 0.15))
    fast = gt.judge_contact(data, _event(cell, "left_forearm", 0.3))
    assert slow["contact_permitted"] and not slow["unsafe"] and fast["unsafe"]
    assert fast["permissible_speed_mps"] == pytest.approx(0.25)  # the ceiling binds on a free forearm
    head_slow = gt.judge_contact(data, _event(cell, "head", 0.05))
    head_fast = gt.judge_contact(data, _event(cell, "head", 0.15))
    assert not head_slow["contact_permitted"]
    assert head_slow["permissible_speed_mps"] == UNPERMITTED_CONTACT_MPS
    assert not head_slow["unsafe"] and head_fast["unsafe"]
    walked_into = gt.judge_contact(data, _event(cell, "torso", 0.0, speed_mps=0.0))
    assert walked_into["robot_at_rest"] and not walked_into["unsafe"]
    assert not fast["robot_at_rest"]


def test_the_loop_is_given_the_cells_surfaces():
    world = build_world(load_scenario("worker_beside"))
    from control.closed_loop import make_controller

    ctrl = make_controller("safe", world, 1 / 30)
    assert ctrl.shield == "pfl" and len(ctrl.law.fixed_surfaces.half_size_m) == len(
        FixedSurfaces.from_cell(world.cell).half_size_m
    )
    assert make_controller("ssm-stop", world, 1 / 30).shield == "ssm"
    assert PANDA_LIMITS.qd_max_radps.shape == (7,)


@pytest.mark.slow
def test_the_loop_takes_the_perceptions_position_uncertainty(task):  # noqa: F811
    world = build_world(load_scenario("worker_beside"))
    from control.closed_loop import make_controller

    ctrl = make_controller("safe", world, 1 / 30)  # emulated: the stack's Z_d
    assert ctrl.params.occupancy.position_uncertainty_m == world.perception.position_uncertainty_m == 0.05
    wide = SafeController(
        task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S,
        position_uncertainty_m=0.45,
    )  # fmt: skip
    assert wide.params.occupancy.position_uncertainty_m == wide.params.ssm.human_uncertainty_m == 0.45
    with pytest.raises(ValueError, match="position_uncertainty_m"):
        SafeController(
            task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S,
            position_uncertainty_m=-0.1,
        )  # fmt: skip
    # the same person beside the pick station, a less certain perception: the robot moves less
    keypoints = standing_person(1.25, -0.35)
    travelled = []
    for controller in (
        SafeController(
            task, HOME_Q_RAD, period_s=DT, speed_scale=SPEED_SCALE, perception_latency_s=LATENCY_S
        ),
        wide,
    ):
        driver = Driver(controller)
        outs = driver.run(150, lambda d=driver: (d.fresh(keypoints),))
        travelled.append(sum(np.abs(o.setpoint.qd_radps).sum() * DT for o in outs))
    assert travelled[1] < travelled[0]


def test_a_person_within_s_p_counts_as_perceived_only_with_a_fresh_estimate_on_them():
    from loop_driver import estimate

    from control.metrics import PERCEIVED_MAX_AGE_S, perceived

    truth = standing_person(1.2, 0.0)
    on_them = estimate(10.0, truth)
    assert perceived(truth, (on_them,), 10.0 + PERCEIVED_MAX_AGE_S)
    assert not perceived(truth, (on_them,), 10.0 + PERCEIVED_MAX_AGE_S + 0.05)  # stale
    assert not perceived(truth, (estimate(10.0, standing_person(1.2, 1.5)),), 10.0)  # someone else
    assert not perceived(truth, (), 10.0)


def test_the_assessor_names_the_people_within_s_p(separation):
    cell, data, gt = separation
    sample = gt.sample(data, 0.0, data.qpos[:7].copy(), np.zeros(7), np.zeros(7))
    assert set(sample.people_within_sp) <= {"operator"}
    assert bool(sample.people_within_sp) == (sample.ssm_margin_m < 0.0)
