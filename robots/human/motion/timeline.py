"""Piecewise control timeline: segments that interpolate control rows over time.

Each :class:`Segment` moves the control row from ``start`` to ``end`` over its duration with a
profile (minimum jerk, a smooth-start/stop walk, or a hold), optionally plus a zero-at-the-ends
oscillation (postural sway, waving). Consecutive segments share their boundary row, so controls
are continuous; because every profile has zero velocity at its ends (except a walk's gait
channels, which are zero-amplitude there), they are also continuous in velocity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from robots.human.motion import controls as c
from robots.human.motion.gait import WalkProfile
from robots.human.motion.intentions import Intention
from robots.human.motion.minimum_jerk import min_jerk

__all__ = ["Oscillation", "Segment", "evaluate_timeline"]


@dataclass(frozen=True, eq=False)
class Oscillation:
    """Additive sinusoids on some channels, faded in and out at the segment's ends.

    ``delta[:, channels[i]] += amplitudes[i] * sin(2 pi freqs_hz[i] tau + phases_rad[i]) * envelope(tau)``
    with ``envelope`` rising and falling by minimum jerk over ``ramp_s`` at each end.
    """

    channels: tuple[int, ...]
    amplitudes: np.ndarray  # (k,) in each channel's unit
    freqs_hz: np.ndarray  # (k,)
    phases_rad: np.ndarray  # (k,)
    ramp_s: float

    def evaluate(self, tau_s: np.ndarray, duration_s: float) -> np.ndarray:
        """``(n, k)`` additive values at segment-local times ``tau_s`` [s]."""
        ramp = max(min(self.ramp_s, 0.5 * duration_s), 1e-6)
        env = min_jerk(tau_s / ramp) * min_jerk((duration_s - tau_s) / ramp)
        arg = 2.0 * np.pi * tau_s[:, None] * self.freqs_hz[None, :] + self.phases_rad[None, :]
        return env[:, None] * self.amplitudes[None, :] * np.sin(arg)


@dataclass(frozen=True, eq=False)
class Segment:
    """Controls from ``start`` to ``end`` (both ``(NUM_CHANNELS,)``) over ``[t0_s, t0_s + duration_s]``."""

    t0_s: float
    duration_s: float
    start: np.ndarray
    end: np.ndarray
    intention: Intention
    profile: Literal["min_jerk", "walk", "hold"] = "min_jerk"
    walk: WalkProfile | None = None
    oscillation: Oscillation | None = None

    @property
    def t1_s(self) -> float:
        """End time [s]."""
        return self.t0_s + self.duration_s

    def evaluate(self, tau_s: np.ndarray) -> np.ndarray:
        """Control rows ``(n, NUM_CHANNELS)`` at local times ``tau_s`` [s] (clipped to the segment)."""
        tau = np.clip(tau_s, 0.0, self.duration_s)
        if self.profile == "hold":
            rows = np.broadcast_to(self.start, (tau.shape[0], c.NUM_CHANNELS)).copy()
        elif self.profile == "walk" and self.walk is not None:
            s, speed = self.walk.arc_length(tau)
            rows = self.start + (s / self.walk.distance_m)[:, None] * (self.end - self.start)
            rows[:, c.AMP] = speed / self.walk.cruise_speed_mps
        else:
            p = min_jerk(tau / max(self.duration_s, 1e-9))
            rows = self.start + p[:, None] * (self.end - self.start)
        if self.oscillation is not None:
            rows[:, list(self.oscillation.channels)] += self.oscillation.evaluate(tau, self.duration_s)
        return rows


def evaluate_timeline(
    segments: tuple[Segment, ...], final_row: np.ndarray, t_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Controls ``(N, NUM_CHANNELS)`` and segment index ``(N,)`` (-1 = after the end) at times ``t_s``.

    Times before 0 take the first segment's start; times after the last segment hold ``final_row``.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    rows = np.empty((t.shape[0], c.NUM_CHANNELS))
    if not segments:
        rows[:] = final_row
        return rows, np.full(t.shape[0], -1, dtype=np.int64)
    starts = np.array([s.t0_s for s in segments])
    idx = np.searchsorted(starts, t, side="right") - 1
    idx = np.maximum(idx, 0)
    idx[t >= segments[-1].t1_s] = -1
    order = np.argsort(idx, kind="stable")
    bounds = np.searchsorted(idx[order], np.arange(-1, len(segments) + 1))
    after = order[bounds[0] : bounds[1]]
    rows[after] = final_row
    for k, seg in enumerate(segments):
        sel = order[bounds[k + 1] : bounds[k + 2]]
        if sel.size:
            rows[sel] = seg.evaluate(t[sel] - seg.t0_s)
    return rows, idx
