"""The 30 Hz safety loop: monitor, prediction, separation, command law, smoothing, in that order.

One `SafetyLoop.step` per control tick:

1. **monitor**: watchdog on the robot state and on every tracked person's newest estimate
   (age, finiteness, plausible skeleton); faults latch a protective stop. An estimate that
   repeats a frame already held under a newer stamp (its `frame_index` did not advance) is
   discarded, so a stalled pipeline that keeps publishing ages like a silent one.
2. **reference**: the task's Ruckig waypoint follower, re-planned from the commanded state,
   gives the nominal joint velocity for the next tick.
3. **prediction** (by the law): per person, the reachable occupancy (`planner.prediction`)
   from the sense time `stamp_s` up to `now + T_r + T_s` (T_r: monitor reaction 0.15 s + one control period;
   T_s: the Ruckig braking time from the commanded state), so the perception latency is
   compensated by the estimate's own sense time. Position-only growth (2 m/s) unless the source
   is trusted for velocities. Also the current occupancy (grown over the latency only) for the
   velocity dampers, and the intention prediction for pre-emption.
4. **distances**: every robot link capsule against every person's capsule, in closed form
   (`planner.geometry.capsule_pairs`, one numpy pass).
5. **command law** (`control.command_laws`): what the controller is. `safe` composes the loop
   with `VelocityQp` (the velocity QP under the separation limits it lists, verify-then-execute
   with FCL), `ssm-stop` with `SpeedScaling` (ISO/TS 15066 speed scaling of the whole reference;
   a scale of 0 is a protective stop). The law also chooses the occupancy of step 3 and the
   volumes of step 4.
6. **smoothing**: Ruckig's velocity interface toward the command's velocity and acceleration;
   in protective stop, Ruckig braking to rest within the limits.

The loop never raises during a run: any exception inside a tick is caught, becomes a
`controller_error` fault and a protective stop, and the tick still returns a setpoint.
Per-stage wall times of every tick are kept in `stage_times_s` for the benchmark.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from agorp.estimate import HumanEstimate
from control.command_laws import CommandLaw, LoopContext
from control.controllers.base import ControllerOutput
from control.limits import PairRows
from control.loop_params import LoopParams
from control.monitor import Fault, FaultCode, SafetyMonitor, has_left
from control.pfl import DEFAULT_SHIELD, SHIELDS
from control.smoothing import SmoothingStatus, SmoothingStep, VelocitySmoother
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.fixed_surfaces import FixedSurfaces
from planner.prediction import ReachableOccupancy, SweptVolumes
from planner.task import PickAndPlaceTask, WaypointFollower
from robots.interface import JointSetpoint, RobotState
from robots.panda import PANDA_LIMITS

__all__ = ["STAGES", "LoopParams", "SafetyLoop"]

STAGES = ("monitor", "reference", "prediction", "distances", "qp_build", "qp_solve", "smoothing", "shield")


def _without_velocity(estimate: HumanEstimate) -> HumanEstimate:
    return dataclasses.replace(estimate, velocity_world_mps=np.full((17, 3), np.nan))


def _republished(estimate: HumanEstimate, held: HumanEstimate) -> bool:
    """Whether ``estimate`` repeats a frame no newer than the ``held`` one under a newer stamp
    (a stalled pipeline that keeps publishing): its frame counter did not advance, its stamp did."""
    return 0 <= estimate.frame_index <= held.frame_index and estimate.stamp_s > held.stamp_s


class SafetyLoop:
    """The safety controller's tick (see the module docstring). A controller is this loop
    composed with a command law: subclasses set `name` and `command_law` (a `CommandLaw` class of
    `control.command_laws`)."""

    name = ""
    command_law: type[CommandLaw]

    def __init__(
        self,
        task: PickAndPlaceTask,
        q_start_rad: np.ndarray,
        *,
        period_s: float,
        speed_scale: float,
        perception_latency_s: float,
        params: LoopParams | None = None,
        shield: str = DEFAULT_SHIELD,
        fixed_surfaces: FixedSurfaces | None = None,
        position_uncertainty_m: float | None = None,
        perception_confirmation_s: float = 0.0,
    ) -> None:
        if shield not in SHIELDS:
            raise ValueError(f"{type(self).__name__}: shield {shield!r}; valid: {', '.join(SHIELDS)}")
        self.params = params or LoopParams()
        if position_uncertainty_m is not None:  # Z_d of the perception in use (its measured error)
            if not 0.0 <= position_uncertainty_m <= 1.0:
                raise ValueError(
                    f"{type(self).__name__}: position_uncertainty_m {position_uncertainty_m!r}: "
                    "must be in [0, 1] m"
                )
            self.params = dataclasses.replace(
                self.params,
                occupancy=dataclasses.replace(
                    self.params.occupancy, position_uncertainty_m=position_uncertainty_m
                ),
                ssm=dataclasses.replace(self.params.ssm, human_uncertainty_m=position_uncertainty_m),
            )
        self.period_s = period_s
        self._follower = WaypointFollower.at_speed_scale(
            task, q_start_rad, period_s=period_s, speed_scale=speed_scale
        )
        self._smoother = VelocitySmoother(
            period_s,
            PANDA_LIMITS.qd_max_radps,
            PANDA_LIMITS.qdd_max_radps2,
            PANDA_LIMITS.qddd_max_radps3,
            q_start_rad,
        )
        self._kinematics = RobotCapsuleKinematics()
        self.monitor = SafetyMonitor(
            self.params.monitor, PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad, PANDA_LIMITS.qd_max_radps
        )
        self._tracks: dict[int, HumanEstimate] = {}
        self.republished_frames = 0  # estimates discarded as an old frame under a new stamp
        # T_r of ISO/TS 15066 as the separation check counts it: monitor + latency + one period
        self.reaction_time_s = self.params.ssm.reaction_time_s + perception_latency_s + period_s
        self.law = self.command_law(
            LoopContext(
                self.params,
                self._kinematics,
                ReachableOccupancy(self.params.occupancy),
                period_s,
                self.reaction_time_s,
                # the loop's own reaction to what it knows (the latency is covered by the sense time)
                self.params.ssm.reaction_time_s + period_s,
            ),
            shield=shield,
            fixed_surfaces=fixed_surfaces or FixedSurfaces.none(),
        )
        self.shield = self.law.shield  # the safety concept in force ("ssm" for an SSM-only law)
        self._last_qp_x = np.zeros(7)  # the previous tick's command-law velocity [rad/s]
        # nothing perceived can have arrived before the source has confirmed a person who stood in
        # view from the start (perception_confirmation_s: its confirmation frames after the first)
        # and the latency has passed: until then an empty estimate list means "not seen yet", not
        # "nobody there", so the robot holds
        if not 0.0 <= perception_confirmation_s <= 1.0:
            raise ValueError(
                f"{type(self).__name__}: perception_confirmation_s {perception_confirmation_s!r}: "
                "must be in [0, 1] s"
            )
        self.first_delivery_s = perception_latency_s + perception_confirmation_s + period_s
        self.stage_times_s: list[np.ndarray] = []
        self.last_info: dict = {}

    # ---------------------------------------------------------------- tracks and monitor
    @property
    def commanded(self) -> JointSetpoint:
        """The commanded joint state at the last tick's end (what the next tick starts from)."""
        return self._smoother.setpoint

    def restart_command_from(self, setpoint: JointSetpoint) -> None:
        """Restart the commanded state from ``setpoint`` (the robot's state after a resync)."""
        self._smoother.reset(setpoint)

    def _update_tracks(self, now_s: float, humans: tuple[HumanEstimate, ...]) -> None:
        for estimate in humans:
            held = self._tracks.get(estimate.track_id)
            if held is not None and _republished(estimate, held):
                self.republished_frames += 1  # kept with its own, older stamp: its age grows
                continue
            self._tracks[estimate.track_id] = estimate
        for track_id in list(self._tracks):
            estimate = self._tracks[track_id]
            # by sense time, not by whether the source still repeats its newest frame
            if now_s - estimate.stamp_s <= self.params.monitor.max_perception_age_s:
                continue
            if has_left(estimate, self.params.monitor):
                del self._tracks[track_id]  # last seen leaving the monitored zone

    # ---------------------------------------------------------------- the tick
    def step(self, now_s: float, state: RobotState, humans: tuple[HumanEstimate, ...]) -> ControllerOutput:
        """One tick; never raises (an internal error becomes a protective stop)."""
        try:
            return self._step(now_s, state, humans)
        except Exception as e:  # noqa: BLE001 - the loop must never die; fail safe instead
            fault = Fault(FaultCode.CONTROLLER_ERROR, f"{type(e).__name__}: {e}")
            stop = self.monitor.update(now_s, [fault], separation_safe=False)
            try:
                setpoint = self._smoother.brake(now_s + self.period_s).setpoint
                self._follower.resync(setpoint.q_rad, setpoint.qd_radps, setpoint.qdd_radps2)
            except Exception:  # noqa: BLE001 - even braking failed: hold the last commanded position
                last = self._smoother.setpoint
                setpoint = JointSetpoint(now_s + self.period_s, last.q_rad, np.zeros(7), np.zeros(7))
            return ControllerOutput(
                setpoint,
                "protective_stop",
                self._follower.current_waypoint,
                protective_stop=True,
                reasons=stop.reasons,
            )

    def _step(self, now_s: float, state: RobotState, humans: tuple[HumanEstimate, ...]) -> ControllerOutput:
        times = np.zeros(len(STAGES))
        t0 = time.perf_counter()
        p = self.params
        command = self._smoother.setpoint  # the commanded state at now_s
        reflex = state.collision_reflex
        if reflex:  # the arm stopped itself on a contact: what is commanded is where it stands
            command = JointSetpoint(now_s, np.array(state.q_rad, dtype=float), np.zeros(7), np.zeros(7))
            self._smoother.reset(command)
        faults = self.monitor.check_robot(state.q_rad, state.qd_radps, command.q_rad)
        if reflex:
            faults.append(
                Fault(FaultCode.COLLISION_REFLEX, "the arm's collision reflex stopped it on a contact")
            )
        self._update_tracks(now_s, humans)
        faults += self.monitor.check_perception(now_s, self._tracks)
        usable = [e for e in self._tracks.values() if e.is_finite() and e.stamp_s <= now_s + 1e-9]
        t1 = time.perf_counter()
        times[0] = t1 - t0

        self._follower.resync(command.q_rad, command.qd_radps, command.qdd_radps2)
        reference, event = self._follower.step(now_s + self.period_s)
        qd_ref = reference.qd_radps  # re-planned from the commanded state: no position drift to correct
        t2 = time.perf_counter()
        times[1] = t2 - t1

        brake = self._smoother.braking_profile()
        stopping_s = brake.duration_s if np.isfinite(brake.duration_s) else 1.0
        estimates = usable if p.trust_velocity else [_without_velocity(e) for e in usable]
        occupancy = self.law.occupancy(estimates, usable, now_s, stopping_s)
        t3 = time.perf_counter()
        times[2] = t3 - t2

        # every robot link capsule x every person's capsule in closed form (`capsule_pairs`), on
        # the volumes the law asks for
        self._kinematics.update(command.q_rad)
        rows = PairRows(self._kinematics, self.law.pair_volumes(occupancy))
        t4 = time.perf_counter()
        times[3] = t4 - t3

        decision = self.law.command(now_s, command, qd_ref, occupancy, rows, stopping_s)
        info: dict = {"stopping_time_s": stopping_s, "pairs": 0, **decision.info}
        faults += decision.faults
        times[4], times[5] = decision.build_s, decision.solve_s
        x, active, separation_safe = decision.qd_radps, decision.active, decision.separation_safe
        t5 = time.perf_counter()

        stop = self.monitor.update(now_s, faults, separation_safe)
        last_qp_x, self._last_qp_x = self._last_qp_x, x
        if now_s < self.first_delivery_s - 1e-9 and not stop.active:
            step = self._smoother.brake(now_s + self.period_s)
            status = "waiting_for_perception"
        elif stop.active:
            step = self._smoother.brake(now_s + self.period_s)
            status = "protective_stop"
        else:
            yielding = active and np.max(np.abs(x - qd_ref)) > p.yielding_tol_radps + 0.01 * np.max(
                np.abs(qd_ref)
            )
            if info.get("holding"):
                # within S_p with nothing to gain: Ruckig braking to rest, without a latched stop
                step = self._smoother.brake(now_s + self.period_s)
                status = "holding"
            elif yielding:
                # the QP changed the motion: Ruckig's velocity interface toward the QP's velocity and
                # the QP solution's own rate of change (never a zero target, which stalls: DESIGN.md;
                # nor the jump from the current velocity, which overshoots and rings)
                target_qdd = np.clip(
                    (x - last_qp_x) / self.period_s,
                    -PANDA_LIMITS.qdd_max_radps2,
                    PANDA_LIMITS.qdd_max_radps2,
                )
                step = self._smoother.track(x, target_qdd, now_s + self.period_s)
                status = "yielding"
            else:
                # nothing to yield to: the reference itself (already jerk-limited by the task's Ruckig)
                self._smoother.reset(reference)
                step = SmoothingStep(reference, SmoothingStatus.TRACKING, "reference")
                status = self._follower.status.value
            if self.law.verifier is not None and status != "holding":
                step, status = self._verified(command, step, status, occupancy.reach, decision.contact, info)
        if not step.ok:
            self.monitor.update(
                now_s, [Fault(FaultCode.SOLVER_FAILED, f"Ruckig: {step.ruckig_result}")], False
            )
        t6 = time.perf_counter()
        times[7] = info.get("shield_s", 0.0)
        times[6] = t6 - t5 - times[7]
        self.stage_times_s.append(times)
        info["reasons"] = list(stop.reasons)
        self.last_info = info
        return ControllerOutput(
            step.setpoint,
            status,
            self._follower.current_waypoint,
            completed_cycle=event.completed_cycle,
            protective_stop=stop.active,
            reasons=stop.reasons,
            info=info,
        )

    # ---------------------------------------------------------------- pieces
    def _verified(self, command, step, status, reach: SweptVolumes, contact, info: dict):
        """The shield's check of this tick's candidate (`control.shield`): verified, it runs;
        not, the previous tick's verified failsafe runs instead (braking from the commanded state).
        `contact`: the tick's permissible contact speeds under PFL (`LawCommand.contact`), or None."""
        t0 = time.perf_counter()
        verdict = self.law.verifier.verify(command, step.setpoint, reach, contact)
        info["shield"] = verdict.to_dict()
        info["shield_s"] = time.perf_counter() - t0
        if verdict.verified:
            return step, status
        self._smoother.reset(command)
        return self._smoother.brake(command.stamp_s + self.period_s), "failsafe"
