"""Perception subcommands of the `agorp` CLI (datagen, train, eval, export, budget).

Each module in this package defines `register(subparsers)`, which adds its subparser and sets
`func` to a callable taking the parsed `argparse.Namespace` and returning an exit code. The CLI
discovers the modules here, so adding a command never edits `control/cli.py`. Modules whose
name starts with an underscore are shared helpers, not commands.
"""

from __future__ import annotations

import importlib
import pkgutil

__all__ = ["register_all"]


def register_all(subparsers) -> None:
    """Add every perception subcommand to `subparsers` (an `argparse` subparsers action)."""
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(subparsers)
