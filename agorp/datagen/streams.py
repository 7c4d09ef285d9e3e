"""Independent, reproducible random streams per sequence (``numpy.random.SeedSequence``).

Each sequence draws from its own streams, keyed by ``(seed, sequence_id, stream)``, so a sequence's
content does not depend on which worker made it, in which order, or on a resumed run; and the
geometry stream does not depend on the appearance or sensor-noise streams, so the keypoints-only
mode (which draws no appearance) produces the same scenes as the rendering mode.
"""

from __future__ import annotations

import numpy as np

__all__ = ["STREAMS", "stream_rng"]

STREAMS: dict[str, int] = {"geometry": 0, "appearance": 1, "sensor": 2, "splits": 3}


def stream_rng(seed: int, sequence_id: int, stream: str, *extra: int) -> np.random.Generator:
    """The generator of ``stream`` for ``sequence_id`` under the dataset ``seed`` (``extra`` keys a
    sub-stream, e.g. a frame index)."""
    return np.random.default_rng(
        np.random.SeedSequence([int(seed), int(sequence_id), STREAMS[stream], *extra])
    )
