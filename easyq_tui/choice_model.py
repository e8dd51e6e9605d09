"""The human choice models of the paper, in log space.

Answers are coded A = 0, B = 1, About Equal = 2, and x = R(A) - R(B) for pairs.

- Strict K-way query (paper Eq. 5, with rationality beta): P(q = k) = softmax(beta R)_k.
- Weak pairwise query (paper Eq. 7): P(A) = 1 / (1 + exp(delta - beta x)),
  P(B) = 1 / (1 + exp(delta + beta x)), P(equal) = (exp(2 delta) - 1) P(A) P(B).
  delta = 0 is the strict pairwise model (P(equal) = 0, log P(equal) = -inf).

Everything is computed with softplus / logsumexp, so no NaN or inf appears for |beta x| up to
1e4 and beyond (the only -inf is log P(equal) at delta = 0, a probability that is exactly 0).
"""

from __future__ import annotations

import numpy as np

from easyq_tui.vocab import Answer

A, B, EQUAL = Answer.A.value, Answer.B.value, Answer.EQUAL.value


def softplus(z: np.ndarray) -> np.ndarray:
    """log(1 + exp(z)), stable for any z.

    Args:
        z: array of any shape.

    Returns:
        Array of the same shape.
    """
    out: np.ndarray = np.logaddexp(0.0, z)
    return out


def log_expm1(y: np.ndarray) -> np.ndarray:
    """log(exp(y) - 1) for y >= 0, stable (-inf at y = 0, ~y for large y).

    Args:
        y: array of any shape, y >= 0.

    Returns:
        Array of the same shape.
    """
    y = np.asarray(y, dtype=float)
    with np.errstate(divide="ignore"):
        # log(e^y - 1) = y + log(1 - e^-y); log1p(-e^-y) keeps full precision for small y too.
        return np.where(y > 0, y + np.log(-np.expm1(-np.maximum(y, 1e-300))), -np.inf)


def log_probs_strict(rewards: np.ndarray, beta: float | np.ndarray = 1.0) -> np.ndarray:
    """Log-probabilities of each option of a strict query: log softmax(beta * R).

    Args:
        rewards: (..., K) rewards R of the K options.
        beta: rationality, a scalar or an array broadcastable to rewards.shape[:-1].

    Returns:
        (..., K) log P(q = k).
    """
    r = np.asarray(rewards, dtype=float) * np.asarray(beta, dtype=float)[..., None]
    m = r.max(axis=-1, keepdims=True)
    out: np.ndarray = r - m - np.log(np.exp(r - m).sum(axis=-1, keepdims=True))
    return out


def log_probs_weak(
    x: np.ndarray, delta: float | np.ndarray, beta: float | np.ndarray = 1.0
) -> np.ndarray:
    """Log-probabilities of [A, B, equal] for a weak pairwise query (paper Eq. 7).

    Args:
        x: (...) reward differences R(A) - R(B).
        delta: About-Equal threshold >= 0, scalar or broadcastable to x (e.g. (M,) per sample).
        beta: rationality, scalar or broadcastable to x.

    Returns:
        (..., 3) log P(A), log P(B), log P(equal); they exponentiate to probabilities summing to 1.
    """
    bx = np.asarray(x, dtype=float) * np.asarray(beta, dtype=float)
    d = np.asarray(delta, dtype=float)
    log_a = -softplus(d - bx)
    log_b = -softplus(d + bx)
    log_e = log_expm1(2.0 * d) + log_a + log_b
    log_a, log_b, log_e = np.broadcast_arrays(log_a, log_b, log_e)
    return np.stack([log_a, log_b, log_e], axis=-1)


def answer_log_probs(
    x: np.ndarray, weak: bool, delta: float | np.ndarray = 0.0, beta: float | np.ndarray = 1.0
) -> np.ndarray:
    """The answer model of a pairwise question, strict or weak: the one used to choose questions,
    to predict the person's answer and to simulate users.

    Args:
        x: (...) reward differences R(A) - R(B).
        weak: whether About Equal is offered.
        delta: About-Equal threshold (used when weak), scalar or broadcastable to x.
        beta: rationality, scalar or broadcastable to x.

    Returns:
        (..., 2) log P(A), log P(B) (strict: log softmax(beta [x, 0])) or (..., 3) with
        log P(equal) appended (weak, Eq. 7).
    """
    if weak:
        return log_probs_weak(x, delta, beta)
    x = np.asarray(x, dtype=float) * np.asarray(beta, dtype=float)
    return log_probs_strict(np.stack([x, np.zeros_like(x)], axis=-1))


def log_likelihood(
    x: np.ndarray,
    answers: np.ndarray,
    weak: np.ndarray,
    delta: float | np.ndarray = 1.0,
    beta: float | np.ndarray = 1.0,
) -> np.ndarray:
    """Log-likelihood of a sequence of pairwise answers, summed over the answers.

    Args:
        x: (S, n) reward differences R(A_k) - R(B_k) under S parameter samples.
        answers: (n,) answer codes (0 = A, 1 = B, 2 = equal).
        weak: (n,) whether About Equal was offered for answer k (else delta = 0 for it).
        delta: scalar or (S,) per-sample threshold.
        beta: scalar or (S,) per-sample rationality.

    Returns:
        (S,) sum over k of log P(answer_k | x_k).
    """
    x = np.asarray(x, dtype=float)
    answers = np.asarray(answers, dtype=int)
    d = np.asarray(delta, dtype=float)
    d = (d[:, None] if d.ndim else d) * np.asarray(weak, dtype=float)[None, :]
    b = np.asarray(beta, dtype=float)
    b = b[:, None] if b.ndim else b
    logp = log_probs_weak(x, d, b)
    out: np.ndarray = np.take_along_axis(logp, answers[None, :, None], axis=-1)[..., 0].sum(axis=-1)
    return out
