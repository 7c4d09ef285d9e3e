"""A constant-velocity Kalman filter per joint, and the baseline filler built on it.

State per joint ``[u, v, du/dt, dv/dt]`` [px, px/s] (and ``[z, dz/dt]`` [m, m/s] with depth).
The model's matrices are block-diagonal over the axes, so each axis is filtered as an independent
2-state ``[p, p_dot]`` filter, which is exactly the 4- (6-) state filter. Per step of ``dt`` [s]:

- predict: ``F = [[1, dt], [0, 1]]``, process noise of a piecewise-constant white acceleration
  with standard deviation ``sigma_a`` (Bar-Shalom's DWNA model):
  ``Q = sigma_a^2 [[dt^4 / 4, dt^3 / 2], [dt^3 / 2, dt^2]]``;
- update, only for a confident detection (confidence ``c >= threshold``): position measurement
  ``H = [1, 0]`` with standard deviation ``sigma_z / c`` (the detector's confidence scales the
  measurement noise: a joint at c = 0.5 counts as twice as noisy as one at c = 1);
  low-confidence detections skip the update (predict only);
- initialisation at a joint's first confident detection: ``p = z``, ``p_dot = 0``,
  ``P = diag((sigma_z / c)^2, sigma_v0^2)``.

The filler outputs, for each unconfident joint of an initialised filter, the predicted position;
confident joints keep the detection. Defaults are a starting point; :mod:`agorp.evaluation.tuning`
picks ``threshold``, ``accel_std_px`` and ``meas_std_px`` on the validation split and the report
states the values used.

With ``accel_std = 0`` and a diffuse velocity prior the filter is the least-squares line fit of a
joint's confident detections, and its prediction across a gap is that line's extrapolation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agorp.errors import invalid_input
from agorp.evaluation.baselines import confident_masks
from agorp.evaluation.tracks import TrackDetections
from robots.config_model import NonNegativeFloat, PositiveFloat, PositiveFraction, config_model

__all__ = ["ConstantVelocityKalman", "KalmanConfig", "KalmanFiller"]


@config_model(invalid_input)
class KalmanConfig:
    """Kalman baseline parameters (the noise and prior figures finite; process noise >= 0, the others > 0).

    Attributes:
        threshold: detector confidence at or above which a joint updates the filter, in (0, 1].
        accel_std_px: process noise, white acceleration std [px/s^2]. Default 1000 px/s^2: a
            hand accelerating at 5 m/s^2 seen at 2.5 m with fx = 500 px.
        meas_std_px: measurement std at confidence 1 [px] (scaled by 1 / confidence).
        init_velocity_std_px: prior velocity std at initialisation [px/s] (a person walking at
            1.5 m/s at 2.5 m with fx = 500 px moves 300 px/s).
        accel_std_m, meas_std_m, init_velocity_std_m: the same for the depth channel [m/s^2, m, m/s].
    """

    threshold: PositiveFraction = 0.3
    accel_std_px: NonNegativeFloat = 1000.0
    meas_std_px: PositiveFloat = 2.0
    init_velocity_std_px: PositiveFloat = 300.0
    accel_std_m: NonNegativeFloat = 5.0
    meas_std_m: PositiveFloat = 0.03
    init_velocity_std_m: PositiveFloat = 1.5


class ConstantVelocityKalman:
    """Independent constant-velocity filters for C scalar channels (state ``[p, p_dot]`` each).

    Attributes:
        x: (C, 2) state estimates; P: (C, 2, 2) covariances; initialised: (C,) bool.
    """

    def __init__(self, num_channels: int, accel_std: float, init_velocity_std: float) -> None:
        self.accel_std = float(accel_std)
        self.init_velocity_std = float(init_velocity_std)
        self.x = np.zeros((num_channels, 2))
        self.P = np.zeros((num_channels, 2, 2))
        self.initialised = np.zeros(num_channels, dtype=bool)

    def predict(self, dt: float) -> None:
        """Advance every initialised channel by ``dt`` [s]."""
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Q = self.accel_std**2 * np.array([[dt**4 / 4.0, dt**3 / 2.0], [dt**3 / 2.0, dt**2]])
        on = self.initialised
        self.x[on] = self.x[on] @ F.T
        self.P[on] = F @ self.P[on] @ F.T + Q

    def update(self, z: np.ndarray, meas_std: np.ndarray, mask: np.ndarray) -> None:
        """Fuse position measurements ``z`` (C,) with std ``meas_std`` (C,) where ``mask`` (C,)."""
        r2 = np.asarray(meas_std, dtype=np.float64) ** 2
        new = mask & ~self.initialised
        self.x[new] = np.stack([z[new], np.zeros(int(new.sum()))], axis=1)
        self.P[new] = 0.0
        self.P[new, 0, 0] = r2[new]
        self.P[new, 1, 1] = self.init_velocity_std**2
        upd = mask & self.initialised
        if upd.any():
            P = self.P[upd]
            s = P[:, 0, 0] + r2[upd]
            gain = P[:, :, 0] / s[:, None]  # (n, 2)
            self.x[upd] += gain * (z[upd] - self.x[upd, 0])[:, None]
            self.P[upd] = P - gain[:, :, None] * P[:, None, 0, :]
        self.initialised |= new


def _filter_channels(
    values: np.ndarray,
    confident: np.ndarray,
    scores: np.ndarray,
    stamps_s: np.ndarray,
    threshold: float,
    accel_std: float,
    meas_std: float,
    init_velocity_std: float,
) -> np.ndarray:
    # values (T, 17, D), confident (T, 17), scores (T, 17) -> filled copy.
    t_len, joints, dims = values.shape
    kf = ConstantVelocityKalman(joints * dims, accel_std, init_velocity_std)
    out = values.copy()
    for t in range(t_len):
        if t > 0:
            kf.predict(float(stamps_s[t] - stamps_s[t - 1]))
        mask = np.repeat(confident[t], dims)
        std = meas_std / np.clip(np.repeat(scores[t], dims), threshold, 1.0)
        kf.update(values[t].reshape(-1), std, mask)
        fill = ~mask & kf.initialised
        flat = out[t].reshape(-1)
        flat[fill] = kf.x[fill, 0]
        out[t] = flat.reshape(joints, dims)
    return out


@dataclass(frozen=True)
class KalmanFiller:
    """Baseline filler: a constant-velocity Kalman filter per joint (module docstring)."""

    config: KalmanConfig = KalmanConfig()
    name: str = "kalman-cv"

    def fill(self, track: TrackDetections) -> TrackDetections:
        c = self.config
        conf_px, conf_depth = confident_masks(track, c.threshold)
        keypoints = _filter_channels(
            track.keypoints_2d,
            conf_px,
            track.keypoint_scores,
            track.stamps_s,
            c.threshold,
            c.accel_std_px,
            c.meas_std_px,
            c.init_velocity_std_px,
        )
        depth = None
        if track.depth_m is not None:
            depth = _filter_channels(
                track.depth_m[..., None],
                conf_depth,
                track.keypoint_scores,
                track.stamps_s,
                c.threshold,
                c.accel_std_m,
                c.meas_std_m,
                c.init_velocity_std_m,
            )[..., 0]
        return track.with_keypoints(keypoints, depth)
