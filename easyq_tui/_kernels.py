"""Compiled kernels (numba) behind the posterior sampler and `best_pair`.

Every kernel here has a plain numpy reference in the calling module, and tests check they agree
(tests/unit/test_best_pair.py, test_posterior.py). `cache=True` keeps the compiled code on disk,
so the compile cost (see `easyq bench --suite core`) is paid once per machine. Over 400 lines for
one reason: the sampler's and the pair search's kernels share the float32 helpers defined here
(bit intrinsics, the log and softplus fits), and their accuracy arguments are read together.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from llvmlite import ir
from numba import types

if TYPE_CHECKING:  # numba is untyped: decorated functions keep their own signatures
    _Fn = TypeVar("_Fn", bound=Callable[..., Any])

    def njit(*args: Any, **kwargs: Any) -> Callable[[_Fn], _Fn]: ...
    def overload(func: Callable[..., Any], **kwargs: Any) -> Callable[[_Fn], _Fn]: ...
    def intrinsic(func: Callable[..., Any]) -> Any: ...
else:
    from numba import njit
    from numba.extending import intrinsic, overload

Real = Any
"""A float32 or float64 scalar: each kernel compiles for the arrays' float type."""
Consts = tuple[Any, ...]
"""`_kernel_numbers.kernel_constants`: numbers in the kernel's float type."""

# ---- posterior ------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy", inline="always")
def _softplus(z: float) -> float:
    """log(1 + e^z) = max(z, 0) + log1p(t), t = e^-|z|; log1p(t) = 2 atanh(t / (2 + t)) from
    the same degree-7 fit as `best_pair` (error < 2e-13): one libm call (exp) instead of two."""
    t = math.exp(-abs(z))
    u = t / (2.0 + t)
    u2 = u * u
    acc = 0.10037314258755717
    acc = acc * u2 + 0.07030301828445268
    acc = acc * u2 + 0.09156484955622839
    acc = acc * u2 + 0.11107524529105464
    acc = acc * u2 + 0.14285822237441928
    acc = acc * u2 + 0.19999998345625736
    acc = acc * u2 + 0.3333333334393489
    acc = acc * u2 + 0.9999999999998355
    return max(z, 0.0) + 2.0 * u * acc


@njit(cache=True)
def _log_density(th: np.ndarray, psi: np.ndarray, answers: np.ndarray, weak: np.ndarray,
                 layout: np.ndarray, fixed: np.ndarray, bounds: np.ndarray, sets: np.ndarray,
                 set_sizes: np.ndarray) -> float:
    """Unnormalised log posterior of one theta = [w (d), delta?, log beta?].

    Pairwise answers come as (psi, answers, weak); answers to questions of K options (best of K,
    or one stage of a ranking: Plackett-Luce) as choice sets: sets[t, :set_sizes[t]] are the
    (k - 1, d) differences Phi(other) - Phi(chosen), whose term is -log(1 + sum_k e^{beta w.D_k}).
    """
    d = layout[0]
    r2 = 0.0
    for i in range(d):
        r2 += th[i] * th[i]
    if r2 > 1.0:
        return -np.inf
    col = d
    delta = fixed[0]
    beta = fixed[1]
    if layout[1]:
        delta = th[col]
        col += 1
        if delta < 0.0 or delta > bounds[0]:
            return -np.inf
    if layout[2]:
        lb = th[col]
        if lb < bounds[1] or lb > bounds[2]:
            return -np.inf
        beta = math.exp(lb)
    # log(e^{2 delta} - 1): the About-Equal factor of the weak model (Eq. 7).
    if delta <= 0.0:
        log_e = -np.inf
    elif delta > 15.0:
        log_e = 2.0 * delta + math.log1p(-math.exp(-2.0 * delta))
    else:
        log_e = math.log(math.expm1(2.0 * delta))
    total = 0.0
    for k in range(psi.shape[0]):
        x = 0.0
        for i in range(d):
            x += psi[k, i] * th[i]
        x *= beta
        dk = delta if weak[k] else 0.0
        a = answers[k]
        if a == 0:
            total -= _softplus(dk - x)
        elif a == 1:
            total -= _softplus(dk + x)
        else:
            total += log_e - _softplus(dk - x) - _softplus(dk + x)
    for t in range(set_sizes.shape[0]):
        # -log(1 + sum_k e^{x_k}) as a running logsumexp over {0, x_1, ...}: one pass
        top = 0.0
        acc = 1.0
        for k in range(set_sizes[t]):
            x = 0.0
            for i in range(d):
                x += sets[t, k, i] * th[i]
            x *= beta
            if x > top:
                acc = acc * math.exp(top - x) + 1.0
                top = x
            else:
                acc += math.exp(x - top)
        total -= top + math.log(acc)
    return total


