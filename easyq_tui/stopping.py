"""Query costs and the optimal stopping rule (paper Sec. 6, Theorem 3).

With a cost c(Q), the robot's reward for asking Q is IG(Q) - c(Q); Theorem 3: stop asking iff
r* = max_Q [IG(Q) - c(Q)] < 0. `best_pair(..., cost=c)` computes r* over a pool.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from easyq_tui.errors import EasyqError

COST_KINDS = ("constant", "interpretability")


@dataclass(frozen=True)
class Cost:
    """c(Q) as a function of psi = Phi(A) - Phi(B).

    Attributes:
        epsilon: the cost constant, in bits.
        kind: "constant" (c = epsilon) or "interpretability" (Eq. 9:
            c = epsilon - |psi_i*| + max_{j != i*} |psi_j|, i* = argmax_i |psi_i|).
    """

    epsilon: float
    kind: str = "constant"

    def __post_init__(self) -> None:
        if self.kind not in COST_KINDS:
            raise EasyqError(f"unknown cost kind {self.kind!r} (choose from {', '.join(COST_KINDS)})")
        if not np.isfinite(self.epsilon):
            raise EasyqError(f"cost epsilon must be a finite number, not {self.epsilon!r}")

    def __call__(self, psi: np.ndarray) -> np.ndarray:
        """c(Q) of each query.

        Args:
            psi: (Q, d) feature differences (or (d,) for one query).

        Returns:
            (Q,) costs.
        """
        psi = np.atleast_2d(np.asarray(psi, dtype=float))
        if self.kind == "constant":
            return np.full(len(psi), float(self.epsilon))
        mags = np.sort(np.abs(psi), axis=1)
        second = mags[:, -2] if psi.shape[1] > 1 else 0.0
        return self.epsilon - mags[:, -1] + second


def should_stop(stop_value: float) -> bool:
    """Theorem 3: stop iff r* = max_Q [IG(Q) - c(Q)] < 0.

    Args:
        stop_value: r*, e.g. `best_pair(features, samples, delta, cost=cost)[2]`.
    """
    return bool(stop_value < 0)


def cumulative_reward(info_gains: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """Cumulative active learning reward after each query: sum_{t <= n} [IG_t - c(Q_t)].

    Args:
        info_gains: (n,) information gain of each asked query, bits.
        costs: (n,) its cost.

    Returns:
        (n,) running sums.
    """
    ig = np.asarray(info_gains, dtype=float)
    c = np.asarray(costs, dtype=float)
    if ig.shape != c.shape:
        raise EasyqError(f"info_gains {ig.shape} and costs {c.shape} differ in shape")
    return np.cumsum(ig - c)
