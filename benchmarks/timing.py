"""The one timing helper of the benchmarks: medians, quartiles and ratios of wall times.

Every suite reports a timed quantity as `stats_ms(seconds)`, one shape for all of them, and a
comparison measured in the same run as `ratio(a, b)` of two medians. The machine is shared, so
suites interleave what they compare and record the load average (`load_average()`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def stats_ms(seconds: Sequence[float]) -> dict[str, float]:
    """Summary of some durations, in milliseconds.

    Args:
        seconds: (n,) durations in seconds, n >= 1.

    Returns:
        {"median_ms", "iqr_ms" (75th - 25th percentile), "p90_ms", "max_ms", "n"}.
    """
    ms = np.asarray(seconds, dtype=float) * 1e3
    if ms.size == 0:
        raise ValueError("no durations to summarise")
    q1, q3 = np.percentile(ms, [25, 75])
    return {
        "median_ms": round(float(np.median(ms)), 4),
        "iqr_ms": round(float(q3 - q1), 4),
        "p90_ms": round(float(np.percentile(ms, 90)), 4),
        "max_ms": round(float(ms.max()), 4),
        "n": int(ms.size),
    }


def ratio(numerator: dict[str, float], denominator: dict[str, float]) -> float:
    """The ratio of two `stats_ms` medians (a speed-up when the numerator is the baseline)."""
    return round(numerator["median_ms"] / max(denominator["median_ms"], 1e-9), 3)


def repeat(fn: Callable[[], Any], times: int) -> list[float]:
    """Wall seconds of `times` calls of fn, one after the other."""
    out = []
    for _ in range(times):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def median_ms(fn: Callable[[], Any], times: int) -> float:
    """The median wall time of `times` calls of fn, milliseconds."""
    return stats_ms(repeat(fn, times))["median_ms"]


def load_average() -> list[float]:
    """The 1, 5 and 15 minute load averages, to read the numbers with."""
    return [round(x, 2) for x in os.getloadavg()]
