"""Each separation limit of the QP alone, on one shared tick geometry."""

from __future__ import annotations

import numpy as np
import pytest
from loop_driver import LATENCY_S, estimate, standing_person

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
from control.ssm import SsmParameters, speed_limit_toward
from planner.geometry import RobotCapsuleKinematics
from planner.prediction import ReachableOccupancy
from planner.prediction.intention import IntentionPrediction
from robots.human.motion import Intention
from robots.interface import JointSetpoint
from robots.panda import HOME_Q_RAD

SSM = SsmParameters()
CONES = Cones(max_pairs=200, half_angle_rad=0.5, deceleration_mps2=2.0)
T_R = SSM.reaction_time_s + LATENCY_S + 1 / 30


def geometry(x_m: float, *, permissible=None, qd=None, predictions=()) -> TickGeometry:
    kin = RobotCapsuleKinematics()
    kin.update(HOME_Q_RAD)
    command = JointSetpoint(0.0, HOME_Q_RAD, np.zeros(7) if qd is None else qd, np.zeros(7))
    occupancy = ReachableOccupancy()
    e = estimate(-LATENCY_S, standing_person(x_m))
    current, reach = occupancy.volumes(e, 0.0, 0.0), occupancy.volumes(e, 0.0, 0.3)
    return TickGeometry.build(
        kin,
        command,
        1 / 30,
        current,
        reach,
        PairRows(kin, current),
        stopping_s=0.1,
        reaction_time_s=T_R,
        permissible=permissible or (lambda n, J, vols: np.zeros(len(vols))),
        predictions=predictions,
    )


def test_reachable_set_limit_is_the_slack_over_the_reaction_and_never_below_pfl():
    g = geometry(1.0)
    limit = ReachableSetLimit(SSM, 2.5, 40, CONES)
    rows = limit.rows(g)
    n, J, d, _, _ = g.reach_rows.select(g.d_reach, g.d_reach < 2.5 * (T_R + 0.05), 40)
    expected = np.maximum(d - SSM.intrusion_distance_m - SSM.robot_uncertainty_m, 0.0) / (T_R + 0.05)
    np.testing.assert_array_equal(rows.speed_limit_mps[: len(d)], expected)
    assert len(rows) == len(d) + 4 * np.count_nonzero(expected <= 0.0)  # four cone rows inside the set
    floor = limit.rows(geometry(1.0, permissible=lambda n, J, vols: np.full(len(vols), 0.2)))
    assert np.all(floor.speed_limit_mps[: len(d)] >= 0.2) and floor.relaxed > 0
    assert len(limit.rows(geometry(6.0))) == 0


def test_iso_limit_inverts_s_p_and_reports_points_within_it():
    g = geometry(0.9)
    limit = IsoSeparationLimit(SSM, T_R, 1.0, 2.5, 200, CONES)
    rows = limit.rows(g)
    near = g.rows.distance_m < 1.0 + 2.5 * (T_R + 0.1)
    n, J, d, _, _ = g.rows.select(g.rows.distance_m, near, 200)
    expected = speed_limit_toward(
        distance_m=np.maximum(d, 0.0), stopping_time_s=0.1, reaction_time_s=T_R, params=SSM
    )
    np.testing.assert_allclose(rows.speed_limit_mps[: len(d)], expected)
    assert len(rows.within_sp) == np.count_nonzero(expected <= 0.0) > 0
    # under PFL with every part touchable at 0.2 m/s, no point is held, and no row asks below 0.2
    pfl = IsoSeparationLimit(SSM, T_R, 1.0, 2.5, 200, CONES, pfl_deceleration_mps2=3.0)
    relaxed = pfl.rows(geometry(0.9, permissible=lambda n, J, vols: np.full(len(vols), 0.2)))
    assert len(relaxed.within_sp) == 0 and np.all(relaxed.speed_limit_mps >= 0.2 - 1e-12)


