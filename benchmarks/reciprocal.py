"""Could the weak kernel's floor come down? A study, not a suite: `python -m benchmarks.reciprocal`.

Weak volume removal (`_kernels._weak_row` with volume=True) computes P_A = a / (a + D b) and
P_B = b / (b + D a) per (pair, sample) term: two reciprocals. One shared reciprocal,
1 / (S_A S_B) with S_A = a + D b and S_B = b + D a, gives both (P_A = a S_B / (S_A S_B), P_B
likewise). This times the two loops, in their plain form (no tiles, one thread), interleaved in
one process, and prints JSON: the medians and the ratio (benchmarks/README.md, "The kernel
against its floor").
"""

from __future__ import annotations

import json
import os
import time
from typing import Any

import numpy as np
from numba import njit

from easyq_tui._kernels import _prefer_512_bit_vectors


# Two copies that differ in the inner loop's body only, on purpose: one function branching on a
# flag would let LLVM unswitch (or not) the loop, and the A/B would time that instead.
@njit(fastmath=True)
def two_reciprocals(a_all: np.ndarray, dd_all: np.ndarray, out: np.ndarray) -> None:
    _prefer_512_bit_vectors()
    m, n = a_all.shape
    pa = np.zeros(n, np.float32)
    pb = np.zeros(n, np.float32)
    for i in range(n):
        pa[:] = 0
        pb[:] = 0
        for k in range(m):
            a = a_all[k, i]
            dd = dd_all[k]
            da = dd * a
            bk = a_all[k]
            for j in range(i + 1, n):
                b = bk[j]
                pa[j] += a / (a + dd * b)
                pb[j] += b / (b + da)
        s = np.float32(0)
        for j in range(i + 1, n):
            s += pa[j] - pb[j]
        out[i] = s


@njit(fastmath=True)
def one_reciprocal(a_all: np.ndarray, dd_all: np.ndarray, out: np.ndarray) -> None:
    _prefer_512_bit_vectors()
    m, n = a_all.shape
    pa = np.zeros(n, np.float32)
    pb = np.zeros(n, np.float32)
    for i in range(n):
        pa[:] = 0
        pb[:] = 0
        for k in range(m):
            a = a_all[k, i]
            dd = dd_all[k]
            da = dd * a
            bk = a_all[k]
            for j in range(i + 1, n):
                b = bk[j]
                s_a = a + dd * b
                s_b = b + da
                inv = np.float32(1) / (s_a * s_b)
                pa[j] += a * s_b * inv
                pb[j] += b * s_a * inv
        s = np.float32(0)
        for j in range(i + 1, n):
            s += pa[j] - pb[j]
        out[i] = s


def run(n: int = 2000, m: int = 100, rounds: int = 5) -> dict[str, Any]:
    rng = np.random.default_rng(0)
    a = np.exp(rng.normal(0, 2, (m, n))).astype(np.float32)
    dd = np.full(m, np.float32(np.e))  # delta = 1
    out = {"two": np.zeros(n, np.float32), "one": np.zeros(n, np.float32)}
    fns = {"two": two_reciprocals, "one": one_reciprocal}
    for key, fn in fns.items():
        fn(a, dd, out[key])  # compile
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for key, fn in fns.items():
            t = time.perf_counter()
            fn(a, dd, out[key])
            times[key].append(time.perf_counter() - t)
    med = {k: float(np.median(v)) * 1e3 for k, v in times.items()}
    rel = np.abs(out["one"] - out["two"]) / (np.abs(out["two"]) + 1)
    return {"n": n, "m": m, "rounds": rounds, "two_reciprocals_ms": round(med["two"], 1),
            "one_reciprocal_ms": round(med["one"], 1), "one_over_two": round(med["one"] / med["two"], 3),
            "max_relative_difference": float(rel.max()), "load_average": os.getloadavg()}


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
