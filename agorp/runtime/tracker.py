"""Detections to tracks: stable ``track_id``s for several people across frames.

Each frame, the person boxes are assigned to the live tracks by the Hungarian method
(``scipy.optimize.linear_sum_assignment``) on ``1 - IoU`` with each track's *predicted* box: its
last box moved by its box velocity (constant velocity, as SORT predicts; the velocity is the mean
of the newest measured displacement per frame and the previous velocity) over the frames since
it was matched, so a person walking across the image keeps their id through a few missed
detections. A pair with IoU under ``min_iou`` is not a match. An unmatched box starts a new
track (ids count up from 0 and are never reused); a track unmatched for more than
``max_misses`` consecutive frames ends. Boxes of a lower score (``continuation_boxes``, under the
detector's threshold) may then continue a track left unmatched by the confident ones, never
start one, and only where they overlap its predicted box by ``continuation_min_iou`` (ByteTrack's
second association, Zhang et al., 2022, with its 0.5): a person the detector is unsure of for a
few frames, walking in at the image border or partly hidden, keeps their track and its streak,
and an unsure box beside them (the arm, the person next to them) does not take it over. A track
is *confirmed* once matched in ``min_hits`` consecutive frames (``Track.confirmed``, SORT's hit
streak): its owner may hold back a tentative one, so that a false detection that flickers never
becomes a person that then goes stale. The prediction extrapolates at most
``MAX_EXTRAPOLATED_FRAMES`` frames (a lost track waits where it was last heading instead of
drifting off).
A track the detector missed in a frame may still be *followed*: its owner crops the frame at
``Track.expected_box()`` and, where the crop finds the person, calls ``Track.followed`` with the
box that pose puts them in (the top-down pose trackers' box propagation, as in Xiao et al.,
"Simple Baselines for Human Pose Estimation and Tracking", 2018). A followed frame counts as a
match for the track's age and prediction, never for its confirmation streak; ``Track.followed_frames``
counts the consecutive followed frames since the last detection, so the owner can bound them.
Deterministic: ties resolve in box order (boxes come best score first).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["MAX_EXTRAPOLATED_FRAMES", "BoxTracker", "Track", "boxes_iou"]

MAX_EXTRAPOLATED_FRAMES = 5  # frames a lost track's box is carried on at its velocity


def boxes_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 4) x (M, 4) boxes ``[x, y, w, h]`` -> (N, M) IoU (0 where both are empty)."""
    a, b = np.asarray(a, dtype=np.float64)[:, None], np.asarray(b, dtype=np.float64)[None]
    iw = np.clip(
        np.minimum(a[..., 0] + a[..., 2], b[..., 0] + b[..., 2]) - np.maximum(a[..., 0], b[..., 0]), 0, None
    )
    ih = np.clip(
        np.minimum(a[..., 1] + a[..., 3], b[..., 1] + b[..., 3]) - np.maximum(a[..., 1], b[..., 1]), 0, None
    )
    inter = iw * ih
    union = a[..., 2] * a[..., 3] + b[..., 2] * b[..., 3] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


@dataclass
class Track:
    """One tracked person: ``box`` (4,) [px] last matched, ``misses`` frames since, the box
    velocity ``velocity_px`` (4,) [px / frame] and the per-track state its owner keeps
    (``history``: anything, e.g. the OATT window)."""

    track_id: int
    box: np.ndarray
    misses: int = 0
    hits: int = 0
    history: dict = field(default_factory=dict)
    velocity_px: np.ndarray = field(default_factory=lambda: np.zeros(4))
    streak: int = 0  # consecutive matched frames up to the newest
    confirmed: bool = False
    followed_frames: int = 0  # consecutive frames carried by a crop's pose since the last detection

    def predicted_box(self) -> np.ndarray:
        """(4,) the box expected in the next frame [px] (constant velocity since the last match)."""
        return self.box + self.velocity_px * min(self.misses + 1, MAX_EXTRAPOLATED_FRAMES)

    def expected_box(self) -> np.ndarray:
        """(4,) the box expected in the frame just updated, for a track unmatched in it [px]."""
        return self.box + self.velocity_px * min(max(self.misses, 1), MAX_EXTRAPOLATED_FRAMES)

    def followed(self, box: np.ndarray) -> None:
        """Unmatched in the frame just updated, the person was found in a crop and stands in
        ``box`` (4,) [px]: the track moves there as if matched (its streak is left alone)."""
        box = np.asarray(box, dtype=np.float64)
        step = (box - self.box) / max(self.misses, 1)
        self.velocity_px = 0.5 * (self.velocity_px + step)
        self.box, self.misses = box.copy(), 0
        self.hits += 1
        self.followed_frames += 1

    def matched(self, box: np.ndarray) -> None:
        """Record this frame's box (before ``misses`` is reset for it)."""
        step = (box - self.box) / (self.misses + 1)  # [px / frame] since the last match
        self.velocity_px = step if self.hits == 1 else 0.5 * (self.velocity_px + step)


