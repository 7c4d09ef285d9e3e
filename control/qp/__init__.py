"""The QP velocity controller: joint velocities that track the task within the joint limits,
the velocity dampers and the SSM speed limits. Build (`build_qp`) apart from solve (`solve_qp`,
`NativeOsqpSolver`); a solve returns a typed `QpOutcome`."""

from control.qp.errors import InvalidQpInputs, QpError, UnknownSolver
from control.qp.joint_limits import (
    JointAccelerationLimit,
    JointPositionLimit,
    JointVelocityLimit,
    joint_velocity_bounds,
    stoppable_speed_radps,
)
from control.qp.native_osqp import NativeOsqpSolver
from control.qp.outcome import QpOutcome, QpStatus, constraint_violation, is_infeasible
from control.qp.problem import QpInputs, build_qp, qp_objective
from control.qp.separation import damper_speed_limit_mps, separation_rows
from control.qp.solve import DEFAULT_SOLVER, SOLVER_SETTINGS, VIOLATION_TOL, check_solver, solve_qp

__all__ = [
    "DEFAULT_SOLVER",
    "SOLVER_SETTINGS",
    "VIOLATION_TOL",
    "InvalidQpInputs",
    "JointAccelerationLimit",
    "JointPositionLimit",
    "JointVelocityLimit",
    "NativeOsqpSolver",
    "QpError",
    "QpInputs",
    "QpOutcome",
    "QpStatus",
    "UnknownSolver",
    "build_qp",
    "check_solver",
    "constraint_violation",
    "damper_speed_limit_mps",
    "is_infeasible",
    "joint_velocity_bounds",
    "qp_objective",
    "separation_rows",
    "solve_qp",
    "stoppable_speed_radps",
]
