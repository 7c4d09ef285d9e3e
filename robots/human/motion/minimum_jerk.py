"""Minimum-jerk point-to-point profile (Flash & Hogan 1985).

T. Flash and N. Hogan, "The coordination of arm movements: an experimentally confirmed
mathematical model", J. Neuroscience 5(7):1688-1703, 1985. A hand moving a distance D in time T
with minimum integrated squared jerk follows ``x(t) = x0 + D s(t/T)`` with

    s(u) = 10 u^3 - 15 u^4 + 6 u^5,   u in [0, 1],

whose velocity and acceleration vanish at both ends. Its peak speed, at u = 1/2, is
``s'(1/2) D / T = 1.875 D / T``.
"""

from __future__ import annotations

import numpy as np

from robots.human.errors import HumanParameterError

__all__ = [
    "MIN_JERK_PEAK_SPEED_FACTOR",
    "min_jerk",
    "min_jerk_derivatives",
    "min_jerk_duration",
]

MIN_JERK_PEAK_SPEED_FACTOR = 1.875  # peak speed = 1.875 D / T


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Normalised minimum-jerk position ``s(u)`` [0..1]; ``u`` is clipped to [0, 1]."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def min_jerk_derivatives(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(s, ds/du, d2s/du2, d3s/du3)`` at ``u`` (clipped to [0, 1]; derivatives are 0 outside).

    Multiply the k-th derivative by ``1 / T**k`` for time derivatives of a motion of duration T.
    """
    raw = np.asarray(u, dtype=float)
    inside = (raw >= 0.0) & (raw <= 1.0)
    u = np.clip(raw, 0.0, 1.0)
    s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    ds = 30.0 * u * u * (1.0 - u) ** 2
    dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    ddds = 60.0 * (1.0 - 6.0 * u + 6.0 * u * u)
    return s, ds * inside, dds * inside, ddds * inside


def min_jerk_duration(distance_m: float, peak_speed_mps: float, min_duration_s: float = 0.0) -> float:
    """Duration [s] of a minimum-jerk move of ``distance_m`` whose peak speed is ``peak_speed_mps``.

    ``T = 1.875 D / v_peak``, at least ``min_duration_s`` (then the peak speed is lower).
    """
    if not np.isfinite(distance_m) or distance_m < 0.0:
        raise HumanParameterError("distance_m", f"must be finite and >= 0, got {distance_m}")
    if not np.isfinite(peak_speed_mps) or peak_speed_mps <= 0.0:
        raise HumanParameterError("peak_speed_mps", f"must be finite and > 0, got {peak_speed_mps}")
    return max(MIN_JERK_PEAK_SPEED_FACTOR * float(distance_m) / float(peak_speed_mps), float(min_duration_s))
