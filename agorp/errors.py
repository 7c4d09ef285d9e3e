"""Errors a user can fix (a bad dataset, config or checkpoint): the CLI prints them on one line."""

from __future__ import annotations

__all__ = ["AgorpInputError", "invalid_input"]


class AgorpInputError(ValueError):
    """Bad user input for a perception command; the message names the file, the field and the reason."""


def invalid_input(field: str, reason: str) -> AgorpInputError:
    """The error of a configuration field (``robots.config_model``'s ``invalid``)."""
    return AgorpInputError(f"{field}: {reason}")
