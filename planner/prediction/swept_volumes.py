"""`SweptVolumes`: the worst-case human volumes the safety layer verifies against.

One capsule per body part and person, in the world frame: segment ``a``-``b`` plus radius. Each
capsule contains every point the part can occupy from the time the estimate was sensed
(``stamp_s``) up to ``now_s + horizon_s`` (see :mod:`planner.prediction.occupancy`). This type
is the *only* one :class:`planner.geometry.RobotHumanDistance` accepts: intention predictions
(:mod:`planner.prediction.intention`) have their own type and can never stand in for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.prediction.errors import InvalidEstimate

__all__ = ["SweptVolumes", "readonly"]


def readonly(array: np.ndarray) -> np.ndarray:
    """``array`` itself, made read-only (for the arrays handed to :class:`SweptVolumes`)."""
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class SweptVolumes:
    """Reachable-occupancy capsules of V body parts (of one or several people).

    Built every control tick: construction stores the fields as given; :meth:`checked` checks
    the shapes of volumes from elsewhere and makes their arrays read-only.

    Attributes:
        a_world_m: (V, 3) first segment endpoint [m], world frame.
        b_world_m: (V, 3) second segment endpoint [m] (equal to ``a`` for a ball).
        radius_m: (V,) capsule radius [m] (thickness + uncertainty + reach).
        track_id: (V,) int, the person each capsule belongs to.
        part: (V,) body-part names (``robots.human.BODY_PART_NAMES`` vocabulary).
        velocity_world_mps: (V, 3) the part's estimated velocity [m/s] (mean of its endpoints),
            zeros where ``velocity_known`` is False.
        velocity_known: (V,) bool, True where the velocity is measured and trusted.
        stamp_s: the oldest sensing time [s] of the estimates these volumes come from.
        now_s: the time [s] the volumes were computed for.
        horizon_s: the volumes hold from ``stamp_s`` up to ``now_s + horizon_s`` [s].
    """

    a_world_m: np.ndarray  # (V, 3)
    b_world_m: np.ndarray  # (V, 3)
    radius_m: np.ndarray  # (V,)
    track_id: np.ndarray  # (V,) int
    part: tuple[str, ...]  # (V,)
    velocity_world_mps: np.ndarray  # (V, 3)
    velocity_known: np.ndarray  # (V,) bool
    stamp_s: float
    now_s: float
    horizon_s: float

    @classmethod
    def checked(
        cls,
        a_world_m: np.ndarray,
        b_world_m: np.ndarray,
        radius_m: np.ndarray,
        track_id: np.ndarray,
        part: Sequence[str],
        velocity_world_mps: np.ndarray,
        velocity_known: np.ndarray,
        stamp_s: float,
        now_s: float,
        horizon_s: float,
    ) -> SweptVolumes:
        """Volumes from data this package did not compute: every array must have its documented
        shape (raises ``InvalidEstimate`` otherwise); the arrays are made read-only in place and
        ``part`` becomes a tuple. Construction checks nothing (the tick builds these every period
        from its own arrays; :meth:`empty`, :meth:`concat` and ``ReachableOccupancy`` hand over
        read-only ones)."""
        v = len(radius_m)
        for name, arr, shape in (
            ("a_world_m", a_world_m, (v, 3)),
            ("b_world_m", b_world_m, (v, 3)),
            ("radius_m", radius_m, (v,)),
            ("track_id", track_id, (v,)),
            ("velocity_world_mps", velocity_world_mps, (v, 3)),
            ("velocity_known", velocity_known, (v,)),
        ):
            if not isinstance(arr, np.ndarray) or arr.shape != shape:
                raise InvalidEstimate(-1, name, f"expected an array of shape {shape}, got {np.shape(arr)}")
            arr.setflags(write=False)
        if len(part) != v:
            raise InvalidEstimate(-1, "part", f"expected {v} names, got {len(part)}")
        return cls(
            a_world_m, b_world_m, radius_m, track_id, tuple(part), velocity_world_mps, velocity_known,
            stamp_s, now_s, horizon_s,
        )  # fmt: skip

    def __len__(self) -> int:
        return len(self.radius_m)

    @property
    def valid_until_s(self) -> float:
        """Latest time [s] the volumes are guaranteed for: ``now_s + horizon_s``."""
        return self.now_s + self.horizon_s

    @staticmethod
    def empty(now_s: float, horizon_s: float) -> SweptVolumes:
        """No people: zero volumes (``stamp_s = now_s``)."""
        return SweptVolumes(
            readonly(np.zeros((0, 3))),
            readonly(np.zeros((0, 3))),
            readonly(np.zeros(0)),
            readonly(np.zeros(0, dtype=np.int64)),
            (),
            readonly(np.zeros((0, 3))),
            readonly(np.zeros(0, dtype=bool)),
            float(now_s),
            float(now_s),
            float(horizon_s),
        )

    @staticmethod
    def concat(volumes: Sequence[SweptVolumes]) -> SweptVolumes:
        """All capsules of ``volumes`` (e.g. one entry per person) in one set.

        Every entry must share ``now_s`` and ``horizon_s``; the result's ``stamp_s`` is the oldest.
        Raises ``InvalidEstimate`` on an empty list (use :meth:`empty`) or mismatched times.
        """
        if len(volumes) == 0:
            raise InvalidEstimate(-1, "volumes", "concat needs at least one entry; use SweptVolumes.empty")
        now_s, horizon_s = volumes[0].now_s, volumes[0].horizon_s
        for v in volumes[1:]:
            if v.now_s != now_s or v.horizon_s != horizon_s:
                raise InvalidEstimate(
                    -1,
                    "now_s/horizon_s",
                    f"all volumes must share now_s and horizon_s, got ({v.now_s}, {v.horizon_s}) "
                    f"and ({now_s}, {horizon_s})",
                )
        return SweptVolumes(
            readonly(np.concatenate([v.a_world_m for v in volumes])),
            readonly(np.concatenate([v.b_world_m for v in volumes])),
            readonly(np.concatenate([v.radius_m for v in volumes])),
            readonly(np.concatenate([v.track_id for v in volumes])),
            tuple(p for v in volumes for p in v.part),
            readonly(np.concatenate([v.velocity_world_mps for v in volumes])),
            readonly(np.concatenate([v.velocity_known for v in volumes])),
            min(v.stamp_s for v in volumes),
            now_s,
            horizon_s,
        )
