"""Checks of the numbers the learning core's public functions accept (a clear error, never NaN).

The choice model is exact in log space for any finite input, but a delta near the float range
(~9e307) overflows 2 delta to inf and the information gain to NaN, and an "equal" answer at
delta = 0 has probability 0 (a posterior of no mass). These are refused at the API instead.
"""

from __future__ import annotations

import numpy as np

from easyq_tui.errors import EasyqError
from easyq_tui.options import DELTA_MAX

BETA_MAX = 1e6
"""Largest rationality accepted (beta x must stay far inside the float range)."""


def check_delta(delta: float | np.ndarray, name: str = "delta") -> None:
    """delta (scalar or per-sample) must be finite and in [0, DELTA_MAX].

    Raises:
        EasyqError: naming the range.
    """
    d = np.asarray(delta, dtype=float)
    if not np.all(np.isfinite(d)) or np.any(d < 0) or np.any(d > DELTA_MAX):
        with np.errstate(invalid="ignore"):
            bad = d[~(np.isfinite(d) & (d >= 0) & (d <= DELTA_MAX))].ravel()
        raise EasyqError(f"{name} must be a finite number in [0, {DELTA_MAX:g}], "
                         f"got {float(bad[0]):g}")


def check_beta(beta: float | np.ndarray) -> None:
    """beta (scalar or per-sample) must be finite and in (0, BETA_MAX]."""
    b = np.asarray(beta, dtype=float)
    if not np.all(np.isfinite(b)) or np.any(b <= 0) or np.any(b > BETA_MAX):
        raise EasyqError(f"beta must be a finite number in (0, {BETA_MAX:g}]")


def check_finite(array: np.ndarray, name: str) -> None:
    """Every entry of `array` must be a finite number."""
    if not np.all(np.isfinite(np.asarray(array, dtype=float))):
        raise EasyqError(f"{name} holds a NaN or an infinity")


def check_inputs(features: np.ndarray, samples: np.ndarray, delta: float | np.ndarray,
                 beta: float | np.ndarray = 1.0) -> None:
    """The guard of the acquisition functions: finite features, samples, delta and beta."""
    check_finite(features, "the pool features")
    check_finite(samples, "the posterior samples")
    check_delta(delta)
    check_beta(beta)
