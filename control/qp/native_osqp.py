"""OSQP driven directly (`osqp.OSQP`), with a fixed sparsity pattern so that it warm-starts.

qpsolvers builds a new OSQP workspace on every call. Here the workspace is set up once with
dense patterns: P as its full upper triangle (28 entries), and the constraint matrix as
`max_pairs` separation rows (inactive rows are zero with u = +inf) stacked on the 7x7 identity
of the joint bounds, every entry structurally present. Each tick then `update()`s the values,
and OSQP starts from the previous primal-dual solution.
"""

from __future__ import annotations

import time

import numpy as np
import osqp
import qpsolvers
import scipy.sparse as sp

from control.qp.outcome import (
    VIOLATION_TOL,
    QpOutcome,
    QpStatus,
    constraint_violation,
    empty_box_joints,
    is_infeasible,
)

__all__ = ["NATIVE_OSQP_SETTINGS", "NativeOsqpSolver"]

NATIVE_OSQP_SETTINGS: dict = {
    "verbose": False,
    "eps_abs": 1e-7,
    "eps_rel": 0.0,
    "polishing": False,
    "warm_starting": True,
    "max_iter": 4000,
}
_SOLVED = (osqp.SolverStatus.OSQP_SOLVED,)


def _dense_csc(n_rows: int, n_cols: int, upper_only: bool = False) -> sp.csc_matrix:
    """A CSC matrix of zeros with every (upper-triangular) entry stored explicitly."""
    indices, indptr = [], [0]
    for j in range(n_cols):
        rows = range(j + 1) if upper_only else range(n_rows)
        indices.extend(rows)
        indptr.append(len(indices))
    data = np.zeros(len(indices))
    return sp.csc_matrix((data, np.array(indices), np.array(indptr)), shape=(n_rows, n_cols))


class NativeOsqpSolver:
    """Warm-started OSQP on our QP's fixed shape: n variables, at most `max_pairs` G rows.

    `solve(problem)` takes the `qpsolvers.Problem` of `build_qp` and returns the same
    `QpOutcome` as `solve_qp`; it never raises. A problem with more rows than `max_pairs`, or of
    another size, is FAILED (no row is ever dropped).
    """

    name = "osqp-native"

    def __init__(
        self,
        max_pairs: int = 20,
        n_vars: int = 7,
        settings: dict | None = None,
        violation_tol: float = VIOLATION_TOL,
    ):
        if max_pairs < 0 or n_vars < 1:
            raise ValueError(f"NativeOsqpSolver: need max_pairs >= 0, n_vars >= 1; got {max_pairs}, {n_vars}")
        self.max_pairs = int(max_pairs)
        self.n_vars = int(n_vars)
        self.settings = {**NATIVE_OSQP_SETTINGS, **(settings or {})}
        self.violation_tol = float(violation_tol)
        n, m = self.n_vars, self.max_pairs + self.n_vars
        self._triu = np.triu_indices(n)
        # CSC order of the upper triangle: column by column, rows 0..j.
        cols = np.concatenate([np.full(j + 1, j) for j in range(n)])
        rows = np.concatenate([np.arange(j + 1) for j in range(n)])
        self._P_rows, self._P_cols = rows, cols
        self._A = np.zeros((m, n))  # (max_pairs + n, n)
        self._A[self.max_pairs :] = np.eye(n)
        self._l = np.full(m, -np.inf)
        self._u = np.full(m, np.inf)
        self._solver: osqp.OSQP | None = None

    def reset(self) -> None:
        """Forget the workspace and the warm start (the next solve sets up afresh)."""
        self._solver = None

    def _fill(self, problem: qpsolvers.Problem) -> str:
        n, k_max = self.n_vars, self.max_pairs
        if problem.P.shape != (n, n) or problem.q.shape != (n,):
            return f"problem has {problem.q.shape[0]} variables, solver was built for {n}"
        if problem.A is not None or problem.lb is None or problem.ub is None:
            return "expected bounds lb, ub and no equality constraints"
        k = 0 if problem.G is None else problem.G.shape[0]
        if k > k_max:
            return f"{k} pair rows exceed max_pairs={k_max}"
        self._A[:k_max] = 0.0
        self._u[:k_max] = np.inf
        if k:
            self._A[:k] = problem.G
            self._u[:k] = problem.h
        self._l[k_max:] = problem.lb
        self._u[k_max:] = problem.ub
        return ""

    def solve(self, problem: qpsolvers.Problem) -> QpOutcome:
        start = time.perf_counter()
        try:
            return self._solve(problem, start)
        except Exception as e:  # noqa: BLE001 - never raise in the real-time path
            self.reset()
            return self._outcome(QpStatus.FAILED, None, start, np.inf, f"{type(e).__name__}: {e}")

    def _solve(self, problem: qpsolvers.Problem, start: float) -> QpOutcome:
        error = self._fill(problem)
        if error:
            return self._outcome(QpStatus.FAILED, None, start, np.inf, error)
        empty = empty_box_joints(problem)
        if empty.size:
            return self._outcome(QpStatus.INFEASIBLE, None, start, np.inf, f"empty joint bounds at {empty}")
        P = np.asarray(problem.P, dtype=np.float64)
        Px = P[self._P_rows, self._P_cols]  # (28,) CSC order of triu(P)
        Ax = self._A.ravel(order="F")  # (m*n,) CSC order of the dense pattern
        if self._solver is None:
            P_csc = _dense_csc(self.n_vars, self.n_vars, upper_only=True)
            P_csc.data[:] = Px
            A_csc = _dense_csc(*self._A.shape)
            A_csc.data[:] = Ax
            self._solver = osqp.OSQP()
            self._solver.setup(P=P_csc, q=problem.q, A=A_csc, l=self._l, u=self._u, **self.settings)
        else:
            self._solver.update(q=problem.q, l=self._l, u=self._u, Px=Px, Ax=Ax)
        result = self._solver.solve(raise_error=False)
        status = result.info.status_val
        x = None if result.x is None else np.array(result.x, dtype=np.float64)
        if status in _SOLVED and x is not None and np.all(np.isfinite(x)):
            violation = constraint_violation(problem, x)
            if violation <= self.violation_tol:
                return self._outcome(QpStatus.SOLVED, x, start, violation)
            message = f"violates constraints by {violation:.3g}"
        else:
            violation, message = np.inf, f"OSQP status {result.info.status}"
        # Do not warm-start the next tick from a failed iterate.
        self._solver.warm_start(x=np.zeros(self.n_vars), y=np.zeros(self._A.shape[0]))
        # OSQP's own infeasibility verdicts include "inaccurate" ones on feasible problems:
        # INFEASIBLE is decided by the exact check, as for every other solver.
        kind = QpStatus.INFEASIBLE if is_infeasible(problem) else QpStatus.FAILED
        return self._outcome(kind, None, start, violation, message)

    def _outcome(
        self, status: QpStatus, x: np.ndarray | None, start: float, violation: float, message: str = ""
    ) -> QpOutcome:
        return QpOutcome(status, x, time.perf_counter() - start, float(violation), self.name, message)