@njit(cache=True)
def log_posterior(theta: np.ndarray, psi: np.ndarray, answers: np.ndarray, weak: np.ndarray,
                  layout: np.ndarray, fixed: np.ndarray, bounds: np.ndarray, sets: np.ndarray,
                  set_sizes: np.ndarray) -> np.ndarray:
    """(S,) unnormalised log posterior of each row of theta (S, p)."""
    out = np.empty(theta.shape[0])
    for s in range(theta.shape[0]):
        out[s] = _log_density(theta[s], psi, answers, weak, layout, fixed, bounds, sets,
                              set_sizes)
    return out


# Serial on purpose: an update is a few ms of work, and on a shared 2-core machine parallel
# threads that wait for each other were 5x slower than one thread (measured: 250 vs 47 ms).
@njit(cache=True)
def mh_chains(theta: np.ndarray, lp: np.ndarray, z: np.ndarray, log_u: np.ndarray,
              psi: np.ndarray, answers: np.ndarray, weak: np.ndarray, layout: np.ndarray,
              fixed: np.ndarray, bounds: np.ndarray, sets: np.ndarray,
              set_sizes: np.ndarray) -> Any:
    """Random-walk Metropolis on every chain (row of theta), in place.

    Args:
        theta: (C, p) current states, updated in place.
        lp: (C,) their log densities, updated in place.
        z: (S, C, p) proposal increments (already scaled).
        log_u: (S, C) log uniforms for the accept test.

    Returns:
        The number of accepted proposals.
    """
    c, p = theta.shape
    acc = np.zeros(c, dtype=np.int64)
    prop = np.empty(p)
    for ch in range(c):
        for s in range(z.shape[0]):
            for i in range(p):
                prop[i] = theta[ch, i] + z[s, ch, i]
            lq = _log_density(prop, psi, answers, weak, layout, fixed, bounds, sets, set_sizes)
            if log_u[s, ch] < lq - lp[ch]:
                for i in range(p):
                    theta[ch, i] = prop[i]
                lp[ch] = lq
                acc[ch] += 1
    return acc.sum()


# ---- best_pair ------------------------------------------------------------------------------
# Layout: `ar` is (2, M, N): ar[0] = a = exp(R - c), ar[1] = R - c, sample-major (row k holds
# sample k of every trajectory), with c each sample's mid-range. A row function takes one i and
# sweeps k in its outer loop and all j > i in its inner loop, so the inner loop is a contiguous
# SIMD sweep over pairs (lanes = pairs: no horizontal sums, and the per-pair logs vectorise too)
# keeping three running sums per pair in a small scratch array.
#
# The arrays are float32 on the common path (twice float64's SIMD lanes). float32 only ranks the
# pairs: every pair within a tolerance of the best float32 value is rescored in float64 by the
# caller (`acquisition.best_pair`), so the returned pair is the float64 best. The same functions
# compile for float64 (reward ranges float32 cannot carry); constants come in `c`, a tuple in
# the arrays' type, so float32 loops stay float32.

LN2 = math.log(2.0)
# The constants the kernels take (`c`: kernel_constants) and the bounds of their float32 errors
# (NEGLOG_MAX_ERROR of NEGLOG_FIT below, volume_p_error) are in `_kernel_numbers`, which its
# callers import without loading numba.
TILE = 1024  # pairs per inner sweep (3 running sums of 4 KB each)

