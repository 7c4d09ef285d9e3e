"""Wall-clock latency of a callable on this machine: warm-up calls excluded, median and p90."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

__all__ = ["LatencyStats", "measure_latency"]


@dataclass(frozen=True)
class LatencyStats:
    """Latencies of ``repeats`` timed calls after ``warmup`` untimed ones [s].

    Attributes:
        median_s, p90_s, min_s, max_s: statistics of the timed calls [s] (p90: linear
            interpolation between order statistics, ``numpy.percentile``).
        repeats, warmup: timed and untimed calls.
        threads: ``torch.get_num_threads()`` during the measurement.
    """

    median_s: float
    p90_s: float
    min_s: float
    max_s: float
    repeats: int
    warmup: int
    threads: int

    def to_dict(self) -> dict:
        return {
            "median_s": self.median_s,
            "p90_s": self.p90_s,
            "min_s": self.min_s,
            "max_s": self.max_s,
            "repeats": self.repeats,
            "warmup": self.warmup,
            "threads": self.threads,
        }


def measure_latency(fn: Callable[[], Any], repeats: int, warmup: int) -> LatencyStats:
    """Call ``fn`` ``warmup`` times untimed, then ``repeats`` times timed (``time.perf_counter``),
    under ``torch.inference_mode``."""
    if repeats < 1 or warmup < 0:
        raise ValueError(f"measure_latency: need repeats >= 1 and warmup >= 0, got {repeats}, {warmup}")
    times = []
    with torch.inference_mode():
        for _ in range(warmup):
            fn()
        for _ in range(repeats):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
    t = np.asarray(times)
    return LatencyStats(
        median_s=float(np.median(t)),
        p90_s=float(np.percentile(t, 90)),
        min_s=float(t.min()),
        max_s=float(t.max()),
        repeats=int(repeats),
        warmup=int(warmup),
        threads=int(torch.get_num_threads()),
    )
