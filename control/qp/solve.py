"""Solving the velocity QP: `solve_qp(problem, solver) -> QpOutcome`, never raising.

DEFAULT_SOLVER: see the measurement below (bench/bench_qp.py).
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import qpsolvers

from control.qp.errors import UnknownSolver
from control.qp.native_osqp import NativeOsqpSolver
from control.qp.outcome import QpOutcome, QpStatus, constraint_violation, empty_box_joints, is_infeasible

__all__ = [
    "DEFAULT_SOLVER",
    "SOLVER_SETTINGS",
    "VIOLATION_TOL",
    "NativeOsqpSolver",
    "QpOutcome",
    "QpStatus",
    "check_solver",
    "solve_qp",
]

DEFAULT_SOLVER = "daqp"

# Largest constraint violation accepted as SOLVED [rad/s for bounds, m/s for pair rows].
VIOLATION_TOL = 1e-6

# Per-solver settings, tightened where the defaults return loose solutions on our QP.
SOLVER_SETTINGS: dict[str, dict] = {
    "osqp": {"eps_abs": 1e-7, "eps_rel": 0.0, "polishing": False, "max_iter": 4000},
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0, "max_iter": 1000},
    "piqp": {},
    "clarabel": {},
    "daqp": {},
    "quadprog": {},
}


def check_solver(solver: str) -> str:
    """`solver` if qpsolvers has it installed, else UnknownSolver (call at configuration time)."""
    if solver not in qpsolvers.available_solvers:
        raise UnknownSolver(solver, tuple(qpsolvers.available_solvers))
    return solver


def solve_qp(
    problem: qpsolvers.Problem,
    solver: str = DEFAULT_SOLVER,
    *,
    violation_tol: float = VIOLATION_TOL,
    initvals: np.ndarray | None = None,
) -> QpOutcome:
    """Solve `problem` with the qpsolvers backend `solver`; never raises.

    SOLVED only if the backend found a finite x that satisfies the constraints to
    `violation_tol`. INFEASIBLE when the bounds are empty or no x satisfies the constraints
    (checked independently when the backend fails). FAILED otherwise, with the reason.
    """
    start = time.perf_counter()

    def outcome(status: QpStatus, x=None, violation=np.inf, message: str = "") -> QpOutcome:
        return QpOutcome(status, x, time.perf_counter() - start, float(violation), solver, message)

    if solver not in qpsolvers.available_solvers:
        return outcome(QpStatus.FAILED, message=f"solver {solver!r} not installed")
    empty = empty_box_joints(problem)
    if empty.size:
        return outcome(QpStatus.INFEASIBLE, message=f"empty joint bounds at {empty}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solution = qpsolvers.solve_problem(
                problem, solver=solver, initvals=initvals, **SOLVER_SETTINGS.get(solver, {})
            )
    except Exception as e:  # noqa: BLE001 - backend errors become a typed outcome
        solution = None
        reason = f"{type(e).__name__}: {e}"
    else:
        reason = "solver found no solution"
    x = (
        None
        if solution is None or not solution.found or solution.x is None
        else np.asarray(solution.x, float)
    )
    if x is None or not np.all(np.isfinite(x)):
        status = QpStatus.INFEASIBLE if is_infeasible(problem) else QpStatus.FAILED
        return outcome(status, message=reason if x is None else "solution not finite")
    violation = constraint_violation(problem, x)
    if violation > violation_tol:
        return outcome(
            QpStatus.FAILED, violation=violation, message=f"violates constraints by {violation:.3g}"
        )
    return outcome(QpStatus.SOLVED, x, violation)
