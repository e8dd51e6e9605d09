"""The app (engine.LoopSession) and `easyq simulate` (simulate.run_one) run the one learner.

Each is compared, question by question, with the learner's own loop fed the same generator and
the same answers: the same pairs, predicted probabilities, stop values and posterior samples. So
the app and the simulations ask the same questions for the same seed, config and answers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from easyq_tui import engine, learner, simulate, users
from easyq_tui.engine import LoopSession, SessionConfig
from easyq_tui.pool import load_pool
from easyq_tui.simulate import run as simulate_run
from easyq_tui.vocab import Answer

SCENES = ["lds", "driver", "tosser", "fetch"]
POOL = 40
QUESTIONS = 4


@pytest.mark.parametrize("kind", ["constant", "interpretability"])
@pytest.mark.parametrize("query_type", ["strict", "weak"])
@pytest.mark.parametrize("scene", SCENES)
def test_the_app_asks_what_the_learner_asks(tmp_path: Path, scene, query_type, kind) -> None:
    config = SessionConfig(scene=scene, pool_size=POOL, seed=5, n_samples=30,
                           query_type=query_type, cost=0.05, cost_kind=kind)
    app = LoopSession.create(config, tmp_path / "s.json")
    features = app.pool.features
    d = features.shape[1]
    lc = config.learner_config("information")
    rng = engine._session_rng(5)
    samples = learner.prior(d, lc, rng)
    np.testing.assert_array_equal(app.samples["information"].w, samples.w)
    user = users.make_user(d, np.random.default_rng(1), delta=1.0)
    answer_rng = np.random.default_rng(2)
    history, asked = learner.History.empty(d), []
    for n in range(1, QUESTIONS + 1):
        ref = learner.choose(samples, features, lc, asked, rng)
        q = app.next_question()
        assert (q.number, q.i, q.j) == (n, ref.i, ref.j)
        np.testing.assert_array_equal(q.features_a - q.features_b, ref.psi)
        assert q.probs == {a.word: pytest.approx(float(p), abs=1e-15)
                           for a, p in zip(ref.answers, ref.probs, strict=True)}
        assert (q.info_gain, q.value, q.cost, q.stop_value) == (
            ref.info_gain, ref.value, ref.cost, ref.stop_value)
        ans = Answer(users.answer(user, ref.psi, lc.weak, answer_rng))
        app.answer(ans.word)
        asked.append((ref.i, ref.j))
        history = history.with_answer(ref.psi, ans, lc.weak)
        samples = learner.update(history, lc, rng)
        np.testing.assert_array_equal(app.samples["information"].w, samples.w)
    app.close()


@pytest.mark.parametrize("experiment,variant", [("alignment", ""), ("stopping", "interpretability"),
                                                ("stopping", "constant")])
@pytest.mark.parametrize("query_type", ["strict", "weak"])
@pytest.mark.parametrize("scene", SCENES)
def test_simulate_runs_the_learner_loop(scene, query_type, experiment, variant) -> None:
    spec = simulate.RunSpec(experiment=experiment, scene=scene, method="information",
                            query_type=query_type, user=3, seed=7, queries=QUESTIONS,
                            pool_size=POOL, pool_seed=7, variant=variant, n_samples=30)
    run = simulate.run_one(spec)
    features = load_pool(scene, POOL, 7).features
    d = features.shape[1]
    user = simulate.make_user(spec, d)
    config = simulate_run.learner_config(spec, user)
    rng = simulate.stream(7, "run", experiment, scene, 3, "information", query_type, variant)
    samples = learner.prior(d, config, rng)
    history, asked = learner.History.empty(d), []
    for k in range(QUESTIONS):
        ref = learner.choose(samples, features, config, asked, rng,
                             stop_value=experiment == "stopping")
        assert list(run.pair[k]) == [ref.i, ref.j]
        assert run.info_gain[k] == round(ref.info_gain, 6)
        if experiment == "stopping":
            assert run.stop_value[k] == round(ref.stop_value, 6)
            assert run.cost[k] == round(ref.cost, 6)
        asked.append((ref.i, ref.j))
        history = history.with_answer(ref.psi, run.answer[k], config.weak)
        samples = learner.update(history, config, rng)
        # alignment of the learner's posterior, as the run recorded it
        m = samples.w / np.linalg.norm(samples.w, axis=1, keepdims=True)
        assert run.alignment[k] == pytest.approx(float((m @ user.w).mean()), abs=2e-6)
