"""Solving the velocity QP: `solve_qp(problem, solver) -> QpOutcome`, never raising.

DEFAULT_SOLVER = "daqp", chosen by measurement on our own QPs (`python bench/bench_qp.py`; the
measurement behind the choice is in the CHANGELOG): the fastest median and p99, no failures, and
exact (dual active-set, its solutions agree with quadprog's to 1e-11). quadprog is the fallback.

Settings: OSQP's polishing is off because OSQP 1.1.3 prints "Polishing not needed" to stdout
on every such solve even with verbose=False; the tight eps_abs keeps it accurate instead.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import qpsolvers

from control.qp.errors import UnknownSolver
from control.qp.native_osqp import NativeOsqpSolver
from control.qp.outcome import (
    VIOLATION_TOL,
    QpOutcome,
    QpStatus,
    constraint_violation,
    empty_box_joints,
    is_infeasible,
)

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

# Per-solver settings, tightened where the defaults return loose solutions on our QP.
SOLVER_SETTINGS: dict[str, dict] = {
    "osqp": {"eps_abs": 1e-7, "eps_rel": 0.0, "polishing": False, "max_iter": 4000},
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0, "max_iter": 1000},  # defaults: 662 / 2000 failed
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
