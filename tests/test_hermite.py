"""The setpoint interpolation between control ticks matches both ends and is exact for cubics."""

import numpy as np

from robots.interface import JointSetpoint, hermite_interpolate


def test_hermite_matches_endpoints_and_cubic():
    rng = np.random.default_rng(3)
    c = rng.normal(size=(4, 7))  # q(t) = c0 + c1 t + c2 t^2 + c3 t^3 per joint

    def q(t):
        return c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3

    def qd(t):
        return c[1] + 2 * c[2] * t + 3 * c[3] * t**2

    t0, t1 = 0.2, 0.2 + 1 / 30
    a = JointSetpoint(t0, q(t0), qd(t0), np.zeros(7))
    b = JointSetpoint(t1, q(t1), qd(t1), np.zeros(7))
    times = np.linspace(t0, t1, 41)
    q_i, qd_i = hermite_interpolate(a, b, times)
    np.testing.assert_allclose(q_i, np.array([q(t) for t in times]), atol=1e-12)
    np.testing.assert_allclose(qd_i, np.array([qd(t) for t in times]), atol=1e-10)
