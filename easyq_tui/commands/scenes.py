"""`easyq scenes`: the scenes easyq finds, and from where.

Lists the built-in scenes and the installed plug-ins (entry points of the group
`easyq.scenes`), plus any scene named on the command line (a file, `module:Class`), each with
its features and controls. Naming a scene checks it (it is imported and its MJCF compiled):
a broken one is one line and exit code 2.
"""

from __future__ import annotations

import argparse

HELP = "list the scenes easyq finds (built-in, installed plug-ins, files you name) and from where"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """[SCENE ...], --json."""
    parser.add_argument("scene", nargs="*", metavar="SCENE",
                        help="also check and list these (a file my_scene.py or package.module:Class)")
    parser.add_argument("--json", action="store_true", help="one JSON line per scene")


def main(args: argparse.Namespace) -> int:
    """Print one block per scene: name, where it comes from, d features, z controls."""
    import json
    import sys

    from easyq_tui import scenes
    from easyq_tui.scenes.base import describe

    rows = scenes.found()
    for text in args.scene:
        scene = scenes.load(text)  # SceneError: one line, exit 2
        if all(r["locator"] != scene.locator for r in rows):
            rows.append({**describe(scene), "ok": True})
    if args.json:
        for row in rows:
            sys.stdout.write(json.dumps(row) + "\n")
        return 0
    for row in rows:
        if not row["ok"]:
            sys.stdout.write(f"{row['name']}  ({row['origin']})  cannot be loaded: {row['error']}\n")
            continue
        where = row["origin"] if row["locator"] == row["name"] else f"{row['origin']}: {row['locator']}"
        sys.stdout.write(f"{row['name']}  ({where})  {row['d']} features, {row['z']} controls\n")
        for feature in row["features"]:
            sys.stdout.write(f"    {feature}\n")
    sys.stdout.write(f"use one with --scene NAME; a plug-in with --scene path/to/my_scene.py, "
                     f"--scene package.module:Class, or an entry point in the group "
                     f"{scenes.ENTRY_POINT_GROUP}\n")
    return 0
