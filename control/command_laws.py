"""The command laws of the safety loop: what a controller does between the task's reference and
the smoother. A controller is the loop (`control.loop.SafetyLoop`) composed with one law:

- `VelocityQp` (the `safe` controller): the people's reachable occupancy over the horizon
  T_r + T_s from each estimate's sense time, the velocity QP (`control.qp`) under the joint
  limits and the separation limits it lists (`control.limits`, one object per kind of row, on
  one shared `TickGeometry`), and verify-then-execute (`control.shield`). Under the PFL shield
  no SSM row asks for less than the permissible contact speed of its body part (`control.pfl`,
  ISO/TS 15066 Annex A; 0 for the head), so within S_p the robot slows to a safe contact speed
  instead of holding.
- `SpeedScaling` (the `ssm-stop` baseline): ISO/TS 15066 speed scaling of the whole reference on
  the current skeleton as reported (no latency compensation, no prediction, no QP); a scale of 0
  is a protective stop. SSM only.

Each law answers three questions per tick: which volumes the people occupy (`occupancy`), which
of them the closed-form pair distances run on (`pair_volumes`), and which joint velocity to
command (`command`). Frames: world; distances [m], speeds [m/s], times [s].
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pinocchio as pin

from agorp.estimate import HumanEstimate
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
from control.monitor import Fault, FaultCode
from control.pfl import PermissibleSpeeds, effective_mass_kg, inverse_mass_matrix
from control.qp import QpInputs, QpStatus, build_qp, solve_qp
from control.shield import VerifiedShield
from control.ssm import speed_limit_toward
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.fixed_surfaces import FixedSurfaces
from planner.prediction import IntentionPredictor, ReachableOccupancy, SweptVolumes
from planner.prediction.swept_volumes import readonly
from robots.interface import JointSetpoint
from robots.panda import HAND_TCP_FRAME, PANDA_LIMITS

if TYPE_CHECKING:
    from control.loop_params import LoopParams

__all__ = ["CommandLaw", "LawCommand", "LoopContext", "Occupancy", "SpeedScaling", "VelocityQp"]


@dataclass(frozen=True)
class LoopContext:
    """What a law shares with the loop that owns it.

    reaction_time_s: T_r as the separation check counts it (monitor + perception latency + one
        period) [s]; loop_reaction_s: the loop's own reaction to what it knows (monitor + one
        period; the latency is covered by the estimates' sense times) [s]."""

    params: LoopParams
    kinematics: RobotCapsuleKinematics
    occupancy: ReachableOccupancy
    period_s: float
    reaction_time_s: float
    loop_reaction_s: float


@dataclass(frozen=True)
class Occupancy:
    """One tick's people: `reach` (over the law's horizon), `current` (now, grown over the
    latency only; None for a law that does not use it) and the intention predictions."""

    reach: SweptVolumes
    current: SweptVolumes | None = None
    predictions: tuple = ()


@dataclass
class LawCommand:
    """A law's decision: the joint velocity `qd_radps` (7,) [rad/s], its faults, whether it
    changed the reference (`active`), whether a stop may be released (`separation_safe`), what
    it logs, its QP build/solve times [s] and, under PFL, the tick's permissible contact speeds
    (`contact`, for the shield)."""

    qd_radps: np.ndarray
    faults: list[Fault]
    active: bool
    separation_safe: bool
    info: dict = field(default_factory=dict)
    build_s: float = 0.0
    solve_s: float = 0.0
    contact: Callable | None = None


class CommandLaw(Protocol):
    shield: str  # "ssm" or "pfl": the safety concept the law enforces
    verifier: VerifiedShield | None  # verify-then-execute of every command, or None

    def occupancy(
        self, estimates: list[HumanEstimate], usable: list[HumanEstimate], now_s: float, stopping_s: float
    ) -> Occupancy: ...

    def pair_volumes(self, occupancy: Occupancy) -> SweptVolumes: ...

    def command(
        self,
        now_s: float,
        command: JointSetpoint,
        qd_ref: np.ndarray,
        occupancy: Occupancy,
        rows: PairRows,
        stopping_s: float,
    ) -> LawCommand: ...