# -log(m) for m in [1/2, 1] as a polynomial in t = m - 3/4: a degree-6 Chebyshev fit, max error
# 1.5e-6 (in float32 arithmetic, measured on 2e5 points). It gives log(1 + e^-|z|) = -log(sigma(|z|))
# of the weak kernel without a library call.
NEGLOG_FIT = (0.2876818890389594, -1.3333673452034966, 0.8889815896412577, -0.785852338077925,
              0.7828645547284028, -0.9743681452358093, 1.1145009615437207)
# log(x) = e ln 2 + log(m), m in [sqrt(1/2), sqrt(2)): the Cephes logf polynomial (1 ulp).
_LOGF = (7.0376836292e-2, -1.1514610310e-1, 1.1676998740e-1, -1.2420140846e-1, 1.4249322787e-1,
         -1.6668057665e-1, 2.0000714765e-1, -2.4999993993e-1, 3.3333331174e-1)
_F = tuple(np.float32(v) for v in NEGLOG_FIT)
_L = tuple(np.float32(v) for v in _LOGF)
_LOGF_C = (np.float32(0.70710678), np.float32(-2.12194440e-4), np.float32(0.5),
           np.float32(0.693359375), np.float32(1.0), np.float32(1e-30))
_I23, _I126, _IMANT, _IHALF = np.int32(23), np.int32(126), np.int32(0x007FFFFF), np.int32(0x3F000000)


@intrinsic
def _f32_bits(typingctx: Any, x: Any) -> tuple[Any, Callable[..., Any]]:
    """The int32 bit pattern of a float32 (inlined; vectorises)."""
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.IntType(32))
    return types.int32(types.float32), codegen


@intrinsic
def _bits_f32(typingctx: Any, i: Any) -> tuple[Any, Callable[..., Any]]:
    """The float32 of an int32 bit pattern."""
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.FloatType())
    return types.float32(types.int32), codegen


@intrinsic
def _prefer_512_bit_vectors(typingctx: Any) -> tuple[Any, Callable[..., Any]]:
    """Mark the calling function "prefer-vector-width"="512": LLVM's default for Skylake-AVX512
    is 256-bit vectors, and the weak loop ran 1.2-1.5x faster with 512 (measured, this machine).
    A no-op on CPUs without AVX-512, and skipped if llvmlite's attribute set changes."""
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        try:
            set.add(builder.function.attributes, '"prefer-vector-width"="512"')
        except (AttributeError, TypeError):
            pass
        return context.get_dummy_value()
    return types.none(), codegen


def _log(x: Real) -> Real:
    """log(x) for x > 0 (normal); compiled per float type by the overload below."""
    raise NotImplementedError("only callable from compiled code")


@overload(_log, fastmath=True)
def _log_impl(x: Real) -> Callable[[Real], Real]:  # annotated as log32: numba compares them
    if isinstance(x, types.Float) and x.bitwidth == 32:
        def log32(x: Real) -> Real:
            # No library call, so a loop of logs vectorises (pip's llvmlite has no SVML).
            bits = _f32_bits(x)
            e = np.float32((bits >> _I23) - _I126)
            m = _bits_f32((bits & _IMANT) | _IHALF)          # in [1/2, 1)
            # m < sqrt(1/2): use 2m, e - 1 (arithmetic, not a branch, so it vectorises).
            small = np.float32(m < _LOGF_C[0])
            t = m + m * small - _LOGF_C[4]
            ef = e - small
            z = t * t
            acc = _L[0]
            acc = acc * t + _L[1]
            acc = acc * t + _L[2]
            acc = acc * t + _L[3]
            acc = acc * t + _L[4]
            acc = acc * t + _L[5]
            acc = acc * t + _L[6]
            acc = acc * t + _L[7]
            acc = acc * t + _L[8]
            y = acc * t * z + _LOGF_C[1] * ef - _LOGF_C[2] * z
            return t + y + _LOGF_C[3] * ef
        return log32

    def log64(x: Real) -> Real:
        return math.log(x)
    return log64


