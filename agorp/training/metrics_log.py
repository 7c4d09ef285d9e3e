"""Training metrics log: one JSON object per line in ``RUNDIR/metrics.jsonl``.

Records (all floats are plain JSON numbers):

- ``{"kind": "train", "epoch", "step", "loss", "l_kp", "l_occ", "l_temp", "l_int", "lr", "wall_s"}``
  after every optimizer step: ``epoch`` is 1-based (the epoch being trained), ``step`` the number
  of optimizer steps taken, the losses are that batch's (``loss`` the weighted total, the others
  unweighted), ``lr`` the learning rate used, ``wall_s`` the training wall time so far [s]
  (accumulated across resumes).
- ``{"kind": "val", "epoch", "step", "loss", "l_kp", ..., "lr", "wall_s", "best"}`` after each epoch:
  the mean over the validation split (``best`` true when it is the lowest so far). Without a
  validation split the record is ``"kind": "train_epoch"`` with the epoch's mean training losses.

On resume the records written after the checkpoint (a crash between the last checkpoint and the
interruption) are dropped, so the log of a resumed run reads like one uninterrupted run.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["MetricsLog", "read_metrics"]


def read_metrics(path: Path | str) -> list[dict[str, Any]]:
    """All records of a metrics log, in order."""
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


class MetricsLog:
    """Append-only JSON-lines writer; ``truncate_after(epoch, step)`` before resuming."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)

    def truncate_after(self, epoch: int, step: int) -> None:
        """Keep only the records of completed epochs <= ``epoch`` and steps <= ``step``."""
        if not self.path.exists():
            return
        kept = [r for r in read_metrics(self.path) if r.get("epoch", 0) <= epoch and r.get("step", 0) <= step]
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", encoding="utf-8") as f:
            for record in kept:
                f.write(json.dumps(record) + "\n")
        tmp.replace(self.path)

    def clear(self) -> None:
        """Start an empty log (a fresh run)."""
        self.path.write_text("", encoding="utf-8")

    def write(self, record: dict[str, Any]) -> None:
        """Append one record."""
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(json.dumps(record) + "\n")
