"""The `safe` controller: prediction, FCL separation, the velocity QP with ISO/TS 15066 limits,
Ruckig smoothing and the protective stop (`control.loop`, command law "qp")."""

from control.loop import SafetyLoop

__all__ = ["SafeController"]


class SafeController(SafetyLoop):
    name = "safe"
    law = "qp"
