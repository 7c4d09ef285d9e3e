"""`LoopParams`: the safety loop's settings (a scenario's `controller.params`), validated by
pydantic (``robots.config_model``). Its own module, so that the scenario layer can validate them
without importing the loop."""

from __future__ import annotations

import math
from dataclasses import field
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from control.monitor import MonitorParams
from control.pfl import PflParameters
from control.qp import DEFAULT_SOLVER, SOLVER_SETTINGS
from control.ssm import SsmParameters
from planner.prediction import OccupancyParameters
from robots.config_model import FieldError, NonNegativeFloat, PositiveFloat, PositiveInt, config_model

__all__ = ["LoopParams"]

QpSolver = Literal[tuple(SOLVER_SETTINGS)]  # the qpsolvers backends `control.qp.solve` has settings for


@config_model()  # a bad value raises robots.config_model.FieldError, a ValueError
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
    shield_interval_s: PositiveFloat = 0.04
    monitor: MonitorParams = field(default_factory=MonitorParams)
    occupancy: OccupancyParameters = field(default_factory=OccupancyParameters)
    solver: QpSolver = DEFAULT_SOLVER
    relevance_distance_m: PositiveFloat = 2.5
    max_robot_point_speed_mps: PositiveFloat = 2.5
    max_pairs_per_kind: PositiveInt = 40
    max_ssm_pairs: PositiveInt = 200
    ssm_check_distance_m: PositiveFloat = 1.0
    creep_speed_mps: PositiveFloat = 0.1
    max_cone_pairs: PositiveInt = 200
    cone_half_angle_rad: Annotated[float, Field(gt=0.0, lt=math.pi / 2)] = 0.5
    cone_deceleration_mps2: PositiveFloat = 2.0
    damper_influence_m: PositiveFloat = 0.3
    damper_security_m: NonNegativeFloat = 0.05
    damper_gain_mps: PositiveFloat = 1.0
    preemption_time_s: PositiveFloat = 0.5
    qp_acceleration_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = 0.8
    yielding_tol_radps: NonNegativeFloat = 1e-3
    trust_velocity: bool = False
    posture_weight: NonNegativeFloat = 1.0

    @model_validator(mode="after")
    def _security_inside_influence(self) -> Self:
        if not self.damper_security_m < self.damper_influence_m:
            raise FieldError(
                "damper_security_m",
                f"{self.damper_security_m} must be < damper_influence_m = {self.damper_influence_m}",
            )
        return self
