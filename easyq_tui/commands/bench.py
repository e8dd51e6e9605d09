"""`easyq bench`: not built yet (see the issue that owns it)."""

from __future__ import annotations

import argparse

HELP = "(bench: not built yet)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No arguments yet."""


def main(args: argparse.Namespace) -> int:
    """Refuse clearly until the command exists."""
    from easyq_tui.errors import EasyqError

    raise EasyqError("'bench' is not built yet")
