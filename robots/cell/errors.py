"""Errors of the work-cell package: one root, each error carries the data that explains it."""

from __future__ import annotations

__all__ = ["CellError", "InvalidCellConfig"]


class CellError(Exception):
    """Root of every error raised by ``robots.cell``."""


class InvalidCellConfig(CellError, ValueError):
    """A configuration field (asset, camera, cell) has an invalid value.

    Attributes:
        field: dotted name of the offending field, e.g. ``"CameraSpec.fovy_deg"``.
        reason: why the value is rejected.
    """

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")
