"""The `safe` controller: the safety loop (`control.loop`) composed with the `VelocityQp` law:
the reachable occupancy, the velocity QP under the ISO/TS 15066 separation limits (SSM, or PFL
by the shield), verify-then-execute with FCL, Ruckig smoothing and the protective stop."""

from control.command_laws import VelocityQp
from control.loop import SafetyLoop

__all__ = ["SafeController"]


class SafeController(SafetyLoop):
    name = "safe"
    command_law = VelocityQp
