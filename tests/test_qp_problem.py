"""The QP as built: hand-derived matrices, the documented constraint forms, input validation."""

from __future__ import annotations

import numpy as np
import pytest

from control.qp import InvalidQpInputs, QpInputs, build_qp, stoppable_speed_radps

DT_S = 0.1


def _small_inputs(**overrides) -> QpInputs:
    """A case small enough to derive by hand: J_task = [I6 | 0], W = 2 I, three pairs."""
    J_task = np.hstack([np.eye(6), np.zeros((6, 1))])
    J_point = np.zeros((3, 3, 7))
    J_point[0, 0, :] = [1.0, 0.5, 0, 0, 0, 0, 0]  # x of pair 0's point moves with joints 1, 2
    J_point[1, 1, 2] = 2.0
    J_point[2, 2, 6] = 1.0
    fields = dict(
        q_rad=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        qd_radps=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2]),
        dt_s=DT_S,
        J_task=J_task,
        twist_task=np.array([0.1, -0.2, 0.0, 0.0, 0.0, 0.3]),
        q_posture_rad=np.array([0.1] * 6 + [1.1]),
        task_weight=np.full(6, 2.0),
        posture_gain_per_s=2.0,
        posture_weight=0.5,
        regularisation=0.1,
        q_min_rad=np.full(7, -1.0),
        q_max_rad=np.array([1.0] * 6 + [1.06]),
        qd_max_radps=np.full(7, 1.5),
        qdd_max_radps2=np.full(7, 10.0),
        position_margin_rad=0.05,
        normal_world=np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
        J_point=J_point,
        distance_m=np.array([0.175, 0.5, 0.1]),
        human_speed_toward_mps=np.array([0.2, 0.0, -0.5]),
        ssm_speed_limit_mps=np.array([0.4, 0.25, 1.0]),
    )
    fields.update(overrides)
    return QpInputs(**fields)


def test_objective_matches_hand_derivation():
    problem = build_qp(_small_inputs())
    # P = J'WJ + (w_p + lam) I = diag(2,...,2, 0) + 0.6 I
    np.testing.assert_allclose(problem.P, np.diag([2.6] * 6 + [0.6]), atol=1e-15)
    # c = -(J'W twist + w_p k_p (q_posture - q)) = -(2 [twist, 0] + 0.5 * 2 * 0.1)
    expected_c = -(2.0 * np.array([0.1, -0.2, 0.0, 0.0, 0.0, 0.3, 0.0]) + 0.1)
    np.testing.assert_allclose(problem.q, expected_c, atol=1e-15)


def test_joint_bounds_match_hand_derivation():
    problem = build_qp(_small_inputs())
    # Joints 1-6 at q = 0, qd = 0: acceleration limit 10 * 0.1 = 1.0 is tighter than 1.5 rad/s
    # and than the braking bound s(0.95) = -1 + sqrt(1 + 2 * 10 * 0.95) = 3.47.
    np.testing.assert_allclose(problem.ub[:6], 1.0)
    np.testing.assert_allclose(problem.lb[:6], -1.0)
    # Joint 7 at q = 1.0, 0.01 rad from q_max - margin = 1.01: s = -1 + sqrt(1 + 0.2).
    np.testing.assert_allclose(problem.ub[6], -1.0 + np.sqrt(1.2), rtol=1e-14)
    # Its lower bound is the acceleration limit qd - 1.0 = -0.8 (velocity 1.5, braking 5.2...).
    np.testing.assert_allclose(problem.lb[6], -0.8)


def test_pair_rows_match_hand_derivation():
    problem = build_qp(_small_inputs())
    expected_G = np.zeros((3, 7))
    expected_G[0, :2] = [1.0, 0.5]
    expected_G[1, 2] = 2.0
    expected_G[2, 6] = 1.0
    np.testing.assert_allclose(problem.G, expected_G)
    # Pair 0: damper 1.0 * (0.175 - 0.05) / 0.25 - 0.2 = 0.3 < SSM 0.4.
    # Pair 1: d = 0.5 >= d_i, damper inactive: SSM 0.25.
    # Pair 2: receding human clipped to 0: damper 1.0 * 0.05 / 0.25 = 0.2 < SSM 1.0.
    np.testing.assert_allclose(problem.h, [0.3, 0.25, 0.2], atol=1e-15)
    problem.check_constraints()


