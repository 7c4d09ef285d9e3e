"""Perception faults injected between a source and the loop: what a camera pipeline can do wrong.

`FaultySource` wraps any `PerceptionSource` and applies a scenario's faults (`PerceptionFault`)
over time windows of *sense* time ``[start_s, start_s + duration_s)``:

- ``dropout``: no frame sensed in the window arrives (a burst of lost frames; the loop sees the
  last delivered estimate grow old);
- ``latency``: frames sensed in the window arrive ``extra_latency_s`` later than the source's
  latency (a spike; their stamps stay true);
- ``noise``: frames sensed in the window get ``noise_m`` more error per axis on every joint;
- ``ghost``: a person who is not there, standing at ``xy_m``, reported with fresh frames (a false
  detection; its track id is ``GHOST_TRACK_ID`` + the fault's index);
- ``nonfinite``: frames sensed in the window carry NaN joints (a corrupt message);
- ``frozen``: frames sensed in the window repeat the last frame before it (its joints and its
  ``frame_index``) under new stamps (a stalled pipeline that keeps publishing).

Everything is a pure function of (seed, fault, track, frame index), so runs replay bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from agorp.estimate import NUM_INTENTIONS, HumanEstimate
from agorp.perception.source import PerceptionSource, SceneView

__all__ = ["FAULT_KINDS", "GHOST_TRACK_ID", "FaultySource", "PerceptionFault"]

FAULT_KINDS = ("dropout", "latency", "noise", "ghost", "nonfinite", "frozen")
GHOST_TRACK_ID = 900
_KEPT_FRAMES = 256  # per track: more than any latency spike can hold back at 120 Hz


@dataclass(frozen=True)
class PerceptionFault:
    """One fault (module docstring); times [s], distances [m]. `ghost` is the phantom's true motion
    (a `TrueHuman`: keypoints over time) for kind ``ghost``."""

    kind: str
    start_s: float
    duration_s: float
    extra_latency_s: float = 0.0
    noise_m: float = 0.0
    ghost: object | None = None

    def covers(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.start_s + self.duration_s


class FaultySource:
    """`inner` with `faults` applied (module docstring); the `PerceptionSource` protocol."""

    def __init__(self, inner: PerceptionSource, faults: tuple[PerceptionFault, ...], seed: int) -> None:
        unknown = [f.kind for f in faults if f.kind not in FAULT_KINDS]
        if unknown:
            raise ValueError(f"FaultySource: unknown fault kinds {unknown}; valid: {', '.join(FAULT_KINDS)}")
        self.inner, self.faults, self._seed = inner, tuple(faults), int(seed)
        self.name = inner.name
        self.rate_hz, self.latency_s = inner.rate_hz, inner.latency_s
        self.position_uncertainty_m = inner.position_uncertainty_m
        self.confirmation_frames = inner.confirmation_frames
        self._delivered: dict[int, list[HumanEstimate]] = {}  # per track, as the inner delivered them
        self._faulted: dict[tuple[int, float], HumanEstimate] = {}  # (track, stamp) -> what the loop gets
        self._before: dict[tuple[int, int], HumanEstimate | None] = {}  # (fault, track) -> frozen frame

    def _active(self, kind: str, t_s: float) -> list[tuple[int, PerceptionFault]]:
        return [(i, f) for i, f in enumerate(self.faults) if f.kind == kind and f.covers(t_s)]

    def is_frame_time(self, t_s: float) -> bool:
        return self.inner.is_frame_time(t_s)

    def sense(self, t_s: float, scene: SceneView) -> None:
        self.inner.sense(t_s, scene)

    def observe(self, now_s: float) -> tuple[HumanEstimate, ...]:
        for estimate in self.inner.observe(now_s):
            kept = self._delivered.setdefault(estimate.track_id, [])
            if not kept or estimate.stamp_s > kept[-1].stamp_s:
                kept.append(estimate)
                del kept[:-_KEPT_FRAMES]
        out = []
        for kept in self._delivered.values():
            newest = next((e for e in reversed(kept) if self._arrived(e.stamp_s, now_s)), None)
            if newest is not None:
                out.append(self._faulted_estimate(newest, kept))
        out.extend(self._ghosts(now_s))
        return tuple(out)

    # ---------------------------------------------------------------- the faults
    def _arrived(self, stamp_s: float, now_s: float) -> bool:
        if self._active("dropout", stamp_s):
            return False
        extra_s = max((f.extra_latency_s for _, f in self._active("latency", stamp_s)), default=0.0)
        return now_s >= stamp_s + self.latency_s + extra_s - 1e-9

    def _faulted_estimate(self, estimate: HumanEstimate, kept: list[HumanEstimate]) -> HumanEstimate:
        key = (estimate.track_id, estimate.stamp_s)
        if key not in self._faulted:
            self._faulted[key] = self._apply(estimate, kept)
        return self._faulted[key]

    def _apply(self, estimate: HumanEstimate, kept: list[HumanEstimate]) -> HumanEstimate:
        stamp, track = estimate.stamp_s, estimate.track_id
        frame = round(stamp * self.rate_hz)
        for i, fault in self._active("frozen", stamp):
            if (i, track) not in self._before:  # the last frame sensed before the stall
                older = [e for e in kept if e.stamp_s < fault.start_s]
                self._before[i, track] = older[-1] if older else None
            still = self._before[i, track]
            if still is not None:
                estimate = dataclasses.replace(still, stamp_s=stamp)
        for i, fault in self._active("noise", stamp):
            rng = np.random.default_rng([self._seed, i, track, frame])
            noisy = estimate.keypoints_world_m + rng.normal(0.0, fault.noise_m, (17, 3))
            estimate = dataclasses.replace(estimate, keypoints_world_m=noisy)
        if self._active("nonfinite", stamp):
            estimate = dataclasses.replace(estimate, keypoints_world_m=np.full((17, 3), np.nan))
        return estimate

    def _ghosts(self, now_s: float) -> list[HumanEstimate]:
        out = []
        frame_s = 1.0 / self.rate_hz
        newest = np.floor((now_s - self.latency_s) / frame_s + 1e-9) * frame_s  # newest sense time due
        for i, fault in enumerate(self.faults):
            if fault.kind != "ghost" or newest < fault.start_s:
                continue
            stamp = min(newest, fault.start_s + fault.duration_s - frame_s)  # its last frame, after it ends
            keypoints = fault.ghost.keypoints(np.array([stamp]))[0]
            probs = np.full(NUM_INTENTIONS, 1.0 / NUM_INTENTIONS)  # no idea what a phantom intends
            out.append(
                HumanEstimate.checked(
                    float(stamp),
                    keypoints,
                    np.full(17, 0.9),
                    np.zeros(17, dtype=bool),
                    np.full((17, 3), np.nan),
                    probs,
                    GHOST_TRACK_ID + i,
                    # its last frame may fall between two frame times: still a frame of its own
                    frame_index=math.ceil(stamp * self.rate_hz - 1e-6),
                )  # fmt: skip
            )
        return out
