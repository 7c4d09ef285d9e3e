"""The `ssm-stop` baseline: classic reactive ISO/TS 15066 speed-and-separation monitoring.

Speed scaling of the whole task motion on the current skeleton as reported (no latency
compensation, no prediction, no QP), and a protective stop when the scale reaches 0
(`control.loop`, command law "scaling"), as in CNR-STIIMA-IRAS/ssm_safety.
"""

from __future__ import annotations

import numpy as np

from control.loop import LoopParams, SafetyLoop
from planner.task import PickAndPlaceTask

__all__ = ["SsmStopController"]


class SsmStopController(SafetyLoop):
    def __init__(
        self,
        task: PickAndPlaceTask,
        q_start_rad: np.ndarray,
        *,
        period_s: float,
        speed_scale: float,
        perception_latency_s: float,
        params: LoopParams | None = None,
    ) -> None:
        super().__init__(
            task,
            q_start_rad,
            period_s=period_s,
            speed_scale=speed_scale,
            perception_latency_s=perception_latency_s,
            law="scaling",
            name="ssm-stop",
            params=params,
        )
