"""Compiled kernels (numba) behind the posterior sampler and `best_pair`.

Every kernel here has a plain numpy reference in the calling module, and tests check they agree
(tests/unit/test_best_pair.py, test_posterior.py). `cache=True` keeps the compiled code on disk,
so the compile cost (see `easyq bench --suite core`) is paid once per machine.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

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
def _log_density(th, psi, answers, weak, layout, fixed, bounds):  # noqa: ANN001, ANN202
    """Unnormalised log posterior of one theta = [w (d), delta?, log beta?]."""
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
    return total


@njit(cache=True)
def log_posterior(theta, psi, answers, weak, layout, fixed, bounds):  # noqa: ANN001, ANN201
    """(S,) unnormalised log posterior of each row of theta (S, p)."""
    out = np.empty(theta.shape[0])
    for s in range(theta.shape[0]):
        out[s] = _log_density(theta[s], psi, answers, weak, layout, fixed, bounds)
    return out


# Serial on purpose: an update is a few ms of work, and on a shared 2-core machine parallel
# threads that wait for each other were 5x slower than one thread (measured: 250 vs 47 ms).
@njit(cache=True)
def mh_chains(theta, lp, z, log_u, psi, answers, weak, layout, fixed, bounds):  # noqa: ANN001, ANN201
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
            lq = _log_density(prop, psi, answers, weak, layout, fixed, bounds)
            if log_u[s, ch] < lq - lp[ch]:
                for i in range(p):
                    theta[ch, i] = prop[i]
                lp[ch] = lq
                acc[ch] += 1
    return acc.sum()


# ---- best_pair ------------------------------------------------------------------------------
# Rewards are exponentiated once per (trajectory, sample): a = exp(R - c), with c the midpoint of
# the sample's reward range, so a is in [e^-h, e^h] for the half-range h. Per (pair, sample) the
# strict kernel then needs one division, and sum_w log(a_i + a_j) is a product of `chunk` factors
# per log (chunk is chosen so a chunk's product cannot under- or overflow).

LN2 = math.log(2.0)


@njit(cache=True, error_model="numpy", inline="always")
def _binary_entropy(p: float) -> float:
    if p <= 0.0 or p >= 1.0:
        return 0.0
    return -p * math.log(p) - (1.0 - p) * math.log(1.0 - p)


@njit(cache=True, error_model="numpy", inline="always")
def _xlogx(p: float) -> float:
    if p <= 0.0:
        return 0.0
    return p * math.log(p)


# atanh(u) / u for u^2 <= 1/9: a degree-7 Chebyshev fit in u^2 (log1p error < 2e-13 in float64).
ATANH_FIT = (0.9999999999998355, 0.3333333334393489, 0.19999998345625736, 0.14285822237441928, 0.11107524529105464, 0.09156484955622839, 0.07030301828445268, 0.10037314258755717)


def weak_constants(dtype: type) -> tuple:
    """(1, 2, ATANH_FIT...) in the kernel's float type, so float32 loops stay float32."""
    return tuple(dtype(v) for v in (1.0, 2.0, *ATANH_FIT))


# The same for float32 loops: degree 4 reaches float32's own precision (error 5e-8).
_F32 = tuple(np.float32(v) for v in (1.0000000079804126, 0.33333120092399815, 0.20013224643872352,
                                      0.13976501504506658, 0.14082726834064924))


def _atanh_series(u2, c):  # noqa: ANN001, ANN202
    """atanh(u) / u from u^2; compiled per float type by the overload below."""
    raise NotImplementedError("only callable from compiled code")