def _neglog_half(m: Real, c: Consts) -> Real:
    """-log(m) for m in [1/2, 1]."""
    raise NotImplementedError("only callable from compiled code")


@overload(_neglog_half, fastmath=True)
def _neglog_half_impl(m: Real, c: Consts) -> Callable[[Real, Consts], Real]:  # (as neglog32)
    if isinstance(m, types.Float) and m.bitwidth == 32:
        def neglog32(m: Real, c: Consts) -> Real:
            t = m - c[3]
            acc = _F[6]
            acc = acc * t + _F[5]
            acc = acc * t + _F[4]
            acc = acc * t + _F[3]
            acc = acc * t + _F[2]
            acc = acc * t + _F[1]
            return acc * t + _F[0]
        return neglog32

    def neglog64(m: Real, c: Consts) -> Real:
        return -math.log(m)
    return neglog64


@njit(cache=True, fastmath=True, error_model="numpy")
def _xlogx(p: Real, c: Consts) -> Real:
    """p log p for p in [0, 1] (clamped), 0 at 0; no branches, so loops of it vectorise."""
    p = min(max(p, c[0]), c[1])
    return p * _log(max(p, c[1] * np.float32(1e-30)))


# Not inlined: a separate function keeps its own fastmath flags (the callers' comparisons with
# -inf must not be fast-math).
@njit(cache=True, fastmath=True, error_model="numpy")
def _strict_row(ar: np.ndarray, i: int, c: Consts, chunk: int, volume: bool, acc: np.ndarray,
                vals: np.ndarray) -> None:
    """Information gain (bits) or volume removal of the strict pairs (i, j), j > i, into vals.

    With s = a_i + a_j, p = a_i / s and q = max(a_i, a_j) / s = 1 / (1 + e^-|x|) (x = R_i - R_j),
    the human's entropy is H(p) = log(1 + e^-|x|) + (1 - q) |x| = -log q + (1 - q) |x|: both
    parts are bounded (no cancellation), and sum_w -log q is the log of a product (q >= 1/2,
    so a chunk of up to 120 factors stays in float32's range): per (pair, sample) one
    reciprocal and a few multiply-adds, per pair a log per chunk.

    The samples are swept four at a time, so M must be a multiple of 4: the caller pads with
    neutral samples (a = 1, R = 0 for every trajectory), each adding exactly 1/2 to sum p and
    log 2 to the entropy sum, which c[5] and c[6] take off again (one loop instead of a loop
    and its remainder: less code to compile).

    Args:
        ar: (2, M, N) a and R - c, sample-major.
        i: the row.
        c: kernel_constants of ar's type.
        chunk: samples per product, a multiple of 4.
        volume: volume removal instead of information gain.
        acc: (3, >= N - i - 1) scratch of ar's type.
        vals: (>= N - i - 1,) float64 out: vals[j - i - 1] for pair (i, j).
    """
    _prefer_512_bit_vectors()
    a_all = ar[0]
    r_all = ar[1]
    m, n = a_all.shape
    zero = c[0]
    one = c[1]
    # Tiles of TILE pairs: the three running sums stay in L1 and the tile's columns in L2.
    for j0 in range(i + 1, n, TILE):
        ln = min(TILE, n - j0)
        out = vals[j0 - i - 1:]
        ps = acc[0, :ln]
        hs = acc[1, :ln]
        pr = acc[2, :ln]
        for jj in range(ln):
            ps[jj] = zero
            hs[jj] = zero
        if volume:
            # Volume removal needs sum_w p only: no entropy, no products.
            for k in range(0, m, 4):
                a0 = a_all[k, i]
                a1 = a_all[k + 1, i]
                a2 = a_all[k + 2, i]
                a3 = a_all[k + 3, i]
                b0 = a_all[k, j0:]
                b1 = a_all[k + 1, j0:]
                b2 = a_all[k + 2, j0:]
                b3 = a_all[k + 3, j0:]
                for jj in range(ln):
                    ps[jj] += (a0 / (a0 + b0[jj]) + a1 / (a1 + b1[jj])
                               + (a2 / (a2 + b2[jj]) + a3 / (a3 + b3[jj])))
            inv_m = c[4]
            for jj in range(ln):
                # 2 pbar (1 - pbar) as 1/2 - 2 (pbar - 1/2)^2 in float64 from the float32 pbar:
                # near the best (pbar ~ 1/2) the value keeps |pbar - 1/2| to ~1e-9, which the
                # caller's tie threshold (`volume_p_error`) relies on.
                dev = np.float64((ps[jj] - c[5]) * inv_m) - 0.5
                out[jj] = 0.5 - 2.0 * dev * dev
            continue
        for k0 in range(0, m, chunk):
            k1 = min(k0 + chunk, m)
            for jj in range(ln):
                pr[jj] = one
            k = k0
            # Four samples per sweep: a quarter of the scratch loads and stores.
            while k < k1:
                a0 = a_all[k, i]
                r0 = r_all[k, i]
                a1 = a_all[k + 1, i]
                r1 = r_all[k + 1, i]
                a2 = a_all[k + 2, i]
                r2 = r_all[k + 2, i]
                a3 = a_all[k + 3, i]
                r3 = r_all[k + 3, i]
                b0 = a_all[k, j0:]
                s0 = r_all[k, j0:]
                b1 = a_all[k + 1, j0:]
                s1 = r_all[k + 1, j0:]
                b2 = a_all[k + 2, j0:]
                s2 = r_all[k + 2, j0:]
                b3 = a_all[k + 3, j0:]
                s3 = r_all[k + 3, j0:]
                for jj in range(ln):
                    b = b0[jj]
                    inv = one / (a0 + b)
                    q = max(a0, b) * inv
                    p = a0 * inv
                    h = (one - q) * abs(r0 - s0[jj])
                    pq = q
                    b = b1[jj]
                    inv = one / (a1 + b)
                    q = max(a1, b) * inv
                    p += a1 * inv
                    h += (one - q) * abs(r1 - s1[jj])
                    pq *= q
                    b = b2[jj]
                    inv = one / (a2 + b)
                    q = max(a2, b) * inv
                    p += a2 * inv
                    h += (one - q) * abs(r2 - s2[jj])
                    pq *= q
                    b = b3[jj]
                    inv = one / (a3 + b)
                    q = max(a3, b) * inv
                    p += a3 * inv
                    h += (one - q) * abs(r3 - s3[jj])
                    pq *= q
                    ps[jj] += p
                    hs[jj] += h
                    pr[jj] *= pq
                k += 4
            for jj in range(ln):
                hs[jj] -= _log(pr[jj])
        inv_m = c[4]
        for jj in range(ln):
            pbar = (ps[jj] - c[5]) * inv_m
            robot = -(_xlogx(pbar, c) + _xlogx(one - pbar, c))
            out[jj] = max((robot - (hs[jj] - c[6]) * inv_m) * c[2], zero)


