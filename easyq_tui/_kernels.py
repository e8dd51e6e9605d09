"""Compiled kernels (numba) behind the posterior sampler and `best_pair`.

Every kernel here has a plain numpy reference in the calling module, and tests check they agree
(tests/unit/test_best_pair.py, test_posterior.py). `cache=True` keeps the compiled code on disk,
so the compile cost (see `easyq bench --suite core`) is paid once per machine.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# ---- posterior ------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _softplus(z: float) -> float:
    if z > 0.0:
        return z + math.log1p(math.exp(-z))
    return math.log1p(math.exp(z))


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


@njit(cache=True, parallel=True)
def log_posterior(theta, psi, answers, weak, layout, fixed, bounds):  # noqa: ANN001, ANN201
    """(S,) unnormalised log posterior of each row of theta (S, p)."""
    out = np.empty(theta.shape[0])
    for s in prange(theta.shape[0]):
        out[s] = _log_density(theta[s], psi, answers, weak, layout, fixed, bounds)
    return out


@njit(cache=True, parallel=True)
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
    for ch in prange(c):
        prop = np.empty(p)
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