class SpeedScaling:
    """ISO/TS 15066 speed scaling of the whole reference (see the module docstring); SSM only,
    never verified."""

    shield = "ssm"
    verifier = None

    def __init__(self, context: LoopContext, *, shield: str, fixed_surfaces: FixedSurfaces) -> None:
        self._ctx = context

    def occupancy(self, estimates, usable, now_s, stopping_s) -> Occupancy:
        """The skeleton as reported, taken as the skeleton now: each person's capsules at their
        own sense time, with no latency compensation and no growth (people whose newest frames
        were sensed at different times, after a lost frame or a latency spike, included)."""
        if not estimates:
            return Occupancy(SweptVolumes.empty(now_s, 0.0))
        occ = self._ctx.occupancy
        reported = [
            dataclasses.replace(occ.volumes(e, e.stamp_s, 0.0), now_s=float(now_s)) for e in estimates
        ]
        return Occupancy(SweptVolumes.concat(reported))

    def pair_volumes(self, occupancy: Occupancy) -> SweptVolumes:
        return occupancy.reach

    def command(self, now_s, command, qd_ref, occupancy, rows: PairRows, stopping_s) -> LawCommand:
        """The largest s in [0, 1] with every close pair's speed toward the person (the pairs of
        `rows`, the reported skeleton) within the SSM limit, applied to the whole reference."""
        p = self._ctx.params
        x, scale = qd_ref, 1.0
        n, J, d, _, _ = rows.select(
            rows.distance_m, rows.distance_m < p.relevance_distance_m, p.max_pairs_per_kind
        )
        if len(d):
            limits = speed_limit_toward(
                distance_m=np.maximum(d, 0.0),
                stopping_time_s=stopping_s,
                reaction_time_s=self._ctx.reaction_time_s,
                params=p.ssm,
            )
            toward = np.einsum("ki,kij,j->k", n, J, qd_ref)  # (K,) [m/s]
            approaching = toward > 1e-6
            if np.any(approaching):
                scale = float(np.clip(np.min(limits[approaching] / toward[approaching]), 0.0, 1.0))
                x = qd_ref * scale
        faults = []
        if scale <= 0.0:
            faults.append(Fault(FaultCode.SEPARATION, "speed scaled to 0: a person is within S_p"))
        info = {
            "speed_scale": scale,
            "min_reach_distance_m": float(rows.distance_m.min()) if rows.distance_m.size else np.inf,
        }
        return LawCommand(x, faults, scale < 1.0 - 1e-9, scale > 0.0, info)


