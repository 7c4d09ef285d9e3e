"""One body seen twice: a second detection of a person already perceived in the same frame.

The person detector sometimes puts a second, larger box around a person it has already boxed
(box NMS at IoU 0.5 keeps both when the larger box is twice the area). The crop in that box
finds the same body, so its track would become a second "person" that flickers with the second
detection and, each time it lapses, goes stale in the loop. Pose NMS by OKS (the top-down
pipelines' answer) does not catch it: the pose in the oversized crop is too far off.

The depth camera does: (at least ``DUPLICATE_FRACTION`` of) the joints the second crop
*measured* (their depth is the sensor's own, ``WindowResult.measured``) lie inside the first
person's box and at the first person's depth, so the second crop has no body of its own. A
person standing behind or in front of another is at another depth (a torso is about 0.3 m
thick), and one standing beside them measures joints outside their box; neither is taken for a
duplicate.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["BODY_DEPTH_TOLERANCE_M", "BOX_MARGIN", "DUPLICATE_FRACTION", "Body", "body_of", "is_same_body"]

# a measured joint is on the other person's body within this much of their depth [m] (half a
# 95th-percentile torso depth plus the sensor's noise at 3 m)
BODY_DEPTH_TOLERANCE_M = 0.3
# the other person's box is widened by this fraction of its size on each side
BOX_MARGIN = 0.1
# this fraction of the measured joints on the other person's body makes a duplicate
DUPLICATE_FRACTION = 0.8


class Body(NamedTuple):
    """A person perceived in one frame: ``box_xywh`` (4,) [frame px] and ``depth_m``, the median
    camera z of their measured joints [m]."""

    box_xywh: np.ndarray
    depth_m: float


def body_of(box_xywh: np.ndarray, depth_m: np.ndarray, measured: np.ndarray) -> Body | None:
    """The :class:`Body` of a crop in ``box_xywh`` (4,) [px] whose joints have camera z
    ``depth_m`` (17,) [m] and were ``measured`` (17,) bool by the sensor; None if none was."""
    measured = np.asarray(measured, dtype=bool)
    if not measured.any():
        return None
    return Body(np.asarray(box_xywh, dtype=float), float(np.median(np.asarray(depth_m)[measured])))


def is_same_body(uv_px: np.ndarray, depth_m: np.ndarray, measured: np.ndarray, body: Body) -> bool:
    """Whether a crop's measured joints (``uv_px`` (17, 2) [px], camera z ``depth_m`` (17,) [m],
    ``measured`` (17,) bool) lie on ``body``: at least ``DUPLICATE_FRACTION`` of them inside its
    widened box and within ``BODY_DEPTH_TOLERANCE_M`` of its depth. False without measured joints."""
    measured = np.asarray(measured, dtype=bool)
    if not measured.any():
        return False
    uv = np.asarray(uv_px, dtype=float)[measured]
    x, y, w, h = body.box_xywh
    inside = (
        (uv[:, 0] >= x - BOX_MARGIN * w)
        & (uv[:, 0] <= x + (1.0 + BOX_MARGIN) * w)
        & (uv[:, 1] >= y - BOX_MARGIN * h)
        & (uv[:, 1] <= y + (1.0 + BOX_MARGIN) * h)
    )
    at_depth = np.abs(np.asarray(depth_m, dtype=float)[measured] - body.depth_m) <= BODY_DEPTH_TOLERANCE_M
    return bool(np.mean(inside & at_depth) >= DUPLICATE_FRACTION)
