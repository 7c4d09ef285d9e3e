"""Wall-time accounting per loop stage (a handful of `perf_counter` calls per tick)."""

from __future__ import annotations

import time
from collections import defaultdict

__all__ = ["StageClock"]


class StageClock:
    """Accumulates wall time [s] per named stage: call `lap(name)` at the end of each stage."""

    def __init__(self) -> None:
        self.totals_s: dict[str, float] = defaultdict(float)
        self._last = time.perf_counter()

    def restart(self) -> None:
        self._last = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.totals_s[stage] += now - self._last
        self._last = now

    def as_dict(self) -> dict[str, float]:
        return dict(self.totals_s)
