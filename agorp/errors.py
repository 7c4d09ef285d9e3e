"""Errors a user can fix (a bad dataset, config or checkpoint): the CLI prints them on one line."""

from __future__ import annotations

__all__ = ["AgorpInputError"]


class AgorpInputError(ValueError):
    """Bad user input for a perception command; the message names the file, the field and the reason."""
