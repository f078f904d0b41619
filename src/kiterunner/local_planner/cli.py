"""Subcommands of `kiterunner` for this part (filled in by its issue)."""

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add this part's subcommands to the top-level parser."""
