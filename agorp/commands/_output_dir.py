"""A command's ``--out`` folder, checked before anything is computed or written.

It must be a directory (or not exist yet). A folder that already holds files is refused unless
``--overwrite`` is given, and even then only when everything in it is a file this command writes,
so an earlier run is never left half-replaced and nobody else's files are overwritten. Files
are written under a temporary name and renamed when complete (``agorp.files``), so a reader
never finds half a file under the final name.
"""

from __future__ import annotations

import os
from pathlib import Path

from agorp.errors import AgorpInputError
from agorp.files import PARTIAL_SUFFIX

__all__ = ["check_output_dir"]


def check_output_dir(path: Path | str, *, writes: tuple[str, ...], overwrite: bool) -> Path:
    """``path`` as a Path, or ``AgorpInputError`` naming it: a file, a folder with files and no
    ``overwrite``, or (with ``overwrite``) a folder holding anything but the file names ``writes``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise AgorpInputError(f"{path}: --out must be a directory, this is a file")
    existing = next(p for p in (path, *path.parents) if p.exists())  # the folder, or where it goes
    if not os.access(existing, os.W_OK | os.X_OK):
        what = "is not writable" if existing == path else f"cannot be created: {existing} is not writable"
        raise AgorpInputError(f"{path}: --out {what}")
    present = sorted(p.name for p in path.iterdir()) if path.is_dir() else []
    if not present:
        return path
    listed = ", ".join(present[:4]) + (f" and {len(present) - 4} more" if len(present) > 4 else "")
    if not overwrite:
        raise AgorpInputError(
            f"{path}: --out already holds {listed}; pass --overwrite to replace an earlier output, "
            "or choose an empty folder"
        )
    own = set(writes) | {name + PARTIAL_SUFFIX for name in writes}  # and an interrupted write's
    foreign = [name for name in present if name not in own or not (path / name).is_file()]
    if foreign:
        raise AgorpInputError(
            f"{path}: --overwrite replaces only this command's own files ({', '.join(writes)}); "
            f"the folder also holds {', '.join(foreign[:4])}"
        )
    return path
