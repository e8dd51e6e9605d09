"""`easyq analyze`: the paper's user-study statistics and Fig. 6 charts from study sessions."""

from __future__ import annotations

import argparse

HELP = "analyse user-study sessions: t-tests per scene and Fig. 6 bar charts"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """`PATHS... [--out DIR]`."""
    parser.add_argument("paths", nargs="+", metavar="PATH",
                        help="study session files, or folders searched for *.json")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="where to write the PNG charts and study-results.csv "
                             "(default: study-analysis/ in the current folder)")


def main(args: argparse.Namespace) -> int:
    """Print the table, write the charts; no usable session is a one-line error (exit 2)."""
    import sys
    from pathlib import Path

    from easyq_tui import analyze

    participants, notes = analyze.collect(args.paths)
    for note in notes:
        sys.stderr.write(f"easyq analyze: {note}\n")
    results = analyze.analyse(participants)
    print(analyze.format_table(results))
    out = Path(args.out) if args.out else Path("study-analysis")
    try:
        written = analyze.write_charts(results, out)
        written.append(analyze.write_summary(results, out))
    except OSError as exc:
        from easyq_tui.errors import EasyqError

        raise EasyqError(f"cannot write to {out}: {exc.strerror or exc}") from None
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