def test_cones_fall_from_the_current_speed_to_the_floor():
    qd = np.full(7, 0.3)
    g = geometry(0.9, qd=qd)
    n, J, _, _, key = g.rows.select(g.rows.distance_m, g.rows.distance_m < 0.1, 5)
    rows = CONES.rows(g, n, J, np.zeros(len(n)), np.full(len(n), 0.05), key)
    assert len(rows) == 4 * len(n) and len(np.unique(rows.key)) == len(rows)
    now = np.einsum("ki,kij,j->k", rows.normal, rows.J, qd)
    np.testing.assert_allclose(rows.speed_limit_mps, np.maximum(now - 2.0 / 30, 0.05))
    assert len(CONES.rows(g, n, J, np.ones(len(n)), np.zeros(len(n)), key)) == 0  # outside: none


def test_rows_of_one_pair_merge_into_one_with_the_tightest_limit_and_distance():
    """The reachable-set, ISO and damper rows of one pair share g_k: merged, one row keeps the
    smallest speed limit and damper distance, and the QP's rows allow the same velocities."""
    g = geometry(0.75)
    limits = (
        ReachableSetLimit(SSM, 2.5, 40, CONES),
        IsoSeparationLimit(SSM, T_R, 1.0, 2.5, 200, CONES),
        VelocityDamper(0.3, 0.05, 40),
    )
    stacked = LimitRows.concat([limit.rows(g) for limit in limits])
    merged = stacked.merged()
    assert len(np.unique(stacked.key)) == len(merged) < len(stacked)
    for i, k in enumerate(merged.key):
        same = stacked.key == k
        assert merged.speed_limit_mps[i] == stacked.speed_limit_mps[same].min()
        assert merged.distance_m[i] == stacked.distance_m[same].min()
        np.testing.assert_array_equal(merged.J[i], stacked.J[np.flatnonzero(same)[0]])
    # the same feasible set: every row's right-hand side as build_qp forms it
    damper = lambda d: np.where(d < 0.3, 1.0 * (d - 0.05) / 0.25, np.inf)  # noqa: E731
    rhs = lambda r: np.minimum(r.speed_limit_mps, damper(r.distance_m))  # noqa: E731
    for i, k in enumerate(merged.key):
        assert rhs(merged)[i] == rhs(stacked)[stacked.key == k].min()


def test_damper_rows_only_within_influence_and_never_below_security():
    g = geometry(0.75)
    rows = VelocityDamper(0.3, 0.05, 40).rows(g)
    assert len(rows) == min(40, np.count_nonzero(g.rows.distance_m < 0.3)) > 0
    assert np.all(rows.distance_m >= 0.05) and np.all(rows.speed_limit_mps == 1e3)


@pytest.mark.parametrize("moving", [False, True])
def test_preemption_rows_only_for_moving_predictions(moving):
    path = IntentionPrediction(
        track_id=0,
        intention=Intention.REACH,
        probability=0.9,
        active_part="right_hand",
        moving=moving,
        times_s=np.array([0.0, 0.5]),
        path_world_m=np.array([[0.5, 0.0, 0.2], [0.6, 0.0, 0.2]]),
        goal_world_m=np.array([0.6, 0.0, 0.2]),
        a_world_m=np.array([[0.5, 0.0, 0.2]]),
        b_world_m=np.array([[0.6, 0.0, 0.2]]),
        radius_m=np.array([0.1]),
    )
    rows = PreemptionLimit(0.5, 2.5, 40).rows(geometry(3.0, predictions=(path,)))
    if not moving:
        assert len(rows) == 0
    else:
        assert len(rows) > 0 and np.all(rows.speed_limit_mps >= 0.0)
        assert np.all(rows.speed_limit_mps <= 2.5)  # only pairs within 2.5 m/s x 0.5 s


def test_rows_stack_in_order():
    g = geometry(0.9)
    blocks = [
        VelocityDamper(0.3, 0.05, 40).rows(g),
        IsoSeparationLimit(SSM, T_R, 1.0, 2.5, 200, CONES).rows(g),
    ]
    stacked = LimitRows.concat(blocks)
    assert len(stacked) == sum(len(b) for b in blocks)
    np.testing.assert_array_equal(stacked.speed_limit_mps[: len(blocks[0])], blocks[0].speed_limit_mps)
    assert len(LimitRows.concat([LimitRows(), LimitRows()])) == 0