# Not inlined: a separate function keeps its own fastmath flags (the callers' comparisons with
# -inf must not be fast-math).
@njit(cache=True, fastmath=True, error_model="numpy")
def _weak_row(ar: np.ndarray, cst: np.ndarray, i: int, c: Consts, volume: bool, acc: np.ndarray,
              vals: np.ndarray) -> None:
    """Information gain (bits) or volume removal of the weak pairs (i, j), j > i, into vals.

    With D = e^delta: P_A = a / (a + D b) = sigma(x - delta), P_B = b / (b + D a), P_E =
    (D^2 - 1) P_A P_B, and H = (1 - P_B) u + (1 - P_A) v - P_E log(D^2 - 1) with u = -log P_A
    = max(delta - x, 0) + log(1 + e^-|x - delta|), where log(1 + e^-|z|) = -log max(P_A, 1 - P_A)
    comes from a polynomial on [1/2, 1] (v likewise): no library calls, so the loop vectorises.

    Args:
        ar: (2, M, N) a and R - c, sample-major.
        cst: (4, M) D, delta, D^2 - 1 and log(D^2 - 1) (0 where delta = 0) per sample.
        i, c, volume, acc, vals: as `_strict_row`.
    """
    _prefer_512_bit_vectors()
    a_all = ar[0]
    r_all = ar[1]
    n = a_all.shape[1]
    m = cst.shape[1]
    zero = c[0]
    one = c[1]
    # Tiles of TILE pairs: the three running sums stay in L1 and the tile's columns in L2.
    for j0 in range(i + 1, n, TILE):
        ln = min(TILE, n - j0)
        out = vals[j0 - i - 1:]
        pa = acc[0, :ln]
        pb = acc[1, :ln]
        hs = acc[2, :ln]
        for jj in range(ln):
            pa[jj] = zero
            pb[jj] = zero
            hs[jj] = zero
        for k in range(m):
            a = a_all[k, i]
            ri = r_all[k, i]
            dd = cst[0, k]
            dl = cst[1, k]
            e1 = cst[2, k]
            le = cst[3, k]
            da = dd * a
            bk = a_all[k, j0:]
            rk = r_all[k, j0:]
            if volume:
                for jj in range(ln):
                    b = bk[jj]
                    pa[jj] += a / (a + dd * b)
                    pb[jj] += b / (b + da)
            else:
                for jj in range(ln):
                    b = bk[jj]
                    p_a = a / (a + dd * b)
                    p_b = b / (b + da)
                    x = ri - rk[jj]
                    u = max(dl - x, zero) + _neglog_half(max(p_a, one - p_a), c)
                    v = max(dl + x, zero) + _neglog_half(max(p_b, one - p_b), c)
                    hs[jj] += (one - p_b) * u + (one - p_a) * v - e1 * le * p_a * p_b
                    pa[jj] += p_a
                    pb[jj] += p_b
        inv_m = c[4]
        for jj in range(ln):
            pa_bar = pa[jj] * inv_m
            pb_bar = pb[jj] * inv_m
            pe_bar = max(one - pa_bar - pb_bar, zero)
            if volume:
                out[jj] = 1.0 - pa_bar * pa_bar - pb_bar * pb_bar - pe_bar * pe_bar
            else:
                robot = -(_xlogx(pa_bar, c) + _xlogx(pb_bar, c) + _xlogx(pe_bar, c))
                out[jj] = max((robot - hs[jj] * inv_m) * c[2], zero)


