"""CLI subcommands for many runs: ``sweep``, ``critical``, ``reproduce`` (to be filled in)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's subcommands to the ``evolver-wrap`` parser."""
