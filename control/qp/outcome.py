"""Typed result of a QP solve, and the checks every solver's answer goes through.

A solver's own verdict is not trusted alone: a returned x must be finite and satisfy the
constraints to `violation_tol`, measured here on the problem itself (OSQP through qpsolvers can
return `found=True` with residuals near its 1e-3 default tolerance, pink #163). When a solver
finds nothing, the problem's feasibility is decided independently by DAQP (an exact dual
active-set method) so that INFEASIBLE means "no x satisfies the constraints", whichever backend
was used, and FAILED means the backend gave up on a feasible problem.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import daqp
import numpy as np
import qpsolvers

__all__ = [
    "VIOLATION_TOL",
    "QpOutcome",
    "QpStatus",
    "constraint_violation",
    "empty_box_joints",
    "is_infeasible",
]

# Largest constraint violation accepted as SOLVED [rad/s for bounds, m/s for pair rows].
VIOLATION_TOL = 1e-6
_DAQP_INFEASIBLE = -1  # daqp exitflag (https://darnstrom.github.io/daqp/parameters)
_DAQP_INF = 1e30


class QpStatus(enum.Enum):
    """SOLVED: x satisfies every constraint to tolerance. INFEASIBLE: no x does (protective
    stop). FAILED: the solver gave no usable x for another reason (protective stop)."""

    SOLVED = "solved"
    INFEASIBLE = "infeasible"
    FAILED = "failed"


@dataclass(frozen=True)
class QpOutcome:
    """One solve: `status`; `x_radps` (7,) joint velocity, None unless SOLVED; `solve_time_s`
    [s] wall time of the whole call (conversion, backend, checks); `max_violation` of
    G x <= h [m/s] and lb <= x <= ub [rad/s] (inf without x); `solver` name; `message` why not
    SOLVED."""

    status: QpStatus
    x_radps: np.ndarray | None  # (7,)
    solve_time_s: float
    max_violation: float
    solver: str
    message: str = ""

    @property
    def solved(self) -> bool:
        return self.status is QpStatus.SOLVED


def constraint_violation(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    """max(0, max(G x - h), max(lb - x), max(x - ub), max|A x - b|) for x (n,); inf if x is not
    finite. Units are those of the rows: [rad/s] for the joint bounds, [m/s] for the pair rows."""
    if not np.all(np.isfinite(x)):
        return float("inf")
    worst = 0.0
    if problem.lb is not None:
        worst = max(worst, (problem.lb - x).max())
    if problem.ub is not None:
        worst = max(worst, (x - problem.ub).max())
    if problem.G is not None and problem.h is not None and problem.h.size:
        worst = max(worst, (problem.G @ x - problem.h).max())
    if problem.A is not None and problem.b is not None and problem.b.size:
        worst = max(worst, np.abs(problem.A @ x - problem.b).max())
    return float(worst)


def empty_box_joints(problem: qpsolvers.Problem) -> np.ndarray:
    """Indices of variables whose bounds are empty (lb > ub), e.g. a joint that cannot slow
    down enough to respect its position limit. (m,) int."""
    if problem.lb is None or problem.ub is None:
        return np.zeros(0, dtype=int)
    return np.flatnonzero(problem.lb > problem.ub)


def is_infeasible(problem: qpsolvers.Problem) -> bool:
    """Whether no x satisfies G x <= h, lb <= x <= ub (decided by DAQP on min 0.5||x||^2)."""
    if empty_box_joints(problem).size:
        return True
    n = problem.q.shape[0]
    lb = problem.lb if problem.lb is not None else np.full(n, -_DAQP_INF)
    ub = problem.ub if problem.ub is not None else np.full(n, _DAQP_INF)
    G = problem.G if problem.G is not None else np.zeros((0, n))
    h = problem.h if problem.h is not None else np.zeros(0)
    G = G.toarray() if hasattr(G, "toarray") else np.asarray(G, dtype=np.float64)
    upper = np.concatenate([np.minimum(ub, _DAQP_INF), np.minimum(h, _DAQP_INF)])
    lower = np.concatenate([np.maximum(lb, -_DAQP_INF), np.full(h.shape[0], -_DAQP_INF)])
    sense = np.zeros(upper.shape[0], dtype=np.int32)
    try:
        _, _, exitflag, _ = daqp.solve(np.eye(n), np.zeros(n), np.ascontiguousarray(G), upper, lower, sense)
    except Exception:  # noqa: BLE001 - a diagnosis must not raise; unknown means "not proven"
        return False
    return exitflag == _DAQP_INFEASIBLE
