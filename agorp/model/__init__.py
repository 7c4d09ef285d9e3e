"""The AGORP perception model: components, the composed model, configurations and losses.

One module per component: ``rgb_stream`` (MobileViT), ``depth_stream`` (depthwise-separable CNN),
``cmag`` (cross-modal attention gate), ``occlusion_head``, ``heatmap_head``, ``peaks`` (local
soft-argmax), ``oatt`` (occlusion-aware temporal transformer), ``intention_tcn``, then
``temporal_model`` (OATT + TCN), ``agorp_model`` (everything), ``config``, ``losses`` and
``coordinates`` (pixel / normalised conventions).
``checkpoint`` writes and loads checkpoint files (validated, hashed); ``agorp.model.inference``
loads a checkpoint and runs it on frames in original image pixels.
"""

import importlib

# name -> defining module; imported on first use so that `agorp.model.config` (torch-free) is
# cheap to import, e.g. for the CLI's argument choices
_EXPORTS = {
    "HEATMAP_STRIDE": "agorp_model",
    "AgorpModel": "agorp_model",
    "AgorpOutput": "agorp_model",
    "FrameOutput": "agorp_model",
    "ABLATIONS": "config",
    "CONFIGS": "config",
    "AgorpConfig": "config",
    "config_from_dict": "config",
    "get_config": "config",
    "with_ablations": "config",
    "LossTerms": "losses",
    "agorp_loss": "losses",
    "temporal_loss": "losses",
    "JointObservations": "oatt",
    "TemporalModel": "temporal_model",
    "TemporalOutput": "temporal_model",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"agorp.model.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'agorp.model' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
