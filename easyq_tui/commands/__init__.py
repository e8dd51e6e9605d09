"""One module per `easyq` subcommand: `HELP`, `add_arguments(parser)`, `main(args) -> int`.

Command modules import only argparse at module level; heavy imports go inside `main`.
"""