class VelocityQp:
    """The velocity QP under the separation limits `self.limits`, verified (see the module
    docstring)."""

    def __init__(self, context: LoopContext, *, shield: str, fixed_surfaces: FixedSurfaces) -> None:
        self._ctx = ctx = context
        p = ctx.params
        self.shield = shield
        self._pfl = PermissibleSpeeds(p.pfl) if shield == "pfl" else None
        self.fixed_surfaces = fixed_surfaces  # where a contact would clamp (PFL)
        self.verifier = (
            VerifiedShield(
                PANDA_LIMITS.qdd_max_radps2, PANDA_LIMITS.qddd_max_radps3, interval_s=p.shield_interval_s
            )
            if p.verify
            else None
        )
        self._intention = IntentionPredictor()
        self._pin_model = ctx.kinematics.model
        self._pin_data = self._pin_model.createData()  # for the TCP Jacobian and the mass matrix
        self._tcp_frame = self._pin_model.getFrameId(HAND_TCP_FRAME)
        self._qdd_qp = PANDA_LIMITS.qdd_max_radps2 * p.qp_acceleration_fraction
        # The ISO/TS 15066 rows on the current occupancy: under PFL every human term is counted
        # once. The occupancy has already grown over the estimate's age (the latency) and holds
        # Z_d, so the rows' S_h takes the loop's own reaction time and no second Z_d. The robot's
        # own travel S_r = v_r T_r keeps the perception latency in T_r, as ISO/TS 15066 5.5.4.2.3
        # counts it (the assessor does): with the loop's T_r alone the hand entered the assessor's
        # S_p at 0.57 m/s in fast_approach. Under the SSM shield the rows keep the assessor's S_p
        # whole (latency in S_h, Z_d again): with the human terms counted once the robot entered
        # it in fast_approach (0.03 s), which SSM alone cannot allow.
        once = shield == "pfl"
        row_reaction_s = ctx.loop_reaction_s if once else ctx.reaction_time_s
        row_ssm = dataclasses.replace(p.ssm, human_uncertainty_m=0.0) if once else p.ssm
        cones = Cones(p.max_cone_pairs, p.cone_half_angle_rad, p.cone_deceleration_mps2)
        # the separation limits, in the order their rows enter the QP
        self.limits = (
            ReachableSetLimit(p.ssm, p.max_robot_point_speed_mps, p.max_pairs_per_kind, cones),
            IsoSeparationLimit(
                row_ssm,
                row_reaction_s,
                p.ssm_check_distance_m,
                p.max_robot_point_speed_mps,
                p.max_ssm_pairs,
                cones,
                p.pfl.deceleration_mps2 if self._pfl is not None else None,
            ),
            VelocityDamper(p.damper_influence_m, p.damper_security_m, p.max_pairs_per_kind),
            PreemptionLimit(p.preemption_time_s, p.max_robot_point_speed_mps, p.max_pairs_per_kind),
        )

    # ---------------------------------------------------------------- occupancy
    def occupancy(self, estimates, usable, now_s, stopping_s) -> Occupancy:
        """The reachable occupancy over T_r + T_s from the sense times, the current one, and the
        intention predictions (on `usable`, the estimates with their velocities)."""
        horizon_s = self._ctx.loop_reaction_s + stopping_s
        reach = self.volumes(estimates, now_s, horizon_s)
        current = (
            self.current_from_reach(reach, horizon_s)
            if not self._ctx.params.trust_velocity
            else self.volumes(estimates, now_s, 0.0)
        )
        predictions = tuple(self._intention.predict(e, now_s, horizon_s) for e in usable)
        return Occupancy(reach, current, predictions)

    def pair_volumes(self, occupancy: Occupancy) -> SweptVolumes:
        """The current occupancy (the reachable one differs by radius only)."""
        return occupancy.current

    def volumes(self, estimates: list[HumanEstimate], now_s: float, horizon_s: float) -> SweptVolumes:
        """Every person's reachable occupancy from their sense time to `now_s + horizon_s`."""
        if not estimates:
            return SweptVolumes.empty(now_s, horizon_s)
        return SweptVolumes.concat([self._ctx.occupancy.volumes(e, now_s, horizon_s) for e in estimates])

    def current_from_reach(self, reach: SweptVolumes, horizon_s: float) -> SweptVolumes:
        """The occupancy now (grown over the latency only) from the one over the horizon: with the
        position-only model the capsules share their axes and differ by v_max * horizon in radius
        (exact; tested against computing it directly)."""
        return SweptVolumes(
            reach.a_world_m, reach.b_world_m,
            readonly(reach.radius_m - self._ctx.params.occupancy.v_max_mps * horizon_s),
            reach.track_id, reach.part, reach.velocity_world_mps, reach.velocity_known, reach.stamp_s,
            reach.now_s, 0.0,
        )  # fmt: skip

    # ---------------------------------------------------------------- the command
    def permissible_speeds(self, q_rad: np.ndarray, current: SweptVolumes):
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
                gap = self.fixed_surfaces.capsule_gap_m(
                    current.a_world_m[new], current.b_world_m[new], current.radius_m[new]
                )
                clamped[new], known[new] = gap < self._ctx.params.pfl.clamp_margin_m, True
            return self._pfl.speed_mps(part[vols], effective_mass_kg(M_inv, J, n), clamped[vols])

        return speeds

    def command(self, now_s, command, qd_ref, occupancy, rows: PairRows, stopping_s) -> LawCommand:
        p, ctx = self._ctx.params, self._ctx
        contact = self.permissible_speeds(command.q_rad, occupancy.current)
        t_build = time.perf_counter()
        fraction = p.pfl.command_fraction
        geometry = TickGeometry.build(
            ctx.kinematics,
            command,
            ctx.period_s,
            occupancy.current,
            occupancy.reach,
            rows,
            stopping_s=stopping_s,
            reaction_time_s=ctx.reaction_time_s,
            # what the QP plans with: a share of the permissible speed
            permissible=lambda n, J, vols: fraction * contact(n, J, vols),
            predictions=occupancy.predictions,
        )
        stacked = LimitRows.concat([limit.rows(geometry) for limit in self.limits]).merged()
        within_sp, d_reach = stacked.within_sp, geometry.d_reach
        K = len(stacked)
        pin.computeFrameJacobian(self._pin_model, self._pin_data, command.q_rad, self._tcp_frame)
        J_task = pin.getFrameJacobian(
            self._pin_model, self._pin_data, self._tcp_frame, pin.LOCAL_WORLD_ALIGNED
        )
        inputs = QpInputs.unchecked(  # from validated parts; tests check every tick's (`checked`)
            q_rad=command.q_rad,
            qd_radps=command.qd_radps,
            dt_s=ctx.period_s,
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
        # the separation rows never ask more than braking gives (control.qp.build_qp): a
        # feasible QP keeps the robot from approaching anyone it could reach, so a stop is
        # released once the faults are gone, even next to a person (who the QP still yields to)
        return LawCommand(
            x,
            faults,
            bool(K) and outcome.solved,
            not faults,
            info,
            t_solve - t_build,
            t_done - t_solve,
            contact if self._pfl is not None else None,
        )
