"""Every bundled scenario: its scene steps cleanly, `agorp run` writes its files, a seed replays."""

import json

import mujoco
import numpy as np
import pytest

from control.replay import replay_run_log
from control.runner import run_scenario
from control.scenario import bundled_scenarios, load_scenario
from control.scenario.build import build_world
from robots.interface import JointSetpoint
from robots.panda import PANDA_LIMITS
from robots.simulation import CellSimulator, MujocoRobot

SCENARIOS = sorted(bundled_scenarios())
REQUIRED_METRICS = {
    "collisions": int,
    "min_separation_m": float,
    "ssm_violation_s": float,
    "unsafe_contacts": int,
    "pfl_violation_s": float,
    "pfl_body_parts": dict,
    "protective_stops": int,
    "tasks_completed": int,
    "task_completion_s": (float, type(None)),
    "sim_duration_s": float,
    "wall_time_s": float,
    "realtime_factor": float,
    "scenario": str,
    "seed": int,
}
MACHINE_DEPENDENT = {"wall_time_s", "realtime_factor"}


def _run(name, out_dir, **overrides):
    path = bundled_scenarios()[name]
    return run_scenario(
        load_scenario(path), scenario_text=path.read_text(), out_dir=out_dir, progress=False, **overrides
    )


@pytest.mark.parametrize("name", SCENARIOS)
def test_scene_steps_one_second_of_random_commands_without_warnings(name):
    world = build_world(load_scenario(name))
    cell = world.cell
    data = cell.new_data(world.q_start_rad)
    robot = MujocoRobot(cell, data)
    sim = CellSimulator(
        cell, data, robot, {n: m.keypoints for n, m in world.motions.items()}, world.contact_monitor
    )
    rng = np.random.default_rng(0)
    q = world.q_start_rad.copy()
    for k in range(30):  # 1 s of random jumps of up to 0.05 rad per tick
        q = np.clip(q + rng.uniform(-0.05, 0.05, 7), PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad)
        robot.send(JointSetpoint((k + 1) / 30, q, np.zeros(7), np.zeros(7)))
        sim.advance(40)
    assert sim.steps == 1200
    warnings = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))}
    assert all(n == 0 for n in warnings.values()), warnings
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


@pytest.mark.parametrize("name", SCENARIOS)
def test_run_writes_metrics_and_log_and_is_deterministic(name, tmp_path, scenario_metrics):
    first = _run(name, tmp_path / "a")
    second_metrics = scenario_metrics(name)  # the same run without a log (shared with the safety tests)
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    for key, kind in REQUIRED_METRICS.items():
        assert isinstance(metrics[key], kind), (key, metrics[key])
    assert metrics["scenario"] == name and metrics["controller"] == load_scenario(name).controller.kind
    assert (tmp_path / "a" / "run.mcap").stat().st_size > 10_000
    same = {k: v for k, v in first.metrics.items() if k not in MACHINE_DEPENDENT}
    again = {k: v for k, v in second_metrics.items() if k not in MACHINE_DEPENDENT}
    assert json.dumps(same) == json.dumps(again)  # identical to the last digit


def test_nominal_controller_collides_somewhere(tmp_path):
    """The unsafe baseline must hit the reaching worker, or the safety tests could not fail."""
    metrics = _run("shared_reach", tmp_path, controller="nominal").metrics
    assert metrics["collisions"] >= 1 and metrics["collisions_above_0p1_mps"] >= 1
    assert metrics["min_separation_m"] <= 0.0 and metrics["ssm_violation_s"] > 0.0
    assert metrics["unsafe_contacts"] >= 1 and metrics["pfl_violation_s"] > 0.0
    for contact in metrics["contacts"]:
        # the collision reflex stops the arm: the mannequin does not drag it on after onset
        assert contact["max_robot_speed_mps"] <= contact["robot_speed_mps"] + 0.02, contact
        assert contact["unsafe"] and not contact["robot_at_rest"]


def test_replay_reproduces_every_tick(tmp_path):
    result = _run("two_people", tmp_path, duration_s=6.0)
    report = replay_run_log(result.log_path)
    assert report.identical, report.summary()
    assert report.messages >= 6 * 30 * 5  # five topics per tick


def test_seed_drives_the_human_and_perception():
    scenario = load_scenario("shelf_occlusion")
    ground_truth = scenario.perception.model_copy(update={"source": "ground_truth"})
    scenario = scenario.model_copy(update={"perception": ground_truth})  # pull-based: observe() alone
    a = build_world(scenario)
    b = build_world(scenario.model_copy(update={"seed": scenario.seed + 1}))
    t = np.arange(0, 4.0, 0.1)  # the idle step: seeded sway
    assert not np.array_equal(a.motions["worker"].keypoints(t), b.motions["worker"].keypoints(t))
    stamps_a = [a.perception.observe(k / 30)[0].stamp_s for k in range(10, 200)]
    stamps_b = [b.perception.observe(k / 30)[0].stamp_s for k in range(10, 200)]
    assert stamps_a != stamps_b  # 5 % dropouts fall on other frames
    again = build_world(scenario)
    assert np.array_equal(a.motions["worker"].keypoints(t), again.motions["worker"].keypoints(t))
