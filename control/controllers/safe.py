"""The `safe` controller: prediction, FCL separation, the velocity QP with ISO/TS 15066 limits,
Ruckig smoothing and the protective stop (`control.loop`, command law "qp")."""

from __future__ import annotations

import numpy as np

from control.loop import LoopParams, SafetyLoop
from planner.task import PickAndPlaceTask

__all__ = ["SafeController"]


class SafeController(SafetyLoop):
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
            law="qp",
            name="safe",
            params=params,
        )