def test_no_pairs_gives_bounds_only():
    empty = dict(
        normal_world=np.zeros((0, 3)),
        J_point=np.zeros((0, 3, 7)),
        distance_m=np.zeros(0),
        human_speed_toward_mps=np.zeros(0),
        ssm_speed_limit_mps=np.zeros(0),
    )
    problem = build_qp(_small_inputs(**empty))
    assert problem.G is None and problem.h is None
    problem.check_constraints()


def test_damper_is_the_documented_separation_rate():
    """n.(J x) <= xi (d - d_s)/(d_i - d_s) - v_h  <=>  d_dot >= -xi (d - d_s)/(d_i - d_s),
    with d_dot the finite-difference rate of the distance between the moving points."""
    rng = np.random.default_rng(3)
    inputs = _small_inputs()
    problem = build_qp(inputs)
    n, J = inputs.normal_world[0], inputs.J_point[0]
    v_h = inputs.human_speed_toward_mps[0]
    p_robot, p_human = np.zeros(3), n * inputs.distance_m[0]
    eps = 1e-7
    for _ in range(20):
        x = rng.uniform(-1, 1, 7)
        d_next = np.linalg.norm((p_human - v_h * n * eps) - (p_robot + J @ x * eps))
        d_dot = (d_next - inputs.distance_m[0]) / eps
        damper_rate = -1.0 * (inputs.distance_m[0] - 0.05) / (0.3 - 0.05)
        assert (problem.G[0] @ x <= problem.h[0]) == (d_dot >= damper_rate), (d_dot, damper_rate)


def test_braking_bound_stops_before_the_limit_and_is_recursively_feasible():
    rng = np.random.default_rng(0)
    a, dt = rng.uniform(1, 20, 500), 1.0 / 30.0
    distance = rng.uniform(0.0, 1.0, 500)
    s = stoppable_speed_radps(distance, a, dt)
    np.testing.assert_array_less(s * dt + s * s / (2 * a), distance + 1e-12)
    # Braking at full deceleration from s keeps the next tick's bound satisfied.
    s_next = np.maximum(s - a * dt, 0.0)
    np.testing.assert_array_less(s_next, stoppable_speed_radps(distance - s * dt, a, dt) + 1e-12)
    # Inside the margin the bound is the plain position limit D / dt.
    np.testing.assert_allclose(stoppable_speed_radps(np.array([-0.01]), np.array([5.0]), dt), [-0.3])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("q_rad", np.zeros(6)),
        ("qd_radps", np.full(7, np.nan)),
        ("dt_s", 0.0),
        ("regularisation", 0.0),
        ("normal_world", np.array([[2.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])),
        ("security_distance_m", 0.3),
        ("J_point", np.zeros((2, 3, 7))),
        ("qdd_max_radps2", -np.ones(7)),
    ],
)
def test_invalid_inputs_name_the_field(field, value):
    with pytest.raises(InvalidQpInputs) as info:
        _small_inputs(**{field: value})
    assert info.value.field == field


def test_inputs_are_read_only_copies():
    q = np.zeros(7)
    inputs = _small_inputs(q_rad=q)
    q[0] = 5.0
    assert inputs.q_rad[0] == 0.0
    with pytest.raises(ValueError):
        inputs.q_rad[0] = 1.0


def test_a_joint_all_but_at_rest_brakes_to_zero_without_overflow():
    """A denormal joint speed (5e-324 rad/s) makes qdd dt / |qd| overflow: the braking command is
    still rest, and no RuntimeWarning (an error in this suite) escapes."""
    from control.qp.problem import uniform_braking_velocity

    qd = np.zeros(7)
    qd[2] = 5e-324
    out = uniform_braking_velocity(qd, np.full(7, 15.0), 1.0 / 30.0)
    assert np.array_equal(out, np.zeros(7))
    moving = np.array([0.3, 0.0, 5e-324, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(
        uniform_braking_velocity(moving, np.full(7, 3.0), 0.05), [0.15, 0, 0, 0, 0, 0, 0]
    )
