"""A scripted human motion: steps composed into one continuous, timed keypoint trajectory."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from robots.human.anthropometry import BodyDimensions
from robots.human.errors import HumanParameterError
from robots.human.floor import FLOOR_Z_M
from robots.human.motion import controls as c
from robots.human.motion.composer import Composer
from robots.human.motion.intentions import Intention
from robots.human.motion.skeleton import palm_points, skeleton_keypoints
from robots.human.motion.step import HumanStart, MotionStep
from robots.human.motion.timeline import evaluate_timeline

__all__ = ["MotionSequence", "StepSpan"]

MAX_RATE_HZ = 10_000.0


class StepSpan(NamedTuple):
    """Time span of one step in a sequence."""

    t_start_s: float
    t_end_s: float
    intention: Intention


class MotionSequence:
    """A person of dimensions ``dims`` starting at ``start`` and performing ``steps`` in order.

    Each step starts exactly where the previous one ended (controls are continuous); after the
    last step the person holds still, labelled ``Intention.IDLE``. The whole sequence is built
    once at construction; evaluating it is vectorised numpy.

    Args:
        dims: body dimensions.
        start: initial ground position and heading (world frame).
        steps: the motion steps.
        seed: seed or generator for the random details (postural sway phases and amplitudes).
        floor_z_m: world z of the floor [m] (default ``FLOOR_Z_M`` = -0.80).
    """

    def __init__(
        self,
        dims: BodyDimensions,
        start: HumanStart,
        steps: Sequence[MotionStep],
        seed: int | np.random.Generator | None = 0,
        floor_z_m: float = FLOOR_Z_M,
    ) -> None:
        if not isinstance(dims, BodyDimensions):
            raise HumanParameterError("dims", f"must be a BodyDimensions, got {type(dims).__name__}")
        if not isinstance(start, HumanStart):
            raise HumanParameterError("start", f"must be a HumanStart, got {type(start).__name__}")
        for i, s in enumerate(steps):
            if not isinstance(s, MotionStep):
                raise HumanParameterError(f"steps[{i}]", f"must be a MotionStep, got {type(s).__name__}")
        self.dims = dims
        self.start = start
        self.steps: tuple[MotionStep, ...] = tuple(steps)
        self.floor_z_m = float(floor_z_m)
        row = np.zeros(c.NUM_CHANNELS)
        row[c.X], row[c.Y] = start.xy_m
        row[c.HEADING] = start.heading_rad
        row[c.STRIDE] = 1.0
        composer = Composer(dims, self.floor_z_m, row, np.random.default_rng(seed))
        spans = []
        for step in self.steps:
            t0 = composer.t_s
            composer.add(step)
            spans.append(StepSpan(t0, composer.t_s, step.intention))
        self.spans: tuple[StepSpan, ...] = tuple(spans)
        self._segments = tuple(composer.segments)
        self._final_row = composer.row.copy()
        self._segment_labels = np.array(
            [s.intention for s in self._segments] + [Intention.IDLE], dtype=np.int64
        )

    @property
    def duration_s(self) -> float:
        """Time [s] at which the last step ends (the person holds still afterwards)."""
        return self._segments[-1].t1_s if self._segments else 0.0

    def controls(self, t_s: np.ndarray) -> np.ndarray:
        """Control rows ``(N, NUM_CHANNELS)`` at times ``t_s (N,)`` [s] (see ``controls``)."""
        rows, _ = evaluate_timeline(self._segments, self._final_row, t_s)
        return rows

    def keypoints(self, t_s: np.ndarray) -> np.ndarray:
        """COCO keypoints ``(N, 17, 3)`` [m, world frame] at times ``t_s (N,)`` [s]."""
        return skeleton_keypoints(self.controls(t_s), self.dims, self.floor_z_m)

    def palm_positions(self, t_s: np.ndarray) -> np.ndarray:
        """Palm centres ``(N, 2, 3)`` [m, world] (left, right): the points hand targets refer to."""
        return palm_points(self.keypoints(t_s), self.dims)

    def intention(self, t_s: np.ndarray) -> np.ndarray:
        """Per-frame intention label ``(N,)`` int64 (``Intention`` values); IDLE after the end."""
        t = np.asarray(t_s, dtype=float).reshape(-1)
        if not self._segments:
            return np.full(t.shape[0], int(Intention.IDLE), dtype=np.int64)
        starts = np.array([s.t0_s for s in self._segments])
        seg = np.maximum(np.searchsorted(starts, t, side="right") - 1, 0)
        seg[t >= self.duration_s] = -1
        return self._segment_labels[seg]

    def sample(
        self, rate_hz: float, t_end_s: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Uniform samples ``(t (N,), keypoints (N, 17, 3), labels (N,))`` from 0 to ``t_end_s``.

        ``t_end_s`` defaults to ``duration_s``; samples are ``k / rate_hz`` for ``k = 0..``.
        """
        if not np.isscalar(rate_hz) or not 0.0 < float(rate_hz) <= MAX_RATE_HZ:
            raise HumanParameterError("rate_hz", f"must be in (0, {MAX_RATE_HZ}] Hz, got {rate_hz!r}")
        t_end = self.duration_s if t_end_s is None else float(t_end_s)
        if not np.isfinite(t_end) or t_end < 0.0:
            raise HumanParameterError("t_end_s", f"must be finite and >= 0, got {t_end_s!r}")
        t = np.arange(int(np.floor(t_end * rate_hz + 1e-9)) + 1) / float(rate_hz)
        return t, self.keypoints(t), self.intention(t)
