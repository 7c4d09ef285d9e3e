"""Errors of the QP velocity controller: one root, each error carrying the data that explains it.

These are raised only outside the real-time path (building a `QpInputs` from bad data, asking
for an unknown solver at configuration time). Solving never raises: see `control.qp.solve`.
"""

from __future__ import annotations

__all__ = ["InvalidQpInputs", "QpError", "UnknownSolver"]


class QpError(Exception):
    """Root of the QP controller's errors."""


class InvalidQpInputs(QpError, ValueError):
    """A field of `QpInputs` is malformed: wrong shape, not finite, or out of its range."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"QpInputs.{field}: {reason}")


class UnknownSolver(QpError, ValueError):
    """The named QP solver is not installed; `available` lists those that are."""

    def __init__(self, solver: str, available: tuple[str, ...]):
        self.solver = solver
        self.available = available
        super().__init__(f"QP solver {solver!r} is not available; available: {', '.join(available)}")