@overload(_atanh_series, inline="always", fastmath=True)
def _atanh_series_impl(u2, c):  # noqa: ANN001, ANN202
    if isinstance(u2, types.Float) and u2.bitwidth == 32:
        def series32(u2, c):  # noqa: ANN001, ANN202
            acc = _F32[4]
            acc = acc * u2 + _F32[3]
            acc = acc * u2 + _F32[2]
            acc = acc * u2 + _F32[1]
            return acc * u2 + _F32[0]
        return series32

    def series64(u2, c):  # noqa: ANN001, ANN202
        acc = c[9]
        acc = acc * u2 + c[8]
        acc = acc * u2 + c[7]
        acc = acc * u2 + c[6]
        acc = acc * u2 + c[5]
        acc = acc * u2 + c[4]
        acc = acc * u2 + c[3]
        return acc * u2 + c[2]
    return series64


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _strict_sums(ea, ar, i: int, j: int, k0: int, k1: int, one):  # noqa: ANN001, ANN202
    """sum_k p_k, sum_k (a log a + b log b)_k / s_k and prod_k s_k over samples k0..k1-1.

    The sums run in the arrays' type (float32 doubles the lanes); the product is float64 for
    its range.
    """
    psum = one - one
    tsum = one - one
    prod = 1.0
    for k in range(k0, k1):
        s = ea[i, k] + ea[j, k]
        inv = one / s
        psum += ea[i, k] * inv
        tsum += (ar[i, k] + ar[j, k]) * inv
        prod *= np.float64(s)
    return np.float64(psum), np.float64(tsum), prod


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _pair_strict(ea, ar, i: int, j: int, chunk: int, objective: int, one) -> float:  # noqa: ANN001
    """Information gain (bits, objective 0) or volume removal (1) of one strict pair.

    With s = a + b and p = a / s, the human's entropy H(p) = log s - (a log a + b log b) / s
    (log a = R - c is known), so sum_w log s is the log of a product (Eq. 6's second term).
    """
    m = ea.shape[1]
    if chunk >= m:
        psum, tsum, prod = _strict_sums(ea, ar, i, j, 0, m, one)
        pbar = psum / m
        if objective == 1:
            return 2.0 * pbar * (1.0 - pbar)
        q = 1.0 - pbar
        if pbar > 0.0 and q > 0.0:
            # h(p) - log(prod) / m with two logs instead of three:
            # -p log(p / q) - log(q^m prod) / m, and q^m is a few multiplications.
            z = q**m * prod
            if 1e-300 < z < 1e300:
                return max((-pbar * math.log(pbar / q) - (math.log(z) - tsum) / m) / LN2, 0.0)
        lsum = math.log(prod)
    else:
        psum = 0.0
        tsum = 0.0
        lsum = 0.0
        for k0 in range(0, m, chunk):
            p_, t_, prod = _strict_sums(ea, ar, i, j, k0, min(k0 + chunk, m), one)
            psum += p_
            tsum += t_
            lsum += math.log(prod)
        pbar = psum / m
        if objective == 1:
            return 2.0 * pbar * (1.0 - pbar)
    return max((_binary_entropy(pbar) - (lsum - tsum) / m) / LN2, 0.0)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _pair_weak_volume(ea, i: int, j: int, dd, c) -> float:
    """Volume removal of one weak pair: 1 - sum_q (mean_w P_q)^2."""
    m = ea.shape[1]
    one = c[0]
    pa_sum = one - one
    pb_sum = one - one
    for k in range(m):
        a = ea[i, k]
        b = ea[j, k]
        sa = a + dd[k] * b
        sb = b + dd[k] * a
        q = one / (sa * sb)
        pa_sum += a * sb * q
        pb_sum += b * sa * q
    pa_bar = np.float64(pa_sum) / m
    pb_bar = np.float64(pb_sum) / m
    pe_bar = max(1.0 - pa_bar - pb_bar, 0.0)
    return 1.0 - pa_bar * pa_bar - pb_bar * pb_bar - pe_bar * pe_bar


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _pair_weak(ea, rr, i: int, j: int, dd, dl, e1, le, c) -> float:
    """Information gain (bits) of one weak pair; arrays float32 or float64, c = weak_constants.

    With D = e^delta: P_A = a / (a + D b), P_B = b / (b + D a), P_E = (D^2 - 1) P_A P_B, and
    H = (1 - P_B)(log s_A - log a) + (1 - P_A)(log s_B - log b) - P_E log(D^2 - 1).
    log s_A = max(log a, log D b) + log1p(min / max), the log1p from a short series, so the
    loop has no library calls and vectorises (float32 doubles the lanes).
    """
    m = ea.shape[1]
    one = c[0]
    two = c[1]
    pa_sum = one - one
    pb_sum = one - one
    h_sum = one - one
    for k in range(m):
        a = ea[i, k]
        b = ea[j, k]
        db = dd[k] * b
        da = dd[k] * a
        sa = a + db
        sb = b + da
        ma = max(a, db)
        mb = max(b, da)
        # One division for 1/s_A, 1/s_B and the two series arguments.
        ga = sa * (ma + sa)
        gb = sb * (mb + sb)
        q = one / (ga * gb)
        qa = gb * q
        qb = ga * q
        pa = a * (ma + sa) * qa
        pb = b * (mb + sb) * qb
        # t = min / max in [0, 1]; u = t / (2 + t) = min / (max + s).
        ua = (sa - ma) * sa * qa
        ub = (sb - mb) * sb * qb
        # log s = log max + 2 atanh(u) (= log(1 + min / max)), from a short series.
        ri = rr[i, k]
        rj = rr[j, k]
        lsa = max(ri, rj + dl[k]) + two * ua * _atanh_series(ua * ua, c)
        lsb = max(rj, ri + dl[k]) + two * ub * _atanh_series(ub * ub, c)
        pe = e1[k] * pa * pb
        h_sum += (one - pb) * (lsa - ri) + (one - pa) * (lsb - rj) - pe * le[k]
        pa_sum += pa
        pb_sum += pb
    pa_bar = np.float64(pa_sum) / m
    pb_bar = np.float64(pb_sum) / m
    h_sum = np.float64(h_sum)
    pe_bar = max(1.0 - pa_bar - pb_bar, 0.0)
    h_robot = -(_xlogx(pa_bar) + _xlogx(pb_bar) + _xlogx(pe_bar))
    return max((h_robot - h_sum / m) / LN2, 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def _pair_cost(i: int, j: int, n: int, mode: int, eps: float, feats, cost_vec) -> float:
    """c(Q) of pair (i, j): 0 none, 1 constant, 2 interpretability (Eq. 9), 3 precomputed."""
    if mode == 0:
        return 0.0
    if mode == 1:
        return eps
    if mode == 2:
        top1 = -1.0
        top2 = 0.0
        for c in range(feats.shape[1]):
            v = abs(feats[i, c] - feats[j, c])
            if v > top1:
                top2 = max(top1, 0.0)
                top1 = v
            elif v > top2:
                top2 = v
        if feats.shape[1] == 1:
            top2 = 0.0
        return eps - top1 + top2
    return cost_vec[i * n - (i * (i + 1)) // 2 + (j - i - 1)]


@njit(cache=True, fastmath=True, error_model="numpy")
def _best_in_row(i, a, r, ar, weak, dd, dl, e1, le, c, chunk, objective, cost_mode, eps, feats,
                 cost_vec, ex_ptr, ex_idx):  # noqa: ANN001, ANN202
    """(value, j) of the best j > i for row i; j = -1 if every j is excluded.

    A plain (not parfor) function: numba's parfor lowering does not vectorise the weak loop.
    """
    n = a.shape[0]
    best = -1e300
    bj = -1
    p = ex_ptr[i]
    pend = ex_ptr[i + 1]
    for j in range(i + 1, n):
        while p < pend and ex_idx[p] < j:
            p += 1
        if p < pend and ex_idx[p] == j:
            continue
        if weak and objective == 0:
            v = _pair_weak(a, r, i, j, dd, dl, e1, le, c)
        elif weak:
            v = _pair_weak_volume(a, i, j, dd, c)
        else:
            v = _pair_strict(a, ar, i, j, chunk, objective, c[0])
        v -= _pair_cost(i, j, n, cost_mode, eps, feats, cost_vec)
        if v > best:
            best = v
            bj = j
    return best, bj


@njit(cache=True, parallel=True)
def best_pairs(a, r, weak, dd, dl, e1, le, c, chunk, objective, cost_mode, eps, feats, cost_vec,
               ex_ptr, ex_idx, out_val, out_j):  # noqa: ANN001, ANN201
    """For each row i, the best j > i: fills out_val[i], out_j[i] (-1 if every j is excluded).

    Args:
        a: (N, M) exp(R - c) per trajectory and sample.
        r: (N, M) R - c.
        weak: whether the query is weak (About Equal offered).
        dd, dl, e1, le: (M,) e^delta, delta, e^{2 delta} - 1 and log(e^{2 delta} - 1) (0 if delta = 0).
        c: weak_constants of the arrays' float type (a, r, dd, ... may be float32 when weak).
        chunk: samples per product in the strict kernel.
        objective: 0 information gain (bits), 1 volume removal.
        cost_mode, eps, feats, cost_vec: see `_pair_cost`.
        ex_ptr, ex_idx: excluded j > i per row, CSR with sorted indices.
    """
    n = a.shape[0]
    ar = a * r
    for f in prange((n + 1) // 2):
        # Fold row f with row n - 1 - f so that both threads get the same amount of work.
        lo = np.int64(f)
        hi = np.int64(n - 1) - lo
        v, j = _best_in_row(lo, a, r, ar, weak, dd, dl, e1, le, c, chunk, objective, cost_mode, eps,
                            feats, cost_vec, ex_ptr, ex_idx)
        out_val[lo] = v
        out_j[lo] = j
        if hi != lo:
            v, j = _best_in_row(hi, a, r, ar, weak, dd, dl, e1, le, c, chunk, objective, cost_mode,
                                eps, feats, cost_vec, ex_ptr, ex_idx)
            out_val[hi] = v
            out_j[hi] = j
