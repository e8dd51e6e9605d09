"""Benchmarks behind `easyq bench`: one module per suite, each with `run(quick: bool) -> dict`.

Suites print JSON through `easyq bench --json`. Timings live here, never in tests.
"""
