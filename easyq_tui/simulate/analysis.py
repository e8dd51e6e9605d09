"""The analysis of simulated runs: per-condition curves, paired comparisons, optimal stopping.

Pure functions over `RunRecord`s: `group` them by condition, `paired_difference` of a metric
over the same users, the paper's epsilon tuning (`converged_index`, `tune_epsilon`) and the
Theorem 3 stop rule against the best point in hindsight (`stopping_outcome`); `analyse` makes
the JSON-able summary of one experiment.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any, NamedTuple

import numpy as np

from easyq_tui.simulate.results import AnyRecord
from easyq_tui.simulate.spec import Variant, pool_of_variant, pool_variant
from easyq_tui.vocab import Experiment, Method, QueryType

WINDOW = 0.02
"""The paper's convergence window for epsilon tuning."""


class Condition(NamedTuple):
    """What runs of a group share: all but the user."""

    scene: str
    method: str
    query_type: str
    variant: str


def _r(x: Any) -> float:
    return round(float(x), 6)


def converged_index(m: np.ndarray | Sequence[float], window: float = WINDOW) -> int:
    """The smallest i >= 2 with m[i], m[i-1], m[i-2] inside one window [x, x + window].

    Args:
        m: (n + 1,) alignment after 0, 1, ..., n answers.
        window: the window width (paper: 0.02).

    Returns:
        i, or n when the sequence never settles.
    """
    m = np.asarray(m, float)
    for i in range(2, len(m)):
        trio = m[i - 2:i + 1]
        if trio.max() - trio.min() <= window + 1e-9:  # inclusive, robust to rounding
            return i
    return len(m) - 1


def tune_epsilon(alignments: np.ndarray, stop_values: np.ndarray, window: float = WINDOW
                 ) -> tuple[float, np.ndarray, np.ndarray]:
    """The paper's epsilon tuning (Sec. 7.2 H3): average over users of the epsilon that zeroes the
    stopping objective at the query where alignment has settled.

    For user u, i_u is `converged_index(alignments[u])`; the stopping objective at query k is
    `stop_values[u, k - 1] - epsilon` (its value with epsilon = 0, minus epsilon), so the epsilon
    that makes it zero at query i_u is `stop_values[u, i_u - 1]`.

    Args:
        alignments: (U, n + 1) alignment after 0..n answers.
        stop_values: (U, n) max_Q [IG(Q) - c(Q)] with epsilon = 0, when choosing query 1..n.
        window: the convergence window.

    Returns:
        (epsilon, (U,) per-user epsilons, (U,) per-user i).
    """
    idx = np.array([converged_index(m, window) for m in alignments])
    eps = np.asarray(stop_values, float)[np.arange(len(idx)), idx - 1]
    return float(eps.mean()), eps, idx


def stopping_outcome(stop_values: np.ndarray, info_gains: np.ndarray, costs: np.ndarray,
                     epsilon: float) -> dict[str, np.ndarray]:
    """Test the Theorem 3 stop rule with a tuned epsilon against the best point in hindsight.

    Args:
        stop_values: (U, n) objective with epsilon = 0 when choosing query 1..n.
        info_gains: (U, n) information gain of the asked query.
        costs: (U, n) c(Q_t) with epsilon = 0 (the interpretability term; 0 for a constant cost).
        epsilon: the tuned epsilon.

    Returns:
        Per-user `asked` (queries asked before the rule stops; n if it never does), `best`
        (argmax_n of the cumulative reward, 0..n), `reward` (U, n + 1) cumulative reward curves
        starting at 0, and the rewards at the stop and at the best point.
    """
    from easyq_tui.stopping import cumulative_reward, should_stop

    sv = np.asarray(stop_values, float)
    U, n = sv.shape
    asked = np.full(U, n)
    for u in range(U):
        for k in range(n):
            if should_stop(sv[u, k] - epsilon):
                asked[u] = k
                break
    reward = np.zeros((U, n + 1))
    for u in range(U):
        reward[u, 1:] = cumulative_reward(np.asarray(info_gains[u], float),
                                          np.asarray(costs[u], float) + epsilon)
    best = reward.argmax(axis=1)
    return dict(asked=asked, best=best, reward=reward,
                reward_at_stop=reward[np.arange(U), asked], reward_best=reward[np.arange(U), best])


