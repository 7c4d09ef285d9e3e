"""The temporal half of AGORP (Sec. III-D, III-E): OATT recovery followed by the intention TCN.

It takes :class:`~agorp.model.oatt.JointObservations` for a window of frames, from the image model's
single-frame stage or from the emulated detector used to train this half alone (``agorp train
--stage temporal``). With ``no_oatt`` the recovered joints are the observations themselves
(coordinates = peaks, depth = the depth measured at the peak, 0 where invalid) and the TCN reads
them directly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import nn

from agorp.model.camera_window import CameraWindow, canonical_zoom
from agorp.model.config import AgorpConfig
from agorp.model.intention_tcn import IntentionTCN
from agorp.model.oatt import JointObservations, OcclusionAwareTemporalTransformer

__all__ = ["TemporalModel", "TemporalOutput"]


class TemporalOutput(NamedTuple):
    """Recovered joints and intentions for a (B, T) window.

    Attributes:
        uv_norm: (B, T, K, 2) recovered coordinates, normalised (``agorp.model.coordinates``).
        depth_m: (B, T, K) recovered camera z [m] (no_oatt: measured depth, 0 = unknown).
        keep: (B, T, K) 1 where the OATT kept the observation, 0 where it was masked (no_oatt: 1).
        intention_logits: (B, T, 12) per-frame logits (causal: frame t sees frames <= t).
        intention_probs: (B, T, 12) softmax of the logits.
    """

    uv_norm: torch.Tensor
    depth_m: torch.Tensor
    keep: torch.Tensor
    intention_logits: torch.Tensor
    intention_probs: torch.Tensor


class TemporalModel(nn.Module):
    """OATT (unless ``config.no_oatt``) and the intention TCN."""

    def __init__(self, config: AgorpConfig) -> None:
        super().__init__()
        self.config = config
        self.oatt = (
            None
            if config.no_oatt
            else OcclusionAwareTemporalTransformer(
                config.oatt, config.sequence_length, zero_mask=config.zero_mask, use_depth=not config.rgb_only
            )
        )
        self.tcn = IntentionTCN(config.intention, depth_scale_m=config.oatt.depth_scale_m)

    @property
    def predicts_depth(self) -> bool:
        """Whether the depth output is a learned estimate (False with no_oatt: it is the measurement)."""
        return self.oatt is not None

    @property
    def needs_camera(self) -> bool:
        """Whether :meth:`forward` needs the window's calibration (a robot-base-frame TCN, or the
        canonical-camera zoom: ``OattConfig.canonical_focal``)."""
        return self.tcn.frame != "camera" or self.config.oatt.canonical_focal is not None

    @property
    def reads_fused_depth(self) -> bool:
        """Whether the TCN is meant to read the depth-fused joints (``IntentionConfig.depth``)."""
        return self.config.intention.depth == "fused"

    def intention_probs(
        self, uv_norm: torch.Tensor, depth_m: torch.Tensor, camera: CameraWindow | None
    ) -> torch.Tensor:
        """(B, T, K, 2) normalised coordinates and (B, T, K) depths [m] (the fused ones, for a TCN
        that :attr:`reads_fused_depth`) -> (B, T, 12) the TCN's per-frame probabilities."""
        if self.tcn.frame == "camera":
            return torch.softmax(self.tcn(uv_norm, depth_m), dim=-1)
        return torch.softmax(self.tcn(uv_norm, depth_m, camera), dim=-1)

    def delivered_intention_probs(
        self, output: TemporalOutput, fused_depth_m: np.ndarray | None, camera: CameraWindow | None
    ) -> torch.Tensor:
        """(1, T, 12) the intention to deliver for a window: ``output``'s own, or, for a TCN that
        :attr:`reads_fused_depth` given the window's fused depths (T, K) [m], the TCN run again on
        them (no grad). The one place the perceivers, ``recover_sequence`` and the budget decide it."""
        if fused_depth_m is None or not self.reads_fused_depth:
            return output.intention_probs
        with torch.no_grad():
            fused = torch.from_numpy(np.asarray(fused_depth_m)).float()[None].to(output.uv_norm.device)
            return self.intention_probs(output.uv_norm, fused, camera)

    def forward(self, obs: JointObservations, camera: CameraWindow | None = None) -> TemporalOutput:
        """(B, T, K) observations -> recovered joints and per-frame intention; ``camera``: the
        window's calibration (:func:`~agorp.model.camera_window.camera_window`), required when
        :attr:`needs_camera`."""
        if self.needs_camera and camera is None:
            raise ValueError("TemporalModel: this model needs the window's camera calibration")
        zoom = None
        if self.config.oatt.canonical_focal is not None:
            zoom = canonical_zoom(camera, self.config.oatt.canonical_focal)
            scale, centre = zoom
            obs = obs._replace(uv_norm=centre + (obs.uv_norm - centre) * scale)
        if self.oatt is not None:
            uv, depth, keep = self.oatt(obs)
        else:
            depth = obs.depth_m if not self.config.rgb_only else torch.zeros_like(obs.depth_m)
            uv, keep = obs.uv_norm, torch.ones_like(obs.confidence)
        uv_seen = uv  # in the coordinates the OATT saw (the canonical camera's when zoomed)
        if zoom is not None:
            uv = centre + (uv - centre) / scale  # back to the frame's own coordinates
        if self.tcn.frame == "camera":
            logits = self.tcn(uv_seen, depth)
        else:
            logits = self.tcn(uv, depth, camera)
        return TemporalOutput(uv, depth, keep, logits, torch.softmax(logits, dim=-1))
