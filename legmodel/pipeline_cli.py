"""Solve commands of the command line (filled by the co-design pipeline)."""

from __future__ import annotations

import argparse


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the solve commands."""