@njit(cache=True, error_model="numpy")
def _subtract_cost(vals: np.ndarray, i: int, n: int, mode: int, eps: float, feats: np.ndarray,
                   cost_vec: np.ndarray) -> None:
    """vals[j - i - 1] -= c(Q) of pair (i, j): mode 0 none, 1 constant, 2 interpretability
    (Eq. 9: eps - |psi_i*| + max_{j != i*} |psi_j|), 3 precomputed (condensed order)."""
    j0 = i + 1
    if mode == 1:
        for jj in range(n - j0):
            vals[jj] -= eps
    elif mode == 2:
        d = feats.shape[1]
        for jj in range(n - j0):
            top1 = -1.0
            top2 = 0.0
            for col in range(d):
                v = abs(feats[i, col] - feats[j0 + jj, col])
                if v > top1:
                    top2 = max(top1, 0.0)
                    top1 = v
                elif v > top2:
                    top2 = v
            if d == 1:
                top2 = 0.0
            vals[jj] -= eps - top1 + top2
    elif mode == 3:
        base = i * n - (i * (i + 1)) // 2
        for jj in range(n - j0):
            vals[jj] -= cost_vec[base + jj]


@njit(cache=True, error_model="numpy")
def _finish_row(vals: np.ndarray, i: int, n: int, mode: int, eps: float, feats: np.ndarray,
                cost_vec: np.ndarray, ex_ptr: np.ndarray, ex_idx: np.ndarray, thresh: float,
                out_val: np.ndarray, out_j: np.ndarray, cand_i: np.ndarray, cand_j: np.ndarray,
                cand_v: np.ndarray, found: np.int64) -> np.int64:
    """Cost, exclusions, the row's best (first of ties) and the candidates >= thresh."""
    j0 = i + 1
    _subtract_cost(vals, i, n, mode, eps, feats, cost_vec)
    for p in range(ex_ptr[i], ex_ptr[i + 1]):
        vals[ex_idx[p] - j0] = -np.inf
    best = -np.inf
    bj = -1
    for jj in range(n - j0):
        if vals[jj] > best:
            best = vals[jj]
            bj = j0 + jj
    out_val[i] = best
    out_j[i] = bj
    for jj in range(n - j0):
        if vals[jj] >= thresh:
            if found < cand_i.shape[0]:
                cand_i[found] = i
                cand_j[found] = j0 + jj
                cand_v[found] = vals[jj]
            found += 1
    return found


