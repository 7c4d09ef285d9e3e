"""Minimum-jerk profile (Flash & Hogan 1985) and the walking profile."""

import numpy as np
import pytest

from robots.human import HumanParameterError
from robots.human.motion import (
    MIN_JERK_PEAK_SPEED_FACTOR,
    WalkProfile,
    min_jerk,
    min_jerk_derivatives,
    min_jerk_duration,
)


def test_endpoints_and_zero_end_derivatives():
    s, ds, dds, _ = min_jerk_derivatives(np.array([0.0, 1.0]))
    np.testing.assert_allclose(s, [0.0, 1.0])
    np.testing.assert_allclose(ds, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(dds, [0.0, 0.0], atol=1e-12)


def test_derivatives_match_finite_differences():
    u = np.linspace(0.05, 0.95, 19)
    h = 1e-6
    s, ds, dds, ddds = min_jerk_derivatives(u)
    np.testing.assert_allclose(ds, (min_jerk(u + h) - min_jerk(u - h)) / (2 * h), atol=1e-6)
    d1 = lambda x: min_jerk_derivatives(x)[1]  # noqa: E731
    np.testing.assert_allclose(dds, (d1(u + h) - d1(u - h)) / (2 * h), atol=1e-5)


def test_peak_speed_formula():
    distance, speed = 0.6, 1.2
    duration = min_jerk_duration(distance, speed)
    t = np.linspace(0.0, duration, 20001)
    v = np.gradient(distance * min_jerk(t / duration), t)
    assert v.max() == pytest.approx(MIN_JERK_PEAK_SPEED_FACTOR * distance / duration, rel=1e-4)
    assert v.max() == pytest.approx(speed, rel=1e-4)
    with pytest.raises(HumanParameterError, match="peak_speed_mps"):
        min_jerk_duration(1.0, 0.0)


@pytest.mark.parametrize("distance", [0.2, 1.0, 4.0])
def test_walk_profile_reaches_goal_within_speed(distance):
    walk = WalkProfile(distance, 1.4)
    t = np.linspace(0.0, walk.duration_s, 4001)
    s, v = walk.arc_length(t)
    assert s[0] == 0.0 and s[-1] == pytest.approx(distance)
    assert v[0] == 0.0 and v[-1] == pytest.approx(0.0, abs=1e-12)
    assert v.max() <= 1.4 + 1e-9
    np.testing.assert_allclose(np.gradient(s, t), v, atol=2e-3)
