"""The closed loop of one run in MuJoCo: each control tick senses, decides, assesses, records and
advances, in that order (``control.runner`` builds it from a scenario and drives it).

1. **sense**: pose the simulated people, read the robot state and the people's ground truth at the
   tick time t; on a frame tick the perception source senses; the estimates delivered by t.
2. **decide**: the controller's setpoint for t + T.
3. **assess**: the assessor's separation and PFL check on the true state (metrics only).
4. **record**: the tick's log messages (``control.run_recorder``), when the run keeps a log.
5. **advance**: send the setpoint, step the physics to t + T (40 steps at 1.2 kHz), judge new
   contacts.

Every stage's wall time is in ``clock`` (``control.profiling.StageClock``).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from agorp.estimate import HumanEstimate
from control.controllers import CONTROLLERS
from control.controllers.base import ControllerOutput
from control.ground_truth_ssm import GroundTruthSeparation
from control.loop import SafetyLoop
from control.metrics import SHARED_WORKSPACE_RADIUS_M, MetricsAccumulator, perceived
from control.profiling import StageClock
from control.run_recorder import RunRecorder, contact_summary
from control.scenario.build import World
from control.scene_view import LoopSceneView
from planner.geometry.fixed_surfaces import FixedSurfaces
from robots.interface import JointSetpoint, RobotState
from robots.simulation import CellSimulator, MujocoRobot

__all__ = ["YIELDING_STATUSES", "ClosedLoop", "Sensed", "make_controller"]

WRISTS = [9, 10]  # COCO left and right wrist
# controller statuses that mean the task is slowed or stopped for a person
YIELDING_STATUSES = frozenset({"yielding", "holding", "protective_stop", "collision_reflex", "failsafe"})


def make_controller(name: str, world: World, period_s: float):
    """The controller ``name`` (``control.controllers.CONTROLLERS``) for ``world``'s task, with the
    scenario's shield and `controller.params` for the safety loops."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; valid: {sorted(CONTROLLERS)}")
    cls = CONTROLLERS[name]
    source = world.perception
    safety = (
        {
            "shield": world.scenario.controller.shield,
            "fixed_surfaces": FixedSurfaces.from_cell(world.cell),
            "position_uncertainty_m": source.position_uncertainty_m,
            "perception_confirmation_s": (source.confirmation_frames - 1) / source.rate_hz,
            "params": world.loop_params,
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


class Sensed(NamedTuple):
    """What one tick sensed at t: the robot state, each person's true joints (17, 3) [m, world]
    and intention, and the estimates the controller receives."""

    state: RobotState
    truth: dict[str, np.ndarray]
    intentions: dict[str, int]
    estimates: tuple[HumanEstimate, ...]


class ClosedLoop:
    """One run's simulation, perception, controller, assessor and recorder (see the module docstring)."""

    recorder: RunRecorder | None = None  # set before the first tick to keep a log

    def __init__(self, world: World, period_s: float) -> None:
        scenario, cell = world.scenario, world.cell
        self.world, self.period_s = world, period_s
        self.data = cell.new_data(world.q_start_rad)
        self.robot = MujocoRobot(cell, self.data)
        self.substeps = int(round(scenario.simulation.physics_rate_hz / scenario.controller.rate_hz))
        self.sim = CellSimulator(
            cell,
            self.data,
            self.robot,
            {name: m.keypoints for name, m in world.motions.items()},
            world.contact_monitor,
            steps_per_tick=self.substeps,
        )
        self.perception = world.perception
        self.controller = make_controller(scenario.controller.kind, world, period_s)
        self.shield = getattr(self.controller, "shield", None)  # the safety loops'; None for nominal
        qdd_max, jerk_max = world.braking_limits
        self.separation = GroundTruthSeparation(
            cell,
            reaction_time_s=world.loop_params.ssm.reaction_time_s + self.perception.latency_s + period_s,
            max_acceleration_radps2=qdd_max,
            max_jerk_radps3=jerk_max,
            params=world.loop_params.ssm,
        )
        self.metrics = MetricsAccumulator(
            scenario.name,
            scenario.seed,
            self.controller.name,
            period_s,
            tasks_required=scenario.robot.task.cycles,
            shield=self.shield,
        )
        self.names = list(world.motions)
        self.scene_view = LoopSceneView(
            cell, self.data, tuple(self.names), world.visibility, world.perception_camera
        )
        self.clock = StageClock()
        self.perception_faults: list[str] = []  # frames the source failed to sense (delivered nothing)
        self._judgements: dict[tuple[float, str], dict] = {}  # PFL verdict per contact (onset, human)
        self._visibility: dict[str, np.ndarray] = {}
        self._tcp_site = cell.model.site("panda_hand_tcp").id
        self._velocity6 = np.zeros(6)
        self._last = JointSetpoint(0.0, world.q_start_rad.copy(), np.zeros(7), np.zeros(7))

    def tick(self, t: float) -> None:
        """One control tick at ``t`` [s]."""
        self.clock.restart()
        sensed = self.sense(t)
        out = self.decide(t, sensed)
        separation = self.assess(t, sensed, out)
        self.record(t, sensed, out, separation)
        self.advance(out)

    def sense(self, t: float) -> Sensed:
        self.sim.pose_humans()
        self.clock.lap("human_motion")
        mujoco.mj_kinematics(self.world.cell.model, self.data)
        mujoco.mj_comPos(self.world.cell.model, self.data)
        state = self.robot.read_state()
        self.clock.lap("kinematics")
        truth = self.sim.human_keypoints()
        motions = self.world.motions
        intentions = {n: int(motions[n].intention(np.array([t]))[0]) for n in self.names}
        if self.perception.is_frame_time(t):
            try:
                self.perception.sense(t, self.scene_view.at(t, truth, intentions))
            except Exception as e:  # noqa: BLE001 - a failed frame is a lost frame, never a crashed loop
                self.perception_faults.append(f"t={t:.3f} s: {type(e).__name__}: {e}")
            self._visibility = self.scene_view.visible_masks
        estimates = self.perception.observe(t)
        self.clock.lap("perception")
        return Sensed(state, truth, intentions, estimates)

    def decide(self, t: float, sensed: Sensed) -> ControllerOutput:
        out = self.controller.step(t, sensed.state, sensed.estimates)
        self.clock.lap("controller")
        return out

    def assess(self, t: float, sensed: Sensed, out: ControllerOutput):
        """The assessor's check of the commanded state before this tick's command; the metrics."""
        last = self._last
        sample = self.separation.sample(self.data, t, last.q_rad, last.qd_radps, last.qdd_radps2)
        mujoco.mj_objectVelocity(
            self.world.cell.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._tcp_site, self._velocity6, 0
        )
        tcp_speed = float(np.linalg.norm(self._velocity6[3:]))
        truth = sensed.truth
        wrists = [kp[WRISTS] for kp in truth.values()]
        self.metrics.add_tick(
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
            unperceived=any(not perceived(truth[n], sensed.estimates, t) for n in sample.people_within_sp),
        )
        if out.completed_cycle:
            self.metrics.add_task_cycle(out.setpoint.stamp_s)
        if out.status == "failsafe":
            self.metrics.shield_rejections += 1
        self.clock.lap("separation_metrics")
        return sample

    def record(self, t: float, sensed: Sensed, out: ControllerOutput, separation) -> None:
        if self.recorder is not None:
            humans = [(n, sensed.truth[n], sensed.intentions[n], self._visibility.get(n)) for n in self.names]
            self.recorder.tick(
                t,
                sensed.state,
                self.data.site_xpos[self._tcp_site],
                self.controller.name,
                out,
                humans,
                self.perception.name,
                sensed.estimates,
                separation.to_dict(),
            )
        self.clock.lap("logging")

    def advance(self, out: ControllerOutput) -> None:
        self.robot.send(out.setpoint)
        self._last = out.setpoint
        monitor = self.world.contact_monitor
        n_events = monitor.human_contact_count
        self.sim.advance(self.substeps)
        self.clock.lap("physics")
        if monitor.human_contact_count > n_events:
            for event in monitor.events[n_events:]:
                verdict = self.separation.judge_contact(self.data, event)
                self._judgements[(event.stamp_s, event.human)] = verdict
                if self.recorder is not None:
                    self.recorder.contact(event, verdict)

    def close(self) -> None:
        self.scene_view.close()

    def results(self, ran_s: float, wall_time_s: float) -> dict:
        """The metrics of the ``ran_s`` [s] simulated: ``MetricsAccumulator.as_dict`` with every
        contact (and its PFL verdict) and the perception faults."""
        monitor = self.world.contact_monitor
        self.metrics.contacts = [
            {**contact_summary(e), **self._judgements.get((e.stamp_s, e.human), {})} for e in monitor.events
        ]
        self.metrics.robot_scene_contacts = monitor.scene_contact_count
        result = self.metrics.as_dict(sim_duration_s=ran_s, wall_time_s=wall_time_s)
        result["perception_faults"] = len(self.perception_faults)
        return result
