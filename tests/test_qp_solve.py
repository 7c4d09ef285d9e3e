"""Solving the controller QP: tracking, active separation constraints, typed infeasibility,
agreement between solvers, and the warm-started native OSQP."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers

from control.qp import (
    DEFAULT_SOLVER,
    NativeOsqpSolver,
    QpInputs,
    QpStatus,
    UnknownSolver,
    build_qp,
    check_solver,
    solve_qp,
)
from robots.panda import HAND_TCP_FRAME, HOME_Q_RAD, PANDA_LIMITS, pinocchio_model

DT_S = 1.0 / 30.0
SOLVERS = sorted(qpsolvers.available_solvers)


@pytest.fixture(scope="module")
def tcp_jacobian():
    model = pinocchio_model()
    data = model.createData()
    frame = model.getFrameId(HAND_TCP_FRAME)

    def jacobian(q_rad: np.ndarray) -> np.ndarray:
        return pin.computeFrameJacobian(model, data, q_rad, frame, pin.LOCAL_WORLD_ALIGNED)  # (6, 7)

    return jacobian


def _inputs(J_task, twist, qd=None, pairs=None, **kw) -> QpInputs:
    pairs = pairs or {}
    k = len(pairs.get("distance_m", []))
    return QpInputs(
        q_rad=np.array(HOME_Q_RAD),
        qd_radps=np.zeros(7) if qd is None else qd,
        dt_s=DT_S,
        J_task=J_task,
        twist_task=twist,
        q_posture_rad=np.array(HOME_Q_RAD),
        normal_world=np.array(pairs.get("normal_world", np.zeros((0, 3)))).reshape(k, 3),
        J_point=np.array(pairs.get("J_point", np.zeros((0, 3, 7)))).reshape(k, 3, 7),
        distance_m=np.array(pairs.get("distance_m", []), dtype=float),
        human_speed_toward_mps=np.array(pairs.get("human_speed_toward_mps", [0.0] * k), dtype=float),
        ssm_speed_limit_mps=np.array(pairs.get("ssm_speed_limit_mps", [1.0] * k), dtype=float),
        **kw,
    )


def _tcp_pair(J, normal, distance_m, ssm_mps, human_mps=0.0) -> dict:
    """One pair whose robot witness point is the TCP."""
    return dict(
        normal_world=[normal],
        J_point=[J[:3]],
        distance_m=[distance_m],
        ssm_speed_limit_mps=[ssm_mps],
        human_speed_toward_mps=[human_mps],
    )


def test_default_solver_is_installed():
    assert check_solver(DEFAULT_SOLVER) == DEFAULT_SOLVER
    with pytest.raises(UnknownSolver):
        check_solver("no-such-solver")


@pytest.mark.parametrize("solver", SOLVERS)
def test_no_pairs_tracks_a_reachable_twist(tcp_jacobian, solver):
    J = tcp_jacobian(np.array(HOME_Q_RAD))
    twist = np.array([0.05, -0.03, 0.02, 0.0, 0.1, 0.0])
    qd = np.linalg.pinv(J) @ twist  # already moving at the target: reachable within one tick
    outcome = solve_qp(build_qp(_inputs(J, twist, qd=qd, posture_weight=0.0, regularisation=1e-6)), solver)
    assert outcome.status is QpStatus.SOLVED, outcome.message
    np.testing.assert_allclose(J @ outcome.x_radps, twist, atol=1e-4)
    assert outcome.max_violation <= 1e-6 and outcome.solve_time_s > 0 and outcome.solver == solver


@pytest.mark.parametrize("solver", SOLVERS)
def test_pair_constraint_is_active_when_the_task_pushes_toward_the_human(tcp_jacobian, solver):
    J = tcp_jacobian(np.array(HOME_Q_RAD))
    n = np.array([1.0, 0.0, 0.0])  # human straight ahead in +x
    twist = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])  # the task pushes the TCP toward the human
    # SSM limit 0.05 m/s; damper at d = 0.2: 1.0 * 0.15 / 0.25 - 0.1 = 0.5 (SSM is tighter).
    inputs = _inputs(J, twist, pairs=_tcp_pair(J, n, 0.2, 0.05, human_mps=0.1))
    outcome = solve_qp(build_qp(inputs), solver)
    assert outcome.status is QpStatus.SOLVED, outcome.message
    speed_toward = n @ (J[:3] @ outcome.x_radps)
    assert speed_toward <= 0.05 + 1e-6
    assert speed_toward == pytest.approx(0.05, abs=1e-5)  # active
    # The damper binds when it is tighter: d = 0.08, approaching human 0.1 -> 0.12 - 0.1 = 0.02.
    inputs = _inputs(J, twist, pairs=_tcp_pair(J, n, 0.08, 0.05, human_mps=0.1))
    outcome = solve_qp(build_qp(inputs), solver)
    assert n @ (J[:3] @ outcome.x_radps) == pytest.approx(0.02, abs=1e-5)


def test_moving_away_from_the_human_is_not_restricted(tcp_jacobian):
    J = tcp_jacobian(np.array(HOME_Q_RAD))
    twist = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    qd = np.linalg.pinv(J) @ twist
    free = solve_qp(build_qp(_inputs(J, twist, qd=qd)))
    behind = _tcp_pair(J, np.array([-1.0, 0.0, 0.0]), 0.1, 0.0, human_mps=0.05)  # human behind
    constrained = solve_qp(build_qp(_inputs(J, twist, qd=qd, pairs=behind)))
    np.testing.assert_allclose(constrained.x_radps, free.x_radps, atol=1e-9)


@pytest.mark.parametrize("solver", [*SOLVERS, "native"])
def test_infeasible_limits_give_an_infeasible_outcome(tcp_jacobian, solver):
    J = tcp_jacobian(np.array(HOME_Q_RAD))
    solve = NativeOsqpSolver().solve if solver == "native" else lambda p: solve_qp(p, solver)
    # Joint 4 is 0.03 rad from q_max - margin and moving toward it at 2 rad/s: one tick of full
    # deceleration (12.5 / 30 = 0.42 rad/s) cannot bring it under the braking bound.
    q = np.array(HOME_Q_RAD)
    q[3] = PANDA_LIMITS.q_max_rad[3] - 0.05 - 0.03
    qd = np.zeros(7)
    qd[3] = 2.0
    inputs = _inputs(J, np.zeros(6), qd=qd)
    inputs = replace(inputs, q_rad=q)
    outcome = solve(build_qp(inputs))
    assert outcome.status is QpStatus.INFEASIBLE and outcome.x_radps is None
    # A pair row no velocity within the acceleration limits could satisfy (the human 0.06 m away
    # and approaching at 2 m/s while the arm is at rest) is relaxed to what braking gives: at
    # rest, standing still
    pair = _tcp_pair(J, np.array([1.0, 0.0, 0.0]), 0.06, 0.0, human_mps=2.0)
    outcome = solve(build_qp(_inputs(J, np.zeros(6), pairs=pair)))
    assert outcome.status is QpStatus.SOLVED, outcome.message
    np.testing.assert_allclose(outcome.x_radps, 0.0, atol=1e-3)  # interior-point solvers: ~3e-4


def test_every_solver_gives_the_same_x(tcp_jacobian):
    rng = np.random.default_rng(7)
    J = tcp_jacobian(np.array(HOME_Q_RAD))
    k = 4
    normals = rng.normal(size=(k, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    pairs = dict(
        normal_world=normals,
        J_point=np.repeat(J[None, :3], k, axis=0) * rng.uniform(0.3, 1.0, (k, 1, 1)),
        distance_m=rng.uniform(0.1, 0.4, k),
        ssm_speed_limit_mps=rng.uniform(0.0, 0.1, k),
    )
    twist = np.array([0.2, 0.1, -0.1, 0.0, 0.2, 0.0])
    problem = build_qp(_inputs(J, twist, qd=rng.uniform(-0.2, 0.2, 7), pairs=pairs, posture_weight=1.0))
    reference = solve_qp(problem, "daqp")
    assert reference.solved
    assert np.max(problem.G @ reference.x_radps - problem.h) > -1e-9  # some pair is active
    for solver in [*SOLVERS, "native"]:
        outcome = NativeOsqpSolver().solve(problem) if solver == "native" else solve_qp(problem, solver)
        assert outcome.solved, (solver, outcome.message)
        np.testing.assert_allclose(outcome.x_radps, reference.x_radps, atol=2e-5, err_msg=solver)


def test_native_osqp_warm_start_matches_qpsolvers_osqp(tcp_jacobian):
    native = NativeOsqpSolver(max_pairs=5)
    q = np.array(HOME_Q_RAD)
    qd = np.zeros(7)
    for tick in range(30):
        J = tcp_jacobian(q)
        k = tick % 4  # the number of pairs changes; the workspace is kept
        pairs = dict(
            normal_world=[[1.0, 0.0, 0.0]] * k,
            J_point=[J[:3] * (1.0 - 0.1 * i) for i in range(k)],
            distance_m=[0.2 + 0.01 * tick] * k,
            ssm_speed_limit_mps=[0.05] * k,
        )
        inputs = replace(_inputs(J, np.array([0.2, 0, 0, 0, 0, 0]), qd=qd, pairs=pairs), q_rad=q)
        problem = build_qp(inputs)
        warm, cold = native.solve(problem), solve_qp(problem, "osqp")
        assert warm.solved and cold.solved, (warm.message, cold.message)
        np.testing.assert_allclose(warm.x_radps, cold.x_radps, atol=1e-5)
        q, qd = q + warm.x_radps * DT_S, warm.x_radps


def test_solver_failures_are_outcomes_not_exceptions():
    bad = qpsolvers.Problem(-np.eye(7), np.ones(7), lb=-np.ones(7), ub=np.ones(7))  # not convex
    for solver in SOLVERS:  # some backends raise on it, some return a KKT point: never an exception
        assert isinstance(solve_qp(bad, solver).status, QpStatus)
    if "quadprog" in SOLVERS:  # quadprog raises ProblemError("matrix P is not positive definite")
        outcome = solve_qp(bad, "quadprog")
        assert outcome.status is QpStatus.FAILED and "ProblemError" in outcome.message
    assert solve_qp(bad, "no-such-solver").status is QpStatus.FAILED
    nan = qpsolvers.Problem(np.eye(7), np.full(7, np.nan), lb=-np.ones(7), ub=np.ones(7))
    for solver in SOLVERS:
        assert solve_qp(nan, solver).status is not QpStatus.SOLVED
    assert NativeOsqpSolver().solve(nan).status is not QpStatus.SOLVED
    too_many = qpsolvers.Problem(
        np.eye(7), np.zeros(7), np.ones((3, 7)), np.ones(3), lb=-np.ones(7), ub=np.ones(7)
    )
    outcome = NativeOsqpSolver(max_pairs=2).solve(too_many)
    assert outcome.status is QpStatus.FAILED and "max_pairs" in outcome.message
