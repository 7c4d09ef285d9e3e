"""Errors of the simulated human (``robots.human``).

Every invalid parameter raises :class:`HumanParameterError`, a ``ValueError`` that names the
offending field and says why, so that a scenario file points its author to the exact key.
"""

from __future__ import annotations

__all__ = ["HumanParameterError"]


class HumanParameterError(ValueError):
    """An invalid parameter of a human model, body dimension or motion step.

    Attributes:
        field: name of the offending field (as spelled in the dataclass / scenario file).
        reason: what is wrong with it, including the offending value and the valid range.
    """

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