class BoxTracker:
    """IoU tracker (see the module docstring).

    Args:
        min_iou: smallest IoU of a match, in (0, 1).
        max_misses: frames a track survives without a match, >= 0 (45: 3 s at 15 Hz, so a person
            hidden for a moment keeps their id).
        min_hits: consecutive matched frames that confirm a track.
        continuation_min_iou: smallest IoU of a continuation box's match, in (0, 1).
    """

    def __init__(
        self,
        min_iou: float = 0.1,
        max_misses: int = 45,
        min_hits: int = 3,
        continuation_min_iou: float = 0.5,
    ) -> None:
        for name, value in (("min_iou", min_iou), ("continuation_min_iou", continuation_min_iou)):
            if not 0.0 < value < 1.0:
                raise ValueError(f"BoxTracker: {name} must be in (0, 1), got {value!r}")
        if isinstance(max_misses, bool) or not isinstance(max_misses, int) or max_misses < 0:
            raise ValueError(f"BoxTracker: max_misses must be a non-negative integer, got {max_misses!r}")
        self.min_iou = float(min_iou)
        self.max_misses = max_misses
        self.min_hits = int(min_hits)
        self.continuation_min_iou = float(continuation_min_iou)
        self.tracks: list[Track] = []
        self._next_id = 0

    def update(
        self,
        boxes: np.ndarray,
        continuation_boxes: np.ndarray | None = None,
        may_continue: Callable[[Track], bool] | None = None,
    ) -> list[tuple[Track, int]]:
        """Assign (M, 4) boxes, then (C, 4) ``continuation_boxes`` to the tracks still unmatched
        (those for which ``may_continue`` holds, default all); returns (track, index) for every
        box (its row) and for every continuation box that continued a track (M + its row), in
        that order: indices into the two stacked."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        confident = len(boxes)
        matched = self._match(self.tracks, boxes, self.min_iou)
        if continuation_boxes is not None and len(continuation_boxes):
            continuation_boxes = np.asarray(continuation_boxes, dtype=np.float64).reshape(-1, 4)
            taken = {id(t) for t in matched.values()}
            left = [
                t for t in self.tracks if id(t) not in taken and (may_continue is None or may_continue(t))
            ]
            continued = self._match(left, continuation_boxes, self.continuation_min_iou)
            matched.update({len(boxes) + c: track for c, track in continued.items()})
            boxes = np.concatenate([boxes, continuation_boxes])
        result = []
        for i, box in enumerate(boxes):
            track = matched.get(i)
            if track is None and i >= confident:
                continue  # a continuation box that continued no track: dropped
            if track is None:
                track = Track(self._next_id, box.copy())
                self._next_id += 1
                self.tracks.append(track)
            else:
                track.matched(box)
            track.followed_frames = 0
            track.streak = track.streak + 1 if track.misses == 0 else 1
            track.box, track.misses = box.copy(), -1  # counted up to 0 below
            track.hits += 1
            track.confirmed = track.confirmed or track.streak >= self.min_hits
            result.append((track, i))
        for track in self.tracks:
            track.misses += 1
        self.tracks = [t for t in self.tracks if t.misses <= self.max_misses]
        return result

    @staticmethod
    def _match(tracks: list[Track], boxes: np.ndarray, min_iou: float) -> dict[int, Track]:
        """Hungarian assignment of ``boxes`` to ``tracks`` on 1 - IoU with the predicted boxes:
        box index -> track, pairs under ``min_iou`` left out."""
        matched: dict[int, Track] = {}
        if tracks and len(boxes):
            iou = boxes_iou(np.stack([t.predicted_box() for t in tracks]), boxes)
            rows, cols = linear_sum_assignment(1.0 - iou)
            for r, c in zip(rows, cols, strict=True):
                if iou[r, c] >= min_iou:
                    matched[int(c)] = tracks[int(r)]
        return matched
