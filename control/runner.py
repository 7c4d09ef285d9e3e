"""`run_scenario`: the closed loop in MuJoCo, from a validated scenario to metrics and a log.

One control tick (30 Hz by default), in order:
  1. read the robot state and the humans' ground truth at the tick time t;
  2. ask perception what it has delivered by t (sensed earlier, by the latency);
  3. the controller decides the setpoint for t + T;
  4. the assessor's separation check on the true state (metrics only);
  5. log everything; send the setpoint; step the physics to t + T (40 steps at 1.2 kHz).

SIGINT (Ctrl-C) or SIGTERM during the loop ends the run at the next tick boundary, as if its
duration had been the ticks run: the log is closed properly, with an ``interrupted`` metadata
record (``at_s``, ``signal``) that `agorp replay` replays up to, and ``metrics.json`` carries
``interrupted_at_s`` and ``interrupted_by``. A second signal during the same tick stops at once
(KeyboardInterrupt).
"""

from __future__ import annotations

import json
import platform
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from agorp.estimate import HumanEstimate, torso_centre
from agorp.files import write_text_atomically
from control.controllers import CONTROLLERS
from control.coverage import require_coverage
from control.ground_truth_ssm import GroundTruthSeparation
from control.loop import SafetyLoop
from control.metrics import SHARED_WORKSPACE_RADIUS_M, MetricsAccumulator
from control.profiling import StageClock
from control.runlog import RunLogWriter
from control.scenario import Scenario
from control.scenario.build import World, build_world
from control.scenario.loader import with_overrides
from control.scenario.schema import PerceptionSpec
from control.scene_view import LoopSceneView
from planner.geometry.fixed_surfaces import FixedSurfaces
from robots.human.motion import Intention
from robots.interface import JointSetpoint
from robots.simulation import CellSimulator, MujocoRobot

__all__ = ["RUN_FILES", "RunResult", "run_scenario"]

# what a run writes into its folder
METRICS_FILE, RUN_LOG_FILE, TIMING_FILE = "metrics.json", "run.mcap", "timing.json"
RUN_FILES = (METRICS_FILE, RUN_LOG_FILE, TIMING_FILE)

WRISTS = [9, 10]  # COCO left and right wrist
CALIBRATED_EMULATION = "emulated-calibrated"
AGORP_RATE_HZ = 15.0  # the agorp source's frame rate: its temporal half was trained on 15 Hz sequences
# controller statuses that mean the task is slowed or stopped for a person
YIELDING_STATUSES = frozenset({"yielding", "holding", "protective_stop", "collision_reflex", "failsafe"})


class _StopRequests:
    """Notes SIGINT / SIGTERM while the loop runs (the main thread only; a signal the process
    ignores, as a background job ignores SIGINT, stays ignored), for the loop to act on at its next
    tick boundary; a second one raises KeyboardInterrupt at once."""

    def __init__(self) -> None:
        self.signal: str | None = None
        self._previous: dict = {}

    def _note(self, signum, _frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum).name

    def install(self) -> _StopRequests:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(sig) is not signal.SIG_IGN:  # an ignored signal stays ignored
                    self._previous[sig] = signal.signal(sig, self._note)
        return self

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


@dataclass(frozen=True)
class RunResult:
    """Metrics (also in metrics.json), the log path, wall time per loop stage [s], and the
    perception source's own per-stage wall time [s] and frame count (sources that time themselves,
    e.g. `agorp`: render, detection, crops, temporal; else empty)."""

    metrics: dict
    metrics_path: Path
    log_path: Path | None
    stage_wall_s: dict[str, float]
    perception_stage_s: dict[str, float]
    perception_frames: int


def _contact_onset(event) -> dict:
    return {
        "stamp_s": event.stamp_s,
        "human": event.human,
        "body_part": event.body_part,
        "robot_link": event.robot_link,
        "position_world_m": event.position_world_m.tolist(),
        "robot_speed_mps": event.robot_speed_mps,
    }


def _contact_summary(event) -> dict:
    return {
        **_contact_onset(event),
        "end_s": event.end_s,
        "max_robot_speed_mps": event.max_robot_speed_mps,
        "max_penetration_m": event.max_penetration_m,
        "body_parts": sorted(event.body_parts),
        "robot_links": sorted(event.robot_links),
    }


def _versions() -> dict[str, str]:
    import pinocchio
    import ruckig  # noqa: F401

    return {
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
    }


