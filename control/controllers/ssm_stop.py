"""The `ssm-stop` baseline: classic reactive ISO/TS 15066 speed-and-separation monitoring.

Speed scaling of the whole task motion on the current skeleton as reported (no latency
compensation, no prediction, no QP), and a protective stop when the scale reaches 0
(`control.loop`, command law "scaling"), as in CNR-STIIMA-IRAS/ssm_safety.
"""

from control.loop import SafetyLoop

__all__ = ["SsmStopController"]


class SsmStopController(SafetyLoop):
    name = "ssm-stop"
    law = "scaling"
