"""One run: a simulated user answering the learner's questions (`learner.choose` / `update`).

`run_one(spec)` asks `spec.queries` questions of the run's simulated user and returns its
`RunRecord`. The pool is loaded once per process from its spec and the disk cache, never pickled.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from easyq_tui import acquisition, learner, metrics
from easyq_tui import users as users_mod
from easyq_tui.posterior import Samples
from easyq_tui.simulate.continuous import CONTINUOUS_BUDGET, continuous_query
from easyq_tui.simulate.results import AnyRecord, record_type, series_names
from easyq_tui.simulate.spec import (
    RunSpec,
    Variant,
    cached_pool,
    cached_scene,
    learner_config,
    make_user,
    stream,
)
from easyq_tui.vocab import Answer, Experiment


def _r(x: Any) -> float:
    return round(float(x), 6)


def run_one(spec: RunSpec) -> AnyRecord:
    """Simulate one run and return its record.

    Args:
        spec: the run.

    Returns:
        The run's identity, `true_w`, `true_delta`, `prior_alignment` and per-question lists
        `alignment`, `wrong`, `about_equal`, `answer`, `info_gain`, `value`, `pair` (pool
        indices, or the two control vectors for "continuous"), plus `stop_value` and `cost`
        (stopping), `delta_mean` (learned delta) or, for "pool-size", the wall seconds per
        question: `search_seconds` (choosing the pair) and `seconds` (the whole question:
        search, answer and posterior update).
    """
    from easyq_tui import acquisition

    continuous = spec.experiment == Experiment.CONTINUOUS
    if continuous:
        features, d = None, cached_scene(spec.scene).d
    else:
        features = cached_pool(spec.scene, spec.pool_size, spec.pool_seed).features
        d = features.shape[1]
    user = make_user(spec, d)
    # pool-size: every pool size gets the same prior samples and answer noise stream, so the
    # pool is the only difference between paired runs
    variant = "" if spec.experiment == Experiment.POOL_SIZE else spec.variant
    rng = stream(spec.seed, "run", spec.experiment, spec.scene, spec.user, spec.method,
                 spec.query_type, variant)
    answer_rng = stream(spec.seed, "answers", spec.experiment, spec.scene, spec.user,
                        spec.method, spec.query_type, variant)
    timed = spec.experiment == Experiment.POOL_SIZE
    weak = spec.query_type.weak
    config = learner_config(spec, user)
    samples = learner.prior(d, config, rng)
    stopping = spec.experiment == Experiment.STOPPING

    history = learner.History.empty(d)
    asked: list[tuple[int, int]] = []
    rec: dict[str, list[Any]] = {k: [] for k in series_names(spec.experiment, spec.query_type,
                                                         spec.variant)}
    prior_alignment = metrics.alignment(user.w, samples.w)
    if timed and features is not None:
        # compile numba's kernels first (tens of seconds), so question 1's time is a question's
        _warm_up(features, samples, config)
    for _ in range(spec.queries):
        t0 = time.perf_counter()
        if features is None:
            scene = cached_scene(spec.scene)
            ua, ub, value = continuous_query(scene, samples.w, config.model_delta(samples),
                                             spec.method, rng,
                                             **CONTINUOUS_BUDGET.get(spec.scene, {}))
            fa, fb = scene.features(np.stack([ua, ub]))
            psi = fa - fb
            rec["pair"].append(([_r(v) for v in ua], [_r(v) for v in ub]))
            gain = float(acquisition.information_gain(psi[None, :], samples.w,
                                                      config.model_delta(samples))[0])
        else:
            q = learner.choose(samples, features, config, asked, rng, stop_value=stopping)
            if timed:
                rec["search_seconds"].append(_r(time.perf_counter() - t0))
            asked.append((q.i, q.j))
            psi, gain = q.psi, q.info_gain
            rec["pair"].append((q.i, q.j))
            value = q.value
            if stopping:
                # the stopping experiment's value is r* (epsilon = 0: IG - the cost's shape)
                assert q.stop_value is not None  # asked for with stop_value=True
                value = q.stop_value
                rec["stop_value"].append(_r(q.stop_value))
                rec["cost"].append(_r(q.cost))
        ans = Answer(users_mod.answer(user, psi, weak, answer_rng))
        rec["answer"].append(ans)
        rec["wrong"].append(int(metrics.is_wrong(user.w, psi, ans)))
        rec["about_equal"].append(int(ans == Answer.EQUAL))
        rec["info_gain"].append(_r(gain))
        rec["value"].append(_r(value))
        if not (spec.variant == Variant.DISCARD and ans == Answer.EQUAL):
            history = history.with_answer(psi, ans, weak)
        if len(history):
            samples = learner.update(history, config, rng)
        rec["alignment"].append(_r(metrics.alignment(user.w, samples.w)))
        if config.learns_delta:
            rec["delta_mean"].append(_r(np.mean(np.asarray(samples.delta))))
        if timed:
            rec["seconds"].append(_r(time.perf_counter() - t0))
    return record_type(spec.experiment)(
        experiment=spec.experiment, scene=spec.scene, method=spec.method,
        query_type=spec.query_type, user=spec.user, queries=spec.queries,
        pool_size=spec.pool_size, variant=spec.variant, n_samples=spec.n_samples,
        delta_prior_max=spec.delta_prior_max, true_w=[_r(v) for v in user.w],
        true_delta=_r(user.delta), prior_alignment=_r(prior_alignment), **rec)


def _warm_up(features: np.ndarray, samples: Samples, config: learner.LearnerConfig) -> None:
    """One search on 4 trajectories and one posterior update, on a private generator, with
    numba's JIT search kernels loaded (a process's first searches would otherwise run on the
    install's ahead-of-time ones while the JIT loads in the background: `acquisition.row_kernel`)."""
    acquisition.warm_up(bool(config.weak), sampler=False)
    rng = np.random.default_rng(0)
    learner.choose(samples, features[:4], config, (), rng, stop_value=False)
    psi = features[:1] - features[1:2]
    learner.update(learner.History.of(psi, [0], [config.weak], psi.shape[1]), config, rng)