# a person counts as perceived by an estimate sensed at most this long ago [s] (the monitor's
# staleness limit) whose torso centre is within this distance of theirs [m] (a person's width
# plus the model's gross errors; an estimate of someone else is farther)
PERCEIVED_MAX_AGE_S = 0.5
PERCEIVED_WITHIN_M = 1.0


def perceived(keypoints_world_m: np.ndarray, estimates: tuple[HumanEstimate, ...], now_s: float) -> bool:
    """Whether a person with true (17, 3) joints [m] has a fresh estimate among ``estimates`` (the
    controller's input at ``now_s`` [s]): sensed at most ``PERCEIVED_MAX_AGE_S`` ago, torso
    centres at most ``PERCEIVED_WITHIN_M`` apart."""
    centre = torso_centre(keypoints_world_m)
    return any(
        now_s - e.stamp_s <= PERCEIVED_MAX_AGE_S
        and float(np.linalg.norm(torso_centre(e.keypoints_world_m) - centre)) <= PERCEIVED_WITHIN_M
        for e in estimates
    )


def _make_controller(name: str, world: World, period_s: float):
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; valid: {sorted(CONTROLLERS)}")
    cls = CONTROLLERS[name]
    safety = (
        {
            "shield": world.scenario.controller.shield,
            "fixed_surfaces": FixedSurfaces.from_cell(world.cell),
            "position_uncertainty_m": world.perception.position_uncertainty_m,
        }
        if issubclass(cls, SafetyLoop)
        else {}
    )
    return cls(
        world.task,
        world.q_start_rad,
        period_s=period_s,
        speed_scale=world.scenario.robot.task.speed_scale,
        perception_latency_s=world.perception.latency_s,
        **safety,
    )


def perception_override(scenario: Scenario, source: str) -> PerceptionSpec:
    """The scenario's perception with `source` instead of its own, keeping its camera, noise and
    dropouts. `emulated-calibrated` is the emulated source with the error model fitted to the
    shipped AGORP model (`calibration: agorp`). `agorp` runs at 15 Hz (the rate its temporal half
    was trained at) with the latency of the top-down pipeline's Orin budget (`budget:
    orin-topdown`); the others keep the scenario's rate and latency."""
    spec = scenario.perception.model_dump(exclude={"budget", "weights", "calibration"})
    if source == CALIBRATED_EMULATION:
        source, spec["calibration"] = "emulated", "agorp"
    spec["source"] = source
    if source == "agorp" and scenario.perception.source != "agorp":
        spec.pop("latency_s")
        spec.update(rate_hz=AGORP_RATE_HZ, budget="orin-topdown")
    elif scenario.perception.source == "agorp":
        spec["weights"] = scenario.perception.weights if source == "agorp" else None
    return PerceptionSpec.model_validate({k: v for k, v in spec.items() if v is not None or k == "camera"})


