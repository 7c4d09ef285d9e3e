"""Output files a reader never finds half-written: each is written under its name plus
``PARTIAL_SUFFIX`` and renamed over its name once complete and flushed to disk."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PARTIAL_SUFFIX", "write_text_atomically"]

PARTIAL_SUFFIX = ".partial"  # a file being written; renamed to its name once complete


def write_text_atomically(path: Path | str, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through ``path`` + ``PARTIAL_SUFFIX``, flushed to disk,
    then renamed over ``path``."""
    path = Path(path)
    partial = path.with_name(path.name + PARTIAL_SUFFIX)
    with open(partial, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(partial, path)
