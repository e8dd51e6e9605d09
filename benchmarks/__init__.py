"""Benchmarks behind `easyq bench`: one module per suite, each with `run(quick: bool) -> dict`.

Not part of the installed package: `easyq bench` imports them from the source checkout the
running `easyq_tui` comes from. `timing` is the one timing helper (medians, quartiles, ratios),
`wire` the one viser websocket client (shared with tests/viewer). Suites print JSON through
`easyq bench --json`. Timings live here, never in tests.
"""