@njit(cache=True, nogil=True, error_model="numpy")
def strict_rows(ar: np.ndarray, c: Consts, chunk: int, volume: bool, mode: int, eps: float,
                feats: np.ndarray, cost_vec: np.ndarray, ex_ptr: np.ndarray, ex_idx: np.ndarray,
                rows: np.ndarray, thresh: float, out_val: np.ndarray, out_j: np.ndarray,
                cand_i: np.ndarray, cand_j: np.ndarray, cand_v: np.ndarray) -> np.int64:
    """Strict pairs of the given rows: each row's best into out_val/out_j, candidates collected.

    Releases the GIL, so callers run blocks of rows on several threads.

    Args:
        ar, c, chunk, volume: see `_strict_row`.
        mode, eps, feats, cost_vec: see `_subtract_cost`.
        ex_ptr, ex_idx: excluded j > i per row, CSR.
        rows: (B,) int64 rows to score.
        thresh: pairs with value >= thresh are written to cand_* (as many as fit).
        out_val, out_j: (N,) float64 / int64, filled at the given rows (-inf / -1 if all
            excluded).
        cand_i, cand_j, cand_v: (C,) candidate outputs.

    Returns:
        The number of candidates (may exceed C: then only the first C were written).
    """
    n = ar.shape[2]
    acc = np.empty((3, n), ar.dtype)
    vals = np.empty(n)
    found = np.int64(0)  # not a literal 0: one compiled _finish_row, not two
    for r in range(rows.shape[0]):
        i = rows[r]
        _strict_row(ar, i, c, chunk, volume, acc, vals)
        found = _finish_row(vals, i, n, mode, eps, feats, cost_vec, ex_ptr, ex_idx, thresh,
                            out_val, out_j, cand_i, cand_j, cand_v, found)
    return found


@njit(cache=True, nogil=True, error_model="numpy")
def weak_rows(ar: np.ndarray, cst: np.ndarray, c: Consts, volume: bool, mode: int, eps: float,
              feats: np.ndarray, cost_vec: np.ndarray, ex_ptr: np.ndarray, ex_idx: np.ndarray,
              rows: np.ndarray, thresh: float, out_val: np.ndarray, out_j: np.ndarray,
              cand_i: np.ndarray, cand_j: np.ndarray, cand_v: np.ndarray) -> np.int64:
    """`strict_rows` for weak pairs; cst as in `_weak_row`."""
    n = ar.shape[2]
    acc = np.empty((3, n), ar.dtype)
    vals = np.empty(n)
    found = np.int64(0)  # not a literal 0: one compiled _finish_row, not two
    for r in range(rows.shape[0]):
        i = rows[r]
        _weak_row(ar, cst, i, c, volume, acc, vals)
        found = _finish_row(vals, i, n, mode, eps, feats, cost_vec, ex_ptr, ex_idx, thresh,
                            out_val, out_j, cand_i, cand_j, cand_v, found)
    return found
