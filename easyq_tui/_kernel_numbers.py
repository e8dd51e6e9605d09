"""The numbers of `_kernels` that their callers need without loading numba: the constants
the kernels take in their float type, and the bounds of their float32 errors (read with the
kernels they describe: `_kernels._strict_row`, `_weak_row`, `NEGLOG_FIT`).
"""

from __future__ import annotations

import math
from typing import Any

LN2 = math.log(2.0)
NEGLOG_MAX_ERROR = 1.6e-6
"""The max error (nats) of `_kernels.NEGLOG_FIT`, the weak kernel's -log polynomial on [1/2, 1]."""


def volume_p_error(m_padded: int) -> float:
    """A bound on |pbar - P̄|: the strict kernel's float32 mean probability against float64's.

    The kernel adds M' terms p = a / (a + b) (each off by a few units u = 2^-24 from the
    rounding of a, b and the division) four at a time into a running float32 sum, which errs by
    at most about (M' / 4 + 4) u relative to the sum (<= M'), i.e. (M' / 4 + 4) u in pbar;
    this doubles that and adds 24 u. For M' = 100: 4.9e-6 (measured on the tests' pools: 3.0e-7).
    """
    return (m_padded / 4 + 16) * 2.0**-23


def kernel_constants(dtype: type, m: int, pad: int = 0) -> tuple[Any, ...]:
    """(0, 1, 1/ln 2, 3/4, 1/M, pad/2, pad ln 2) in the kernel's float type, so float32 loops
    stay float32 (numba promotes float32 op int64 to float64); pad: neutral samples appended
    to the strict kernel's M (see `_strict_row`)."""
    return tuple(dtype(v) for v in (0.0, 1.0, 1.0 / LN2, 0.75, 1.0 / m, pad / 2, pad * LN2))
