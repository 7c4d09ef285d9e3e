"""The `ssm-stop` baseline: classic reactive ISO/TS 15066 speed-and-separation monitoring.

The safety loop (`control.loop`) composed with the `SpeedScaling` law: speed scaling of the
whole task motion on the current skeleton as reported (no latency compensation, no prediction,
no QP), and a protective stop when the scale reaches 0, as in CNR-STIIMA-IRAS/ssm_safety.
"""

from control.command_laws import SpeedScaling
from control.loop import SafetyLoop

__all__ = ["SsmStopController"]


class SsmStopController(SafetyLoop):
    name = "ssm-stop"
    command_law = SpeedScaling