def mean_ci(x: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and the half-width of its 95% t confidence interval."""
    from scipy import stats

    x = np.asarray(x, float)
    n = x.shape[axis]
    if n < 2:
        return x.mean(axis=axis), np.zeros_like(x.mean(axis=axis))
    se = x.std(axis=axis, ddof=1) / np.sqrt(n)
    return x.mean(axis=axis), se * stats.t.ppf(0.975, n - 1)


def group(runs: Iterable[AnyRecord]) -> dict[Condition, list[AnyRecord]]:
    """Runs by condition (scene, method, query_type, variant), each list sorted by user."""
    out: dict[Condition, list[AnyRecord]] = {}
    for r in runs:
        out.setdefault(Condition(r.scene, r.method, r.query_type, r.variant), []).append(r)
    for v in out.values():
        v.sort(key=lambda r: r.user)
    return out


def condition_label(key: Sequence[str]) -> str:
    """A short name for a condition: "information weak", "volume weak discard"..."""
    _, method, qt, variant = key
    return " ".join(p for p in (method, qt, variant) if p)


Metric = Callable[[AnyRecord], float]


def paired_difference(a: Sequence[AnyRecord], b: Sequence[AnyRecord], metric: Metric
                      ) -> tuple[float, float, int]:
    """Mean and 95% CI half-width of metric(a) - metric(b) over users present in both."""
    bu = {r.user: r for r in b}
    diffs = np.array([metric(r) - metric(bu[r.user]) for r in a if r.user in bu])
    if len(diffs) == 0:
        return float("nan"), float("nan"), 0
    m, h = mean_ci(diffs)
    return float(m), float(h), len(diffs)


METRICS: dict[str, Metric] = {
    "final_alignment": lambda r: r.alignment[-1],
    "mean_alignment": lambda r: float(np.mean(r.alignment)),
    "wrong": lambda r: float(sum(r.wrong)),
    "wrong_first10": lambda r: float(sum(r.wrong[:10])),
    "about_equal": lambda r: float(sum(r.about_equal)),
}
"""Per-run numbers compared between conditions."""

POOL_SIZE_METRICS: dict[str, Metric] = {
    "info_gain": lambda r: float(np.mean(r.info_gain)),
}
"""pool-size: the mean information gain (bits, Eq. 4, under the posterior it was asked from)
of the questions asked, per user: a bigger pool offers better questions; does it learn faster?"""


def _against_others(c: Condition, _: Iterable[Condition]) -> list[Condition]:
    # H1: information gain against volume removal and random; H2: weak against strict
    out = []
    if c.method == Method.INFORMATION:
        out += [c._replace(method=Method.VOLUME), c._replace(method=Method.RANDOM)]
    if c.query_type == QueryType.WEAK:
        out.append(c._replace(query_type=QueryType.STRICT))
    return out


def _about_equal(c: Condition, _: Iterable[Condition]) -> list[Condition]:
    out = []
    if c.variant == Variant.USE:
        out.append(c._replace(variant=Variant.DISCARD))
    if c.method == Method.INFORMATION:
        out.append(c._replace(method=Method.VOLUME))
    return out


def _unknown_delta(c: Condition, _: Iterable[Condition]) -> list[Condition]:
    if c.variant == Variant.KNOWN:
        return [c._replace(query_type=QueryType.WEAK, variant=Variant.LEARN)]
    if c.variant == Variant.LEARN:
        return [c._replace(query_type=QueryType.STRICT, variant=Variant.NONE)]
    return []


def _next_smaller_pool(c: Condition, conditions: Iterable[Condition]) -> list[Condition]:
    # each pool size against the next smaller one: 1000 - 250, 4000 - 1000
    n = pool_of_variant(c.variant)
    smaller = [pool_of_variant(o.variant) for o in conditions if o[:3] == c[:3]]
    sizes = [m for m in smaller if m is not None and n is not None and m < n]
    return [c._replace(variant=pool_variant(max(sizes)))] if sizes else []


PAIRS: dict[str, Callable[[Condition, Iterable[Condition]], list[Condition]]] = {
    Experiment.ALIGNMENT: _against_others,
    Experiment.CONTINUOUS: _against_others,
    Experiment.ABOUT_EQUAL: _about_equal,
    Experiment.UNKNOWN_DELTA: _unknown_delta,
    Experiment.POOL_SIZE: _next_smaller_pool,
}
"""Per experiment: the conditions b that a condition a is compared with (a - b, paired)."""


def _pairs(experiment: str, keys: Sequence[Condition]) -> list[tuple[Condition, Condition]]:
    """The condition pairs (a, b) whose paired difference a - b answers a claim of the paper."""
    ks = set(keys)
    against = PAIRS.get(experiment)
    if against is None:
        return []
    return [(k, c) for k in keys for c in against(k, ks) if c in ks]


POOLED_METRICS = ("mean_alignment", "final_alignment", "info_gain")
"""The numbers `pooled_pool_sizes` compares."""


def pooled_pool_sizes(groups: dict[Condition, list[AnyRecord]]) -> list[dict[str, Any]]:
    """pool-size: each bigger pool minus each smaller one, the scenes pooled, paired by (scene,
    user), per method and query type and for both query types together ("both").

    One scene's difference is too noisy to say whether a bigger pool helps in general; pooling
    the scenes' paired differences (each user of each scene one pair) is what docs/results.md's
    verdict rests on.

    Returns:
        Rows {method, query_type, a, b, pairs, mean_alignment, final_alignment, info_gain}, the
        last three [mean, 95% CI half-width] of a - b; pool sizes a > b.
    """
    metric = {**METRICS, **POOL_SIZE_METRICS}
    sizes = sorted({n for k in groups if (n := pool_of_variant(k.variant)) is not None})
    methods = sorted({k.method for k in groups})
    types = sorted({k.query_type for k in groups})
    kinds = [((qt,), str(qt)) for qt in types] + ([(tuple(types), "both")] if len(types) > 1 else [])
    out: list[dict[str, Any]] = []
    for method in methods:
        for qts, label in kinds:
            for i, small in enumerate(sizes):
                for big in sizes[i + 1:]:
                    diffs: dict[str, list[float]] = {name: [] for name in POOLED_METRICS}
                    for key, rs in groups.items():
                        if (key.method != method or key.query_type not in qts
                                or pool_of_variant(key.variant) != big):
                            continue
                        other = {r.user: r for r in groups.get(
                            key._replace(variant=pool_variant(small)), [])}
                        for r in rs:
                            if r.user in other:
                                for name in POOLED_METRICS:
                                    diffs[name].append(metric[name](r) - metric[name](other[r.user]))
                    pairs = len(diffs[POOLED_METRICS[0]])
                    if not pairs:
                        continue
                    row: dict[str, Any] = dict(method=str(method), query_type=label, a=big,
                                               b=small, pairs=pairs)
                    for name, d in diffs.items():
                        row[name] = [_r(v) for v in mean_ci(np.array(d))]
                    out.append(row)
    return out


def analyse(runs: Sequence[AnyRecord], experiment: str, n_train: int | None = None
            ) -> dict[str, Any]:
    """A small JSON-able summary: per-condition curves and counts, paired comparisons, stopping.

    Args:
        runs: run records.
        experiment: the experiment they belong to.
        n_train: stopping only: users with index < n_train tune epsilon, the others test it.

    Returns:
        {"conditions": [...], "comparisons": [...], "stopping": [...]}.
    """
    groups = group(runs)
    conditions: list[dict[str, Any]] = []
    for key, rs in groups.items():
        m = np.array([[r.prior_alignment, *r.alignment] for r in rs])
        row: dict[str, Any] = dict(scene=key.scene, method=key.method, query_type=key.query_type,
                                   variant=key.variant, users=len(rs),
                                   alignment_mean=[_r(v) for v in m.mean(axis=0)],
                                   alignment_se=[_r(v) for v in (
                                       m.std(axis=0, ddof=1) / np.sqrt(len(m)) if len(m) > 1
                                       else np.zeros(m.shape[1]))],
                                   wrong_ratio=[_r(v) for v in np.mean([r.wrong for r in rs],
                                                                       axis=0)])
        for name, f in METRICS.items():
            mean, half = mean_ci(np.array([f(r) for r in rs]))
            row[name] = [_r(mean), _r(half)]
        if rs[0].delta_mean is not None:
            err = np.array([r.delta_mean[-1] - r.true_delta for r in rs if r.delta_mean])
            row["delta_error_final"] = [_r(v) for v in mean_ci(err)]
        if rs[0].seconds is not None:
            # wall seconds per question over every question of every user (noisy on a shared
            # machine: the median is the robust figure)
            search = np.concatenate([r.search_seconds or [] for r in rs])
            total = np.concatenate([r.seconds or [] for r in rs])
            row.update(pool_size=rs[0].pool_size,
                       search_seconds_median=_r(np.median(search)),
                       search_seconds_mean=_r(search.mean()),
                       seconds_median=_r(np.median(total)), seconds_mean=_r(total.mean()),
                       info_gain=[_r(v) for v in mean_ci(np.array([POOL_SIZE_METRICS["info_gain"](r)
                                                                   for r in rs]))])
        conditions.append(row)
    comparisons: list[dict[str, Any]] = []
    for a, b in _pairs(experiment, list(groups)):
        item: dict[str, Any] = dict(scene=a.scene, a=condition_label(a), b=condition_label(b))
        for name in ("final_alignment", "mean_alignment", "wrong", "wrong_first10"):
            diff, diff_half, n = paired_difference(groups[a], groups[b], METRICS[name])
            item[name] = [_r(diff), _r(diff_half)]
        if experiment == Experiment.POOL_SIZE:
            diff, diff_half, _ = paired_difference(groups[a], groups[b],
                                                   POOL_SIZE_METRICS["info_gain"])
            item["info_gain"] = [_r(diff), _r(diff_half)]
        item["users"] = n
        comparisons.append(item)
    out: dict[str, Any] = dict(conditions=conditions, comparisons=comparisons)
    if experiment == Experiment.POOL_SIZE:
        out["pooled"] = pooled_pool_sizes(groups)
    if experiment == Experiment.STOPPING:
        out["stopping"] = [s[0] for s in (_stopping(k, rs, n_train) for k, rs in groups.items())
                           if s is not None]
    return out


def stopping_outcomes(runs: Sequence[AnyRecord], n_train: int | None = None
                      ) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """The stopping experiment's test outcomes (`stopping_outcome` with the tuned epsilon) by
    (scene, "query_type cost"), as the stopping figure draws them."""
    out = {}
    for key, rs in group(runs).items():
        s = _stopping(key, rs, n_train)
        if s is not None:
            out[(key.scene, f"{key.query_type} {key.variant}")] = s[1]
    return out


def _stopping(key: Condition, rs: Sequence[AnyRecord], n_train: int | None
              ) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
    """The summary of one stopping condition (epsilon tuned on users < n_train, default half,
    tested on the others) and its test outcome; None without both."""
    n_train = n_train if n_train is not None else len(rs) // 2
    train = [r for r in rs if r.user < n_train]
    test = [r for r in rs if r.user >= n_train]
    if not train or not test:
        return None
    m = np.array([[r.prior_alignment, *r.alignment] for r in train])
    eps, per_user, idx = tune_epsilon(m, np.array([r.stop_value for r in train]))
    res = stopping_outcome(np.array([r.stop_value for r in test]),
                           np.array([r.info_gain for r in test]),
                           np.array([r.cost for r in test]), eps)
    gap = res["asked"] - res["best"]
    # a check that is not implied by Theorem 3: where each test user's alignment actually settles
    settled = np.array([converged_index([r.prior_alignment, *r.alignment]) for r in test])
    regret = res["reward_best"] - res["reward_at_stop"]
    span = res["reward_best"] - np.minimum(res["reward"].min(axis=1), 0.0)
    return dict(scene=key.scene, query_type=key.query_type, cost=key.variant, epsilon=_r(eps),
                epsilon_users_sd=_r(per_user.std()), converged_query_mean=_r(idx.mean()),
                train_users=len(train), test_users=len(test),
                asked=[_r(v) for v in mean_ci(res["asked"])],
                best=[_r(v) for v in mean_ci(res["best"])],
                asked_minus_best=[_r(v) for v in mean_ci(gap)],
                abs_gap_mean=_r(np.abs(gap).mean()),
                test_settled=[_r(v) for v in mean_ci(settled)],
                asked_minus_settled=[_r(v) for v in mean_ci(res["asked"] - settled)],
                alignment_at_stop=[_r(v) for v in mean_ci(np.array(
                    [([r.prior_alignment, *r.alignment])[k] for r, k in zip(test, res["asked"],
                                                                              strict=True)]))],
                alignment_final=[_r(v) for v in mean_ci(np.array([r.alignment[-1] for r in test]))],
                within_2=_r(np.mean(np.abs(gap) <= 2)),
                regret=[_r(v) for v in mean_ci(regret)],
                reward_at_stop=[_r(v) for v in mean_ci(res["reward_at_stop"])],
                reward_best=[_r(v) for v in mean_ci(res["reward_best"])],
                regret_fraction=_r(np.mean(regret / np.maximum(span, 1e-12))),
                reward_mean_curve=[_r(v) for v in res["reward"].mean(axis=0)],
                asked_hist=np.bincount(res["asked"], minlength=len(rs[0].alignment) + 1).tolist(),
                best_hist=np.bincount(res["best"], minlength=len(rs[0].alignment) + 1).tolist()), res
