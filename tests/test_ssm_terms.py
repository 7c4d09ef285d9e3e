"""ISO/TS 15066 protective separation distance: every term against hand-computed values."""

import pytest

from control.ssm import (
    SsmParameters,
    human_approach_speed,
    human_travel,
    protective_separation,
    robot_reaction_travel,
    speed_limit_toward,
)


def test_iso13855_speeds():
    assert human_approach_speed(1.0) == 1.6
    assert human_approach_speed(0.5) == 2.0
    assert human_approach_speed(0.3, measured_mps=0.7) == 0.7


def test_terms_hand_computed():
    # v_h = 1.6 m/s (d = 1 m), T_r = 0.25 s, T_s = 0.2 s -> S_h = 1.6 * 0.45 = 0.72 m
    assert human_travel(1.6, 0.25, 0.2) == pytest.approx(0.72)
    # v_r = 0.5 m/s toward, T_r = 0.25 s -> S_r = 0.125 m; moving away contributes nothing
    assert robot_reaction_travel(0.5, 0.25) == pytest.approx(0.125)
    assert robot_reaction_travel(-0.5, 0.25) == 0.0
    params = SsmParameters(
        reaction_time_s=0.15, intrusion_distance_m=0.02, human_uncertainty_m=0.05, robot_uncertainty_m=0.01
    )
    terms = protective_separation(
        distance_m=1.0,
        robot_speed_toward_mps=0.5,
        stopping_distance_m=0.04,
        stopping_time_s=0.2,
        reaction_time_s=0.25,
        params=params,
    )
    assert (terms.S_h, terms.S_r, terms.S_s, terms.C, terms.Z_d, terms.Z_r) == pytest.approx(
        (0.72, 0.125, 0.04, 0.02, 0.05, 0.01)
    )
    assert terms.S_p == pytest.approx(0.72 + 0.125 + 0.04 + 0.02 + 0.05 + 0.01)


def test_parameters_reject_negative():
    with pytest.raises(ValueError, match="reaction_time_s"):
        SsmParameters(reaction_time_s=-0.1)


def test_speed_limit_inverts_the_separation_distance():
    params = SsmParameters()
    d, T_s, T_r = 1.2, 0.2, 0.3
    v = speed_limit_toward(distance_m=d, stopping_time_s=T_s, reaction_time_s=T_r, params=params)
    # at that speed, with S_s = v T_s / 2, the separation is exactly S_p
    terms = protective_separation(
        distance_m=d,
        robot_speed_toward_mps=v,
        stopping_distance_m=v * T_s / 2,
        stopping_time_s=T_s,
        reaction_time_s=T_r,
        params=params,
    )
    assert terms.S_p == pytest.approx(d)
    assert v == pytest.approx((1.2 - 1.6 * 0.5 - 0.06) / 0.4)
    # inside S_p(0) nothing toward the person is allowed
    assert speed_limit_toward(distance_m=0.3, stopping_time_s=T_s, reaction_time_s=T_r, params=params) == 0.0
