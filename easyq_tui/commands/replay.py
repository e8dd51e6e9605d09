"""`easyq replay`: step through an answered session read-only, with the viewer replaying it."""

from __future__ import annotations

import argparse

HELP = "step through an answered session (read-only) with the left and right arrows"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The session file and the viewer's address."""
    from easyq_tui.commands.run import add_viewer_arguments

    parser.add_argument("path", metavar="PATH", help="a session file written by easyq run")
    add_viewer_arguments(parser)


def main(args: argparse.Namespace) -> int:
    """Open the session read-only (allowed while another easyq writes it) and show its questions."""
    from easyq_tui.commands.run import PoolProgress, make_viewer
    from easyq_tui.engine import LoopSession
    from easyq_tui.tui.app import make_app

    progress = PoolProgress()
    try:
        session = LoopSession.open(args.path, progress=progress, read_only=True)
    finally:
        progress.close()
    viewer = make_viewer(args, session.scene)
    code = make_app(session, viewer=viewer, replay=True).run()
    return 1 if code is None else int(code)