def run_scenario(
    scenario: Scenario,
    *,
    scenario_text: str,
    out_dir: Path,
    controller: str | None = None,
    seed: int | None = None,
    duration_s: float | None = None,
    progress: bool = True,
    write_log: bool = True,
    perception: str | None = None,
    shield: str | None = None,
    allow_blind_spots: bool = False,
) -> RunResult:
    """Run `scenario` in closed loop; writes `out_dir/metrics.json` and `out_dir/run.mcap`.

    `controller`, `seed`, `duration_s`, `perception` (a source name, see `perception_override`)
    and `shield` ("ssm" or "pfl", the `safe` controller's) override the scenario's own values.
    A perceiving camera that leaves part of the floor in reach unseen (`control.coverage`) refuses
    the run (`ScenarioError`) unless `allow_blind_spots`; the blind area is in the metrics.
    """
    overrides = {}
    if seed is not None:
        overrides["seed"] = seed
    if duration_s is not None:
        overrides["duration_s"] = duration_s
    controller_update = {"kind": controller, "shield": shield}
    controller_update = {k: v for k, v in controller_update.items() if v is not None}
    if controller_update:
        overrides["controller"] = {**scenario.controller.model_dump(), **controller_update}
    perception_override_name = perception or ""
    if perception is not None:
        overrides["perception"] = perception_override(scenario, perception)
    scenario = with_overrides(scenario, overrides, origin="command-line override")
    world = build_world(scenario)  # a scenario refused here leaves nothing on disk
    period_s = 1.0 / scenario.controller.rate_hz
    coverage = require_coverage(world, period_s, allow_blind_spots)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cell = world.cell
    substeps = int(round(scenario.simulation.physics_rate_hz / scenario.controller.rate_hz))
    n_ticks = int(round(scenario.duration_s / period_s))

    data = cell.new_data(world.q_start_rad)
    robot = MujocoRobot(cell, data)
    sim = CellSimulator(
        cell,
        data,
        robot,
        {name: m.keypoints for name, m in world.motions.items()},
        world.contact_monitor,
        steps_per_tick=substeps,
    )
    perception = world.perception
    ctrl = _make_controller(scenario.controller.kind, world, period_s)
    ctrl_shield = getattr(ctrl, "shield", None)  # the safety loops'; None for nominal
    limits = world.braking_limits
    separation = GroundTruthSeparation(
        cell,
        reaction_time_s=world.ssm_params.reaction_time_s + perception.latency_s + period_s,
        max_acceleration_radps2=limits[0],
        max_jerk_radps3=limits[1],
        params=world.ssm_params,
    )
    metrics = MetricsAccumulator(
        scenario.name,
        scenario.seed,
        ctrl.name,
        period_s,
        tasks_required=scenario.robot.task.cycles,
        shield=ctrl_shield,
    )
    judgements: dict[tuple[float, str], dict] = {}  # PFL verdict per contact (onset, human)
    names = list(world.motions)
    visibility_masks: dict[str, np.ndarray] = {}
    perception_faults: list[str] = []  # frames the source failed to sense (delivered nothing)
    scene_view = LoopSceneView(cell, data, tuple(names), world.visibility, world.perception_camera)
    tcp_site = cell.model.site("panda_hand_tcp").id
    velocity6 = np.zeros(6)

    log = None
    if write_log:
        log = RunLogWriter(
            out_dir / RUN_LOG_FILE,
            scenario_text=scenario_text,
            metadata={
                "scenario": scenario.name,
                "seed": scenario.seed,
                "controller": ctrl.name,
                "shield": ctrl_shield,
                "duration_s": scenario.duration_s,
                "perception": scenario.perception.source,
                "perception_override": perception_override_name,
                "format": "agorp-run-log/1",
                **_versions(),
            },
        )
    else:  # the run is built: no earlier log stays beside this run's metrics
        (out_dir / RUN_LOG_FILE).unlink(missing_ok=True)
    last = JointSetpoint(0.0, world.q_start_rad.copy(), np.zeros(7), np.zeros(7))
    clock = StageClock()
    wall_start = time.perf_counter()
    ticks = tqdm(
        range(n_ticks), desc=scenario.name, unit="tick", disable=not progress, mininterval=0.5, leave=False
    )
    ticks_run = n_ticks
    stop = _StopRequests().install()
    try:
        for k in ticks:
            if stop.signal is not None and k > 0:  # at a tick boundary, after at least one tick
                ticks_run = k
                break
            t = k * period_s
            clock.restart()
            sim.pose_humans()
            clock.lap("human_motion")
            mujoco.mj_kinematics(cell.model, data)
            mujoco.mj_comPos(cell.model, data)
            state = robot.read_state()
            clock.lap("kinematics")
            truth = sim.human_keypoints()
            true_intention = {n: int(world.motions[n].intention(np.array([t]))[0]) for n in names}
            if perception.is_frame_time(t):
                try:
                    perception.sense(t, scene_view.at(t, truth, true_intention))
                except Exception as e:  # noqa: BLE001 - a failed frame is a lost frame, never a crashed loop
                    perception_faults.append(f"t={t:.3f} s: {type(e).__name__}: {e}")
                visibility_masks = scene_view.visible_masks
            estimates = perception.observe(t)
            clock.lap("perception")
            out = ctrl.step(t, state, estimates)
            clock.lap("controller")
            sample = separation.sample(data, t, last.q_rad, last.qd_radps, last.qdd_radps2)
            mujoco.mj_objectVelocity(cell.model, data, mujoco.mjtObj.mjOBJ_SITE, tcp_site, velocity6, 0)
            tcp_speed = float(np.linalg.norm(velocity6[3:]))
            wrists = [kp[WRISTS] for kp in truth.values()]
            metrics.add_tick(
                min_distance_m=sample.min_distance_m,
                ssm_margin_m=sample.ssm_margin_m,
                ssm_violation=sample.violation,
                tcp_speed_mps=tcp_speed,
                protective_stop=out.protective_stop,
                stop_reasons=tuple(out.reasons),
                yielding=out.status in YIELDING_STATUSES,
                hand_in_workspace=any(
                    np.linalg.norm(w, axis=1).min() < SHARED_WORKSPACE_RADIUS_M for w in wrists
                ),
                stamp_s=t,
                pfl_violation=sample.pfl_violation,
                pfl_body_part=sample.pfl_body_part,
                unperceived=any(not perceived(truth[n], estimates, t) for n in sample.people_within_sp),
            )
            if out.completed_cycle:
                metrics.add_task_cycle(out.setpoint.stamp_s)
            if out.status == "failsafe":
                metrics.shield_rejections += 1
            clock.lap("separation_metrics")
            if log is not None:
                log.write(
                    "/robot/state",
                    t,
                    {
                        "stamp_s": t,
                        "q_rad": state.q_rad,
                        "qd_radps": state.qd_radps,
                        "tcp_world_m": data.site_xpos[tcp_site],
                        "collision_reflex": state.collision_reflex,
                    },
                )
                log.write(
                    "/robot/command",
                    t,
                    {
                        "stamp_s": out.setpoint.stamp_s,
                        "q_rad": out.setpoint.q_rad,
                        "qd_radps": out.setpoint.qd_radps,
                        "qdd_radps2": out.setpoint.qdd_radps2,
                        "controller": ctrl.name,
                        "status": out.status,
                        "waypoint": out.waypoint,
                        "stop_reasons": list(out.reasons),
                    },
                )
                log.write(
                    "/human/ground_truth",
                    t,
                    {
                        "stamp_s": t,
                        "humans": [
                            {
                                "name": n,
                                "keypoints_world_m": truth[n],
                                "intention": Intention(true_intention[n]).name,
                                "visible_to_camera": visibility_masks.get(n),
                            }
                            for n in names
                        ],
                    },
                )
                log.write(
                    "/perception/estimates",
                    t,
                    {"stamp_s": t, "source": perception.name, "estimates": [e.to_dict() for e in estimates]},
                )
                log.write("/safety/separation", t, sample.to_dict())
                if out.info and "shield" in out.info:
                    log.write("/safety/shield", t, {"stamp_s": t, **out.info["shield"]})
            clock.lap("logging")
            robot.send(out.setpoint)
            last = out.setpoint
            n_events = world.contact_monitor.human_contact_count
            sim.advance(substeps)
            clock.lap("physics")
            if world.contact_monitor.human_contact_count > n_events:
                for event in world.contact_monitor.events[n_events:]:
                    verdict = separation.judge_contact(data, event)
                    judgements[(event.stamp_s, event.human)] = verdict
                    if log is not None:
                        log.write("/sim/contacts", event.stamp_s, {**_contact_onset(event), **verdict})
    finally:
        stop.restore()
        ticks.close()
        scene_view.close()
        if log is not None:
            if stop.signal is not None:
                log.add_metadata("interrupted", {"at_s": repr(ticks_run * period_s), "signal": stop.signal})
            log.close()
    wall_time_s = time.perf_counter() - wall_start
    metrics.contacts = [
        {**_contact_summary(e), **judgements.get((e.stamp_s, e.human), {})}
        for e in world.contact_monitor.events
    ]
    metrics.robot_scene_contacts = world.contact_monitor.scene_contact_count
    ran_s = ticks_run * period_s
    result = metrics.as_dict(sim_duration_s=ran_s, wall_time_s=wall_time_s)
    result["perception_faults"] = len(perception_faults)
    # floor in reach the perceiving camera does not see [m^2] (None: no camera; control.coverage)
    result["blind_spot_m2"] = None if coverage is None else coverage.blind_m2
    result["perception_first_fault"] = perception_faults[0] if perception_faults else None
    if stop.signal is not None:
        result["interrupted_at_s"] = ran_s
        result["interrupted_by"] = stop.signal
    metrics_path = out_dir / METRICS_FILE
    write_text_atomically(metrics_path, json.dumps(result, indent=2) + "\n")
    stage_wall_s = clock.as_dict()
    perception_stage_s = dict(getattr(perception, "stage_seconds", {}))
    perception_frames = int(getattr(perception, "frames_sensed", 0))
    timing = {"wall_time_s": wall_time_s, "stages_s": stage_wall_s}
    if perception_stage_s:
        timing["perception_stages_s"] = perception_stage_s
        timing["perception_frames"] = perception_frames
    write_text_atomically(out_dir / TIMING_FILE, json.dumps(timing, indent=2) + "\n")
    log_path = log.path if log is not None else None
    return RunResult(result, metrics_path, log_path, stage_wall_s, perception_stage_s, perception_frames)
