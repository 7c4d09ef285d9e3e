"""The 30 Hz safety loop: monitor, prediction, separation, command law, smoothing, in that order.

One `SafetyLoop.step` per control tick:

1. **monitor**: watchdog on the robot state and on every tracked person's newest estimate
   (age, finiteness, plausible skeleton); faults latch a protective stop.
2. **reference**: the task's Ruckig waypoint follower, re-planned from the commanded state,
   gives the nominal joint velocity for the next tick.
3. **prediction**: per person, the reachable occupancy (`planner.prediction`) from the sense
   time `stamp_s` up to `now + T_r + T_s` (T_r: monitor reaction 0.15 s + one control period;
   T_s: the Ruckig braking time from the commanded state), so the perception latency is
   compensated by the estimate's own sense time. Position-only growth (2 m/s) unless the source
   is trusted for velocities. Also the current occupancy (grown over the latency only) for the
   velocity dampers, and the intention prediction for pre-emption.
4. **distances**: every robot link capsule against every person's capsule, in closed form
   (`planner.geometry.capsule_pairs`, one numpy pass).
5. **command law**:
   - `qp` (the `safe` controller): the velocity QP (`control.qp`) tracks the reference TCP twist
     and posture under the joint limits and the separation limits `self.limits`
     (`control.limits`, one object per kind of row, on one shared `TickGeometry`): per link,
     (a) the SSM limit on the speed toward the reachable occupancy,
     n . J x <= max(d_reach - C - Z_r, 0) / (T_r + T_s / 2) (the S_r + S_s part of ISO/TS
     15066's S_p; S_h is inside the occupancy), (b) a velocity damper on the
     current occupancy, (c) a gentler pre-emption limit on the predicted hand path. Under the
     PFL shield (the default) no SSM row asks for less than the permissible contact speed of
     its body part (`control.pfl`, ISO/TS 15066 Annex A; 0 for the head), so within S_p the
     robot slows to a safe contact speed instead of holding;
   - `scaling` (the `ssm-stop` baseline): ISO/TS 15066 speed scaling of the whole reference on
     the current skeleton as reported (no latency compensation, no prediction, no QP); a scale
     of 0 is a protective stop.
6. **smoothing**: Ruckig's velocity interface toward the command's velocity and acceleration;
   in protective stop, Ruckig braking to rest within the limits.

The loop never raises during a run: any exception inside a tick is caught, becomes a
`controller_error` fault and a protective stop, and the tick still returns a setpoint.
Per-stage wall times of every tick are kept in `stage_times_s` for the benchmark.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from agorp.estimate import HumanEstimate
from control.controllers.base import ControllerOutput
from control.limits import (
    Cones,
    IsoSeparationLimit,
    LimitRows,
    PairRows,
    PreemptionLimit,
    ReachableSetLimit,
    TickGeometry,
    VelocityDamper,
)
from control.monitor import Fault, FaultCode, MonitorParams, SafetyMonitor, has_left
from control.pfl import (
    DEFAULT_SHIELD,
    SHIELDS,
    PermissibleSpeeds,
    PflParameters,
    effective_mass_kg,
    inverse_mass_matrix,
)
from control.qp import DEFAULT_SOLVER, QpInputs, QpStatus, build_qp, solve_qp
from control.shield import VerifiedShield
from control.smoothing import SmoothingStatus, SmoothingStep, VelocitySmoother
from control.ssm import SsmParameters, speed_limit_toward
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.fixed_surfaces import FixedSurfaces
from planner.prediction import (
    IntentionPredictor,
    OccupancyParameters,
    ReachableOccupancy,
    SweptVolumes,
)
from planner.task import PickAndPlaceTask, WaypointFollower
from robots.interface import JointSetpoint, RobotState
from robots.panda import HAND_TCP_FRAME, PANDA_LIMITS

__all__ = ["STAGES", "LoopParams", "SafetyLoop"]

STAGES = ("monitor", "reference", "prediction", "distances", "qp_build", "qp_solve", "smoothing", "shield")


@dataclass(frozen=True)
class LoopParams:
    """Settings of the safety loop, each with its default's basis.

    solver: qpsolvers backend (default from bench/bench_qp.py).
    relevance_distance_m: the scaling law considers pairs closer than this [m].
    max_robot_point_speed_mps: an SSM row is added for every close pair whose speed limit is
        below this (no robot point moves faster at our speed scales) [m/s].
    max_pairs_per_kind: at most this many rows of each kind (reachable-set SSM, damper,
        pre-emption), the closest pairs first.
    max_ssm_pairs: at most this many ISO/TS 15066 rows on the current occupancy (every pair
        within S_p must be there: a body part left out could be approached; 11 links x 14 parts
        of one person is 154).
    ssm_check_distance_m: ISO/TS 15066 rows on the current occupancy are added for pairs closer
        than this plus the robot's travel at full point speed over T_r + T_s (beyond 2.0 m/s *
        0.5 s of S_h, no pair can be within S_p) [m].
    creep_speed_mps: within S_p of someone, a QP command under which every point within S_p moves
        slower than this is replaced by holding still (ISO/TS 15066's 0.1 m/s of the contact
        count; slow moves there chase perception noise) [m/s].
    max_cone_pairs, cone_half_angle_rad, cone_deceleration_mps2: for at most this many pairs
        within S_p (as many as `max_ssm_pairs`: with 30, the torso behind a reaching hand was
        left out and the hand swung toward it in fast_approach), the speed along four directions
        tilted by the half angle (0.5 rad, about 29 deg) around n must fall by this deceleration
        per tick until it is 0.
    damper_influence_m, damper_security_m, damper_gain_mps: velocity damper (Faverjon &
        Tournassoud; NEO defaults 0.3 m, 0.05 m, 1.0, DESIGN.md).
    preemption_time_s: the robot may approach a predicted hand path at most at d / this [m/s].
    qp_acceleration_fraction: share of the datasheet acceleration the QP may use per tick, so
        the jerk-limited Ruckig stage can follow the QP within one period.
    yielding_tol_radps: the command counts as yielding when it differs from the reference by
        more than this (any joint) [rad/s].
    trust_velocity: use the perceived joint velocities in the occupancy (acceleration model);
        off by default: camera velocities are finite differences of noisy positions.
    pfl: the power-and-force-limiting shield's ceiling and clamping margin (`control.pfl`).
    verify, shield_interval_s: the `qp` law's verify-then-execute check of every command with
        FCL (`control.shield`), and its failsafe's interval [s].
    """

    ssm: SsmParameters = field(default_factory=SsmParameters)
    pfl: PflParameters = field(default_factory=PflParameters)
    verify: bool = True
    shield_interval_s: float = 0.04
    monitor: MonitorParams = field(default_factory=MonitorParams)
    occupancy: OccupancyParameters = field(default_factory=OccupancyParameters)
    solver: str = DEFAULT_SOLVER
    relevance_distance_m: float = 2.5
    max_robot_point_speed_mps: float = 2.5
    max_pairs_per_kind: int = 40
    max_ssm_pairs: int = 200
    ssm_check_distance_m: float = 1.0
    creep_speed_mps: float = 0.1
    max_cone_pairs: int = 200
    cone_half_angle_rad: float = 0.5
    cone_deceleration_mps2: float = 2.0
    damper_influence_m: float = 0.3
    damper_security_m: float = 0.05
    damper_gain_mps: float = 1.0
    preemption_time_s: float = 0.5
    qp_acceleration_fraction: float = 0.8
    yielding_tol_radps: float = 1e-3
    trust_velocity: bool = False
    posture_weight: float = 1.0


def _without_velocity(estimate: HumanEstimate) -> HumanEstimate:
    return dataclasses.replace(estimate, velocity_world_mps=np.full((17, 3), np.nan))


class SafetyLoop:
    """The safety controller's tick (see the module docstring). Subclasses set `name` and the
    command law `law`: "qp" or "scaling"."""

    name = ""
    law = ""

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
    ) -> None:
        if self.law not in ("qp", "scaling"):
            raise ValueError(f"{type(self).__name__}.law: 'qp' or 'scaling', got {self.law!r}")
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
        # the QP law's safety concept: "ssm" stays clear of everyone's S_p; "pfl" may approach a
        # body part within S_p below its permissible contact speed (the scaling law is SSM only)
        self.shield = shield if self.law == "qp" else "ssm"
        self._pfl = PermissibleSpeeds(self.params.pfl) if self.shield == "pfl" else None
        self._surfaces = fixed_surfaces or FixedSurfaces.none()
        self._shield = (
            VerifiedShield(
                PANDA_LIMITS.qdd_max_radps2,
                PANDA_LIMITS.qddd_max_radps3,
                interval_s=self.params.shield_interval_s,
            )
            if self.law == "qp" and self.params.verify
            else None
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
        self._occupancy = ReachableOccupancy(self.params.occupancy)
        self._intention = IntentionPredictor()
        self.monitor = SafetyMonitor(
            self.params.monitor, PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad, PANDA_LIMITS.qd_max_radps
        )
        self._tracks: dict[int, HumanEstimate] = {}
        self._pin_model = self._kinematics.model
        self._pin_data = self._pin_model.createData()  # for the TCP Jacobian
        self._tcp_frame = self._pin_model.getFrameId(HAND_TCP_FRAME)
        # T_r of ISO/TS 15066 as the separation check counts it: monitor + latency + one period
        self.reaction_time_s = self.params.ssm.reaction_time_s + perception_latency_s + period_s
        # the loop's own reaction to what it knows (the latency is covered by the sense time)
        self._loop_reaction_s = self.params.ssm.reaction_time_s + period_s
        # The ISO/TS 15066 rows on the current occupancy: under PFL every human term is counted
        # once. The occupancy has already grown over the estimate's age (the latency) and holds
        # Z_d, so the rows' S_h takes the loop's own reaction time and no second Z_d. The robot's
        # own travel S_r = v_r T_r keeps the perception latency in T_r, as ISO/TS 15066 5.5.4.2.3
        # counts it (the assessor does): with the loop's T_r alone the hand entered the assessor's
        # S_p at 0.57 m/s in fast_approach. Under the SSM shield the rows keep the assessor's S_p
        # whole (latency in S_h, Z_d again): with the human terms counted once the robot entered
        # it in fast_approach (0.03 s), which SSM alone cannot allow.
        once = self.shield == "pfl"
        self._row_reaction_s = self._loop_reaction_s if once else self.reaction_time_s
        self._row_ssm = (
            dataclasses.replace(self.params.ssm, human_uncertainty_m=0.0) if once else self.params.ssm
        )
        self._qdd_qp = PANDA_LIMITS.qdd_max_radps2 * self.params.qp_acceleration_fraction
        self._last_qp_x = np.zeros(7)  # the previous tick's command-law velocity [rad/s]
        # nothing perceived can have arrived before the first frame's latency has passed: until
        # then an empty estimate list means "not seen yet", not "nobody there", so the robot holds
        self._first_delivery_s = perception_latency_s + period_s
        p = self.params
        cones = Cones(p.max_cone_pairs, p.cone_half_angle_rad, p.cone_deceleration_mps2)
        # the QP law's separation limits, in the order their rows enter the QP
        self.limits = (
            (
                ReachableSetLimit(p.ssm, p.max_robot_point_speed_mps, p.max_pairs_per_kind, cones),
                IsoSeparationLimit(
                    self._row_ssm,
                    self._row_reaction_s,
                    p.ssm_check_distance_m,
                    p.max_robot_point_speed_mps,
                    p.max_ssm_pairs,
                    cones,
                    p.pfl.deceleration_mps2 if self._pfl is not None else None,
                ),
                VelocityDamper(p.damper_influence_m, p.damper_security_m, p.max_pairs_per_kind),
                PreemptionLimit(p.preemption_time_s, p.max_robot_point_speed_mps, p.max_pairs_per_kind),
            )
            if self.law == "qp"
            else ()
        )
        self.stage_times_s: list[np.ndarray] = []
        self.last_info: dict = {}

    # ---------------------------------------------------------------- tracks and monitor
    def _update_tracks(self, now_s: float, humans: tuple[HumanEstimate, ...]) -> None:
        for estimate in humans:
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
        if self.law == "qp":
            horizon_s = self._loop_reaction_s + stopping_s
            reach = self._volumes(estimates, now_s, horizon_s)
            current = (
                self._current_from_reach(reach, horizon_s)
                if not p.trust_velocity
                else self._volumes(estimates, now_s, 0.0)
            )
            predictions = [
                self._intention.predict(e, now_s, self._loop_reaction_s + stopping_s) for e in usable
            ]
        else:  # the classic baseline: the skeleton as reported, no latency compensation, no growth
            reach = (
                SweptVolumes.concat([self._occupancy.volumes(e, e.stamp_s, 0.0) for e in estimates])
                if estimates
                else SweptVolumes.empty(now_s, 0.0)
            )
            current, predictions = None, []
        t3 = time.perf_counter()
        times[2] = t3 - t2

        # every robot link capsule x every person's capsule in closed form (`capsule_pairs`): the
        # current occupancy for the QP law (the reachable one differs by radius only), the reported
        # skeleton for the scaling law
        self._kinematics.update(command.q_rad)
        rows = PairRows(self._kinematics, current if self.law == "qp" else reach)
        t4 = time.perf_counter()
        times[3] = t4 - t3

        info: dict = {"stopping_time_s": stopping_s, "pairs": 0}
        contact = None  # the permissible contact speeds of the tick's pairs (QP law)
        if self.law == "qp":
            contact = self._permissible_speeds(command.q_rad, current)
            x, qp_faults, active, build_s, solve_s, info_qp = self._qp_command(
                now_s, command, qd_ref, reach, current, rows, predictions, stopping_s, contact
            )
            info.update(info_qp)
            faults += qp_faults
            times[4], times[5] = build_s, solve_s
            # the separation rows never ask more than braking gives (control.qp.build_qp): a
            # feasible QP keeps the robot from approaching anyone it could reach, so a stop is
            # released once the faults are gone, even next to a person (who the QP still yields to)
            separation_safe = not qp_faults
        else:
            x, scale = self._scaled_command(qd_ref, rows, stopping_s)
            info["speed_scale"] = scale
            info["min_reach_distance_m"] = float(rows.distance_m.min()) if rows.distance_m.size else np.inf
            active = scale < 1.0 - 1e-9
            if scale <= 0.0:
                faults.append(Fault(FaultCode.SEPARATION, "speed scaled to 0: a person is within S_p"))
            separation_safe = scale > 0.0
        t5 = time.perf_counter()

        stop = self.monitor.update(now_s, faults, separation_safe)
        last_qp_x, self._last_qp_x = self._last_qp_x, x
        if now_s < self._first_delivery_s - 1e-9 and not stop.active:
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
            if self._shield is not None and status != "holding":
                step, status = self._verified(command, step, status, reach, contact, info)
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
        `contact`: the tick's permissible contact speeds (`_permissible_speeds`), used under PFL."""
        t0 = time.perf_counter()
        verdict = self._shield.verify(
            command, step.setpoint, reach, contact if self._pfl is not None else None
        )
        info["shield"] = verdict.to_dict()
        info["shield_s"] = time.perf_counter() - t0
        if verdict.verified:
            return step, status
        self._smoother.reset(command)
        return self._smoother.brake(command.stamp_s + self.period_s), "failsafe"

    def _current_from_reach(self, reach: SweptVolumes, horizon_s: float) -> SweptVolumes:
        """The occupancy now (grown over the latency only) from the one over the horizon: with the
        position-only model the capsules share their axes and differ by v_max * horizon in radius
        (exact; tested against computing it directly)."""
        return SweptVolumes(
            reach.a_world_m, reach.b_world_m, reach.radius_m - self.params.occupancy.v_max_mps * horizon_s,
            reach.track_id, reach.part, reach.velocity_world_mps, reach.velocity_known, reach.stamp_s,
            reach.now_s, 0.0,
        )  # fmt: skip

    def _volumes(self, estimates: list[HumanEstimate], now_s: float, horizon_s: float) -> SweptVolumes:
        if not estimates:
            return SweptVolumes.empty(now_s, horizon_s)
        return SweptVolumes.concat([self._occupancy.volumes(e, now_s, horizon_s) for e in estimates])

    def _permissible_speeds(self, q_rad: np.ndarray, current: SweptVolumes):
        """Under the PFL shield, a function (normals (K,3), Jacobians (K,3,7), volume indices (K,))
        -> the permissible contact speed of each pair [m/s] (K,) (`control.pfl`: the region of the
        body part, the robot's effective mass there, clamped where the part is near a fixed
        surface); under SSM, zeros."""
        if self._pfl is None or not len(current.radius_m):
            return lambda n, J, vols: np.zeros(len(vols))
        part = self._pfl.part_indices(current.part)
        known = np.zeros(len(current.radius_m), dtype=bool)  # clamping is tested on first use only
        clamped = np.zeros(len(current.radius_m), dtype=bool)
        M_inv = inverse_mass_matrix(self._pin_model, self._pin_data, q_rad)

        def speeds(n, J, vols):
            new = np.unique(vols[~known[vols]])
            if new.size:
                gap = self._surfaces.capsule_gap_m(
                    current.a_world_m[new], current.b_world_m[new], current.radius_m[new]
                )
                clamped[new], known[new] = gap < self.params.pfl.clamp_margin_m, True
            return self._pfl.speed_mps(part[vols], effective_mass_kg(M_inv, J, n), clamped[vols])

        return speeds

    def _qp_command(
        self, now_s, command: JointSetpoint, qd_ref, reach, current, rows, predictions, stopping_s, contact
    ):
        p = self.params
        t_build = time.perf_counter()
        fraction = p.pfl.command_fraction
        geometry = TickGeometry.build(
            self._kinematics,
            command,
            self.period_s,
            current,
            reach,
            rows,
            stopping_s=stopping_s,
            reaction_time_s=self.reaction_time_s,
            # what the QP plans with: a share of the permissible speed
            permissible=lambda n, J, vols: fraction * contact(n, J, vols),
            predictions=tuple(predictions),
        )
        stacked = LimitRows.concat([limit.rows(geometry) for limit in self.limits])
        within_sp, d_reach = stacked.within_sp, geometry.d_reach
        K = len(stacked)
        pin.computeFrameJacobian(self._pin_model, self._pin_data, command.q_rad, self._tcp_frame)
        J_task = pin.getFrameJacobian(
            self._pin_model, self._pin_data, self._tcp_frame, pin.LOCAL_WORLD_ALIGNED
        )
        inputs = QpInputs(
            q_rad=command.q_rad,
            qd_radps=command.qd_radps,
            dt_s=self.period_s,
            J_task=J_task,
            twist_task=J_task @ qd_ref,
            q_posture_rad=command.q_rad + qd_ref,
            posture_gain_per_s=1.0,
            posture_weight=p.posture_weight,
            qdd_max_radps2=self._qdd_qp,
            normal_world=stacked.normal,
            J_point=stacked.J,
            distance_m=stacked.distance_m,
            human_speed_toward_mps=np.zeros(K),
            ssm_speed_limit_mps=stacked.speed_limit_mps,
            influence_distance_m=p.damper_influence_m,
            security_distance_m=p.damper_security_m,
            damper_gain_mps=p.damper_gain_mps,
        )
        problem = build_qp(inputs)
        t_solve = time.perf_counter()
        outcome = solve_qp(problem, p.solver)
        t_done = time.perf_counter()
        faults = []
        x = command.qd_radps
        if outcome.status is QpStatus.INFEASIBLE:
            faults.append(
                Fault(FaultCode.QP_INFEASIBLE, outcome.message or "no joint velocity meets every limit")
            )
        elif outcome.status is not QpStatus.SOLVED:
            faults.append(Fault(FaultCode.SOLVER_FAILED, outcome.message or outcome.status.value))
        else:
            x = outcome.x_radps
        active = bool(K) and outcome.solved
        # within S_p the QP may still move a point away from the perceived body, but a move
        # slower than `creep_speed_mps` gains no task progress worth the perception noise it
        # chases (the true body part may lie a few degrees off the perceived normal): hold instead
        if outcome.solved and len(within_sp):
            point_speed = np.linalg.norm(np.einsum("kij,j->ki", within_sp, x), axis=1)  # (W,)
            holding = bool(np.max(point_speed) < p.creep_speed_mps)
        else:
            holding = False
        if holding:
            x = np.zeros(7)
        info = {
            "min_reach_distance_m": float(d_reach.min()) if d_reach.size else np.inf,
            "pairs": K,
            "qp_status": outcome.status.value,
            "qp_solve_s": outcome.solve_time_s,
            "holding": holding,
            "pfl_pairs": stacked.relaxed,
        }
        return x, faults, active, t_solve - t_build, t_done - t_solve, info

    def _scaled_command(self, qd_ref, rows: PairRows, stopping_s) -> tuple[np.ndarray, float]:
        """ISO/TS 15066 speed scaling: the largest s in [0, 1] with every close pair's speed toward
        the person (the pairs of `rows`, the reported skeleton) within the SSM limit, applied to
        the whole reference velocity."""
        p = self.params
        n, J, d, _ = rows.select(
            rows.distance_m, rows.distance_m < p.relevance_distance_m, p.max_pairs_per_kind
        )
        if not len(d):
            return qd_ref, 1.0
        limits = speed_limit_toward(
            distance_m=np.maximum(d, 0.0),
            stopping_time_s=stopping_s,
            reaction_time_s=self.reaction_time_s,
            params=p.ssm,
        )
        toward = np.einsum("ki,kij,j->k", n, J, qd_ref)  # (K,) [m/s]
        approaching = toward > 1e-6
        if not np.any(approaching):
            return qd_ref, 1.0
        scale = float(np.clip(np.min(limits[approaching] / toward[approaching]), 0.0, 1.0))
        return qd_ref * scale, scale
