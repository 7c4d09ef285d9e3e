"""A depth-sensor model for the rendered z-depth: an active-stereo camera like the RealSense D435.

``DepthSensorModel.apply(depth_m, fx_px, rng)`` turns the renderer's ideal z-depth [m] (0 where
glass is the first surface or nothing was hit) into what such a sensor returns, as 16-bit
millimetres with 0 = invalid:

1. **range**: no return closer than ``min_range_m`` or farther than ``max_range_m`` (checked on
   the true depth and again on the reported, noisy one);
2. **stereo shadow**: the right imager sits ``baseline_m`` to the right of the left (depth) imager,
   so background just left of a foreground edge is seen by one imager only and gets no depth.
   In the rendered image a pixel at column u with disparity ``d = fx b / z`` is shadowed when a
   pixel to its right maps at or left of it in the right image: ``u' - d(u') <= u - d(u)`` for
   some ``u' > u``; the shadow of an edge from depth z_f to z_b is ``fx b (1/z_f - 1/z_b)`` px wide;
3. **edge dropouts**: pixels at a depth discontinuity (a 4-neighbour differs by more than
   ``edge_jump_fraction`` of the depth) are dropped with probability ``edge_dropout_prob``
   (mixed foreground/background matching windows fail there; sensors filter such flying pixels);
4. **noise**: Gaussian with ``sigma(z) = subpixel_rms * z^2 / (native_focal_px * baseline_m)``,
   Intel's stereo RMS-error formula (Grunnet-Jepsen et al., "Tuning depth cameras for best
   performance", Intel RealSense D400 whitepaper, 2019: RMS error = distance^2 x subpixel /
   (focal length [px] x baseline)). Defaults: D435 baseline 50 mm, subpixel RMS 0.08 (the
   whitepaper's typical value), focal length 447 px of the native 848 x 480 depth stream at 87 deg
   horizontal FoV (``424 / tan(43.5 deg)``), so sigma = 3.6 mm at 1 m, 14 mm at 2 m, 32 mm at
   3 m (within the datasheet's "< 2 % at 2 m"). The noise is a sensor property, stated for the
   native stream and independent of the rendered resolution; it is independent per pixel;
5. quantisation to whole millimetres; valid values are 1 .. 65535 mm.

Range defaults: ``min_range_m`` 0.28 m (D435 minimum depth at the native resolution, datasheet),
``max_range_m`` 6.0 m (beyond it the stereo error exceeds 13 cm, sigma = 3.6e-3 z^2, and the
datasheet's recommended range is 0.3-3 m: returns past 6 m are dropped as unreliable).
"""

from __future__ import annotations

import math
from typing import Annotated, Self

import numpy as np
from pydantic import Field, model_validator

from agorp.errors import invalid_input
from robots.config_model import FieldError, PositiveFloat, Probability, UnitInterval, config_model

__all__ = ["DepthSensorModel"]

MAX_DEPTH_MM = 65535


@config_model(invalid_input)
class DepthSensorModel:
    """Active-stereo depth sensor (see the module docstring for each effect and its source).

    Ranges, baseline, subpixel RMS and focal length are finite and > 0, ``min_range_m`` below
    ``max_range_m`` <= 65.535 m (16-bit millimetres), ``edge_jump_fraction`` in (0, 1) and
    ``edge_dropout_prob`` in [0, 1].
    """

    min_range_m: PositiveFloat = 0.28
    max_range_m: Annotated[float, Field(gt=0.0, le=MAX_DEPTH_MM / 1000.0, allow_inf_nan=False)] = 6.0
    baseline_m: PositiveFloat = 0.050
    subpixel_rms: PositiveFloat = 0.08
    native_focal_px: PositiveFloat = 424.0 / math.tan(math.radians(43.5))
    edge_jump_fraction: UnitInterval = 0.05
    edge_dropout_prob: Probability = 0.5

    @model_validator(mode="after")
    def _range_order(self) -> Self:
        if self.min_range_m >= self.max_range_m:
            raise FieldError(
                "min_range_m", f"must be below max_range_m {self.max_range_m}, got {self.min_range_m}"
            )
        return self

    def sigma_m(self, z_m: np.ndarray) -> np.ndarray:
        """Noise standard deviation [m] at depth ``z_m`` [m]."""
        z = np.asarray(z_m, dtype=float)
        return self.subpixel_rms * z * z / (self.native_focal_px * self.baseline_m)

    def stereo_shadow(self, depth_m: np.ndarray, fx_px: float) -> np.ndarray:
        """(H, W) bool: valid pixels the right imager cannot see (left of foreground edges)."""
        z = np.asarray(depth_m, dtype=np.float32)
        valid = z > 0.0
        disparity = np.zeros(z.shape, dtype=np.float32)
        np.divide(np.float32(fx_px * self.baseline_m), z, out=disparity, where=valid)
        x_right = np.arange(z.shape[1], dtype=np.float32)[None, :] - disparity  # (H, W)
        # min over u' > u of x_right(u'): reverse cumulative minimum, shifted by one column
        suffix_min = np.minimum.accumulate(x_right[:, ::-1], axis=1)[:, ::-1]
        later_min = np.empty_like(x_right)
        later_min[:, :-1] = suffix_min[:, 1:]
        later_min[:, -1] = np.inf
        return valid & (later_min <= x_right)

    def edge_pixels(self, depth_m: np.ndarray) -> np.ndarray:
        """(H, W) bool: valid pixels with a valid 4-neighbour more than ``edge_jump_fraction`` away."""
        z = np.asarray(depth_m, dtype=np.float32)
        edge = np.zeros(z.shape, dtype=bool)
        for a, b, ea, eb in (
            (z[:-1], z[1:], edge[:-1], edge[1:]),  # vertical neighbours
            (z[:, :-1], z[:, 1:], edge[:, :-1], edge[:, 1:]),  # horizontal neighbours
        ):
            jump = (a > 0.0) & (b > 0.0) & (np.abs(a - b) > self.edge_jump_fraction * np.minimum(a, b))
            ea |= jump
            eb |= jump
        return edge

    def apply(self, depth_m: np.ndarray, fx_px: float, rng: np.random.Generator) -> np.ndarray:
        """(H, W) uint16 depth [mm], 0 = invalid, from ideal z-depth (H, W) [m] (0 = no return).

        ``fx_px`` is the rendered image's focal length [px] (for the stereo shadow's width).
        """
        z = np.asarray(depth_m, dtype=np.float32)
        if z.ndim != 2:
            raise ValueError(f"depth_m must be (H, W), got shape {z.shape}")
        z = np.where((z >= self.min_range_m) & (z <= self.max_range_m), z, np.float32(0.0))
        invalid = self.stereo_shadow(z, fx_px)
        invalid |= self.edge_pixels(z) & (rng.random(z.shape, dtype=np.float32) < self.edge_dropout_prob)
        sigma = (self.subpixel_rms / (self.native_focal_px * self.baseline_m)) * z * z
        mm = np.rint((z + sigma * rng.standard_normal(z.shape, dtype=np.float32)) * np.float32(1000.0))
        in_range = (mm >= 1000.0 * self.min_range_m) & (mm <= 1000.0 * self.max_range_m)  # as reported
        valid = (z > 0.0) & ~invalid & in_range
        out = np.where(valid, np.clip(mm, 1.0, MAX_DEPTH_MM), 0.0)
        return out.astype(np.uint16)
