"""Solving the velocity QP: `solve_qp(problem, solver) -> QpOutcome`, never raising.

DEFAULT_SOLVER = "daqp", chosen by measurement on our own QPs (`python bench/bench_qp.py`,
seed 0, qpsolvers 4.13.0; 2 CPU cores shared with other jobs, so absolute times are
pessimistic, ratios are to OSQP-through-qpsolvers measured in the same run, interleaved).

Random Panda states, 0-20 pairs, 2000 problems (73 infeasible):

    solver       median us  p99 us  x osqp  failed  max viol  max|x-ref|
    daqp             106.3   236.3   0.098       0   6.8e-14     7.8e-12
    quadprog         116.1   283.0   0.107       0   1.1e-15     (reference)
    piqp             161.0   349.7   0.149       0   2.2e-11     6.0e-04
    proxqp           239.8   478.7   0.222      30   1.0e-09     6.6e-03
    osqp-native      226.5   853.6   0.210       3   1.0e-07     9.0e-06
    osqp            1081.0  2378.9   1.000       4   9.9e-08     1.1e-05
    clarabel        1347.0  2650.0   1.246       0   1.6e-12     3.9e-04

Closed-loop sequence at 30 Hz, 10 pairs, 2000 ticks (native OSQP warm-started):

    daqp 103.8 / 221.0 us (0.093), quadprog 116.8 / 256.0 (0.105), osqp-native 159.0 / 326.2
    (0.143), piqp 159.2 / 302.9 (0.143), proxqp 157.6 / 344.7 (0.141), osqp 1115.6 / 1861.7
    (1.000), clarabel 1399.9 / 2475.4 (1.255); no failures.

Why DAQP: fastest median and p99 on both sets (about 10x OSQP through qpsolvers, as pink and
IsaacLab found), no failures, and exact (dual active-set): its x agrees with quadprog to 1e-11
and its violations are at rounding level. quadprog is as exact and about 10% slower: the
fallback. OSQP is looser (violations up to 1e-7 even at eps_abs 1e-7) and reported 4 feasible
problems unsolved; warm-starting it natively (`NativeOsqpSolver`) makes it 7x faster on the
sequence but still 1.5x slower than DAQP through qpsolvers. ProxQP failed 30 feasible problems
(662 at its default tolerances); the interior-point solvers (PIQP, Clarabel) stop up to 6e-4 rad/s
from the optimum along the weakly penalised posture directions (P's smallest eigenvalue is
posture_weight + regularisation = 0.0101).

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
