"""LoopSession: answers are saved as they come, resume and undo ask the same question again."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from easyq_tui import session as store
from easyq_tui.engine import LoopSession, SessionConfig
from easyq_tui.errors import EasyqError, SessionError
from easyq_tui.vocab import CostKind, Known, Learned, Method, QueryType

SMALL = dict(scene="lds", pool_size=30, seed=3, n_samples=40)


def _answer_for(question, true_w: np.ndarray) -> str:
    x = float(true_w @ (question.features_a - question.features_b))
    if question.weak and abs(x) < 0.3:
        return "equal"
    return "A" if x > 0 else "B"


def test_answers_are_saved_and_resume_asks_the_same_question(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    run = LoopSession.create(SessionConfig(**SMALL), path)
    true_w = np.array([1.0, -0.5, 0.2, 0.0, -0.3, 0.4])[: run.pool.features.shape[1]]
    asked = set()
    for n in range(1, 5):
        q = run.next_question()
        assert q is not None and q.number == n
        assert (q.i, q.j) not in asked and q.i != q.j
        asked.add((q.i, q.j))
        assert 0.0 <= q.info_gain <= np.log2(3) + 1e-9
        assert sum(q.probs.values()) == pytest.approx(1.0)
        run.answer(_answer_for(q, true_w), seconds=0.5)
        assert len(store.load(path).queries) == n  # saved before answer() returned
    upcoming = run.next_question()
    belief = run.belief()

    again = LoopSession.open(path)
    resumed = again.next_question()
    assert (resumed.i, resumed.j) == (upcoming.i, upcoming.j)
    assert resumed.info_gain == pytest.approx(upcoming.info_gain)
    np.testing.assert_array_equal(again.belief().mean, belief.mean)
    assert again.belief().n_answers == 4


def test_undo_asks_the_same_question_again(tmp_path: Path) -> None:
    run = LoopSession.create(SessionConfig(**SMALL, query_type="strict"), tmp_path / "s.json")
    run.answer("A")
    second = run.next_question()
    run.answer("B")
    removed = run.undo()
    assert removed is not None and removed.number == 2
    back = run.next_question()
    assert (back.i, back.j) == (second.i, second.j)
    assert len(store.load(run.path).queries) == 1


def test_strict_questions_refuse_about_equal(tmp_path: Path) -> None:
    run = LoopSession.create(SessionConfig(**SMALL, query_type="strict"), tmp_path / "s.json")
    assert "equal" not in run.next_question().probs
    with pytest.raises(EasyqError, match="one of A, B"):
        run.answer("equal")
    assert store.load(run.path).queries == []


def test_learned_delta_is_in_the_belief(tmp_path: Path) -> None:
    run = LoopSession.create(SessionConfig(**SMALL, delta="learn"), tmp_path / "s.json")
    run.answer("equal")
    belief = run.belief()
    assert belief.delta_mean is not None and belief.delta_mean > 0


def test_study_learners_learn_only_from_their_own_questions(tmp_path: Path) -> None:
    schedule = ("volume", "information", "information", "volume")
    config = SessionConfig(**SMALL, methods=("volume", "information"), query_type="strict",
                           schedule=schedule, max_questions=4, mode="study")
    run = LoopSession.create(config, tmp_path / "s.json")
    prior_information = run.belief("information").mean.copy()
    q = run.next_question()
    assert q.learner == "volume"
    run.answer("A")
    np.testing.assert_array_equal(run.belief("information").mean, prior_information)
    assert run.belief("volume").n_answers == 1
    for expected in schedule[1:]:
        q = run.next_question()
        assert q.learner == expected
        run.answer("B")
    assert run.next_question() is None and run.exhausted
    run.annotate_last(easy=6, distinguish=True)
    assert store.load(run.path).queries[-1].extra == {"easy": 6, "distinguish": True}


def test_finish_and_resume_after_the_last_question(tmp_path: Path) -> None:
    run = LoopSession.create(SessionConfig(**SMALL), tmp_path / "s.json")
    run.answer("A")
    run.finish("enough")
    again = LoopSession.open(run.path)
    assert again.finished and again.stop_reason == "enough"
    assert again.next_question() is None
    assert 0 <= again.best_index() < 30


def test_never_overwrites_an_existing_session(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text("precious")
    with pytest.raises(EasyqError, match="already exists"):
        LoopSession.create(SessionConfig(**SMALL), path)
    assert path.read_text() == "precious"


def test_read_only_session_refuses_answers(tmp_path: Path) -> None:
    run = LoopSession.create(SessionConfig(**SMALL), tmp_path / "s.json")
    run.answer("A")
    view = LoopSession.open(run.path, read_only=True)
    with pytest.raises(EasyqError, match="read-only"):
        view.answer("A")
    assert view.belief_after(0).n_answers == 1


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d["pool"].update(fingerprint="0" * 64), "different pool"),
        (lambda d: (d.update(scene="nosuch"), d["config"].update(scene="nosuch")), "unknown scene"),
        (lambda d: d["config"].update(method="x"), "unknown field `method`"),
    ],
)
def test_foreign_sessions_are_refused_untouched(tmp_path: Path, mutate, message: str) -> None:
    run = LoopSession.create(SessionConfig(**SMALL), tmp_path / "s.json")
    run.answer("B")
    doc = store.load(run.path).to_json()  # the version-1 layout, which easyq reads too
    mutate(doc)
    run.path.write_text(json.dumps(doc))
    before = run.path.read_bytes()
    with pytest.raises(SessionError, match=message):
        LoopSession.open(run.path)
    assert run.path.read_bytes() == before


def test_bad_config_is_one_line() -> None:
    with pytest.raises(EasyqError, match="unknown method"):
        SessionConfig(scene="lds", methods=("telepathy",))
    with pytest.raises(EasyqError, match="unknown scene"):
        SessionConfig(scene="moon")
    # the file's ranges hold for a config made in Python too (one place: records.ConfigDoc)
    for bad, where in ((dict(pool_size=1), "pool_size"), (dict(delta=1e308), "delta"),
                       (dict(cost=float("nan")), "cost"), (dict(seed=-1), "seed"),
                       (dict(n_samples=True), "n_samples"), (dict(max_questions=0), "max_questions")):
        with pytest.raises(EasyqError, match=rf"bad config: .* at `\$\.{where}`") as exc:
            SessionConfig(scene="lds", **bad)
        assert "\n" not in str(exc.value)
    with pytest.raises(EasyqError, match="needs delta > 0"):
        SessionConfig(scene="lds", delta=0.0)
    with pytest.raises(EasyqError, match="a number or 'learn'"):
        SessionConfig(scene="lds", delta="lots")


def test_config_spellings_are_parsed_once_into_typed_values() -> None:
    config = SessionConfig(scene="lds", methods=["volume", "information"], query_type="strict",
                           delta="learn", cost_kind="interpretability", pool_size=np.int64(40),
                           schedule=("information", "volume"))
    assert config.methods == (Method.VOLUME, Method.INFORMATION)
    assert all(type(m) is Method for m in (*config.methods, *config.schedule))
    assert config.query_type is QueryType.STRICT and config.cost_kind is CostKind.INTERPRETABILITY
    assert config.delta == Learned() and type(config.pool_size) is int
    assert SessionConfig(scene="lds", delta=2).delta == Known(2.0)
    learner = config.learner_config("volume")
    assert (learner.method, learner.delta, learner.cost_kind) == (
        Method.VOLUME, Learned(), CostKind.INTERPRETABILITY)
    # what the file stores, and back
    doc = config.to_json()
    assert doc["delta"] == "learn" and list(doc["methods"]) == ["volume", "information"]
    assert SessionConfig.of(config.to_doc()) == config


def test_new_session_in_a_missing_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(EasyqError, match="does not exist"):
        LoopSession.create(SessionConfig(**SMALL), tmp_path / "no" / "s.json")
    assert not (tmp_path / "no").exists()


def test_interpretability_cost_is_charged(tmp_path: Path) -> None:
    run = LoopSession.create(SessionConfig(**SMALL, cost=0.05, cost_kind="interpretability"),
                             tmp_path / "s.json")
    q = run.next_question()
    psi = np.abs(q.features_a - q.features_b)
    top = np.argmax(psi)
    expected = 0.05 - psi[top] + np.max(np.delete(psi, top))
    assert q.cost == pytest.approx(expected)
    assert q.stop_value >= q.info_gain - q.cost - 1e-9  # r* maximises IG - c over all pairs


# ---- the Question's numbers against brute force (issue 15) ------------------------------------


def _brute_probs(w: np.ndarray, psi: np.ndarray, delta: float, weak: bool) -> np.ndarray:
    """(K,) mean over samples of P(A), P(B) (, P(equal)), straight from paper Eq. 7."""
    x = w @ psi
    d = delta if weak else 0.0
    p_a = 1.0 / (1.0 + np.exp(d - x))
    p_b = 1.0 / (1.0 + np.exp(d + x))
    p = np.stack([p_a, p_b, 1.0 - p_a - p_b], axis=1).mean(axis=0)
    return p if weak else p[:2] / p[:2].sum()


def _brute_information(w: np.ndarray, psi: np.ndarray, delta: float, weak: bool) -> float:
    """IG in bits = H(mean_w P) - mean_w H(P), for one question."""
    x = w @ psi
    d = delta if weak else 0.0
    p_a = 1.0 / (1.0 + np.exp(d - x))
    p_b = 1.0 / (1.0 + np.exp(d + x))
    per = np.stack([p_a, p_b, 1.0 - p_a - p_b], axis=1) if weak else np.stack([p_a, p_b], axis=1)
    h = lambda p: -np.sum(np.where(p > 0, p * np.log2(np.where(p > 0, p, 1.0)), 0.0), axis=-1)  # noqa: E731
    return float(h(per.mean(axis=0)) - h(per).mean())


def _brute_stop_value(run: LoopSession, learner: str, cost) -> float:
    """max over the pairs not asked yet of IG - c(Q) (Theorem 3), by enumerating them."""
    f = run.pool.features
    w = run.samples[learner].w
    asked = {tuple(sorted(q.pair)) for q in run.records}
    best = -np.inf
    for i in range(len(f)):
        for j in range(i + 1, len(f)):
            if (i, j) in asked:
                continue
            psi = f[i] - f[j]
            c = float(np.asarray(cost(psi[None, :]))[0])
            best = max(best, _brute_information(w, psi, run.config.delta.value, run.config.weak) - c)
    return best


@pytest.mark.parametrize("overrides", [
    dict(query_type="weak", delta=0.7),
    dict(query_type="strict"),
    dict(query_type="weak", methods=("volume",)),
    dict(query_type="weak", cost=0.05, cost_kind="interpretability"),
])
def test_question_probabilities_and_stop_value_match_brute_force(tmp_path: Path, overrides) -> None:
    from easyq_tui.stopping import Cost

    config = SessionConfig(**{**SMALL, "pool_size": 24, **overrides})
    run = LoopSession.create(config, tmp_path / "s.json")
    for answer in ("A", "B"):
        run.answer(answer)
    q = run.next_question()
    w = run.samples[q.learner].w
    psi = q.features_a - q.features_b
    np.testing.assert_allclose(q.features_a, run.pool.features[q.i])
    np.testing.assert_allclose(q.features_b, run.pool.features[q.j])
    expected = _brute_probs(w, psi, config.delta.value, config.weak)
    assert list(q.probs) == (["A", "B", "equal"] if config.weak else ["A", "B"])
    np.testing.assert_allclose(list(q.probs.values()), expected, rtol=1e-9, atol=1e-12)
    assert abs(q.probs["A"] - q.probs["B"]) > 1e-3  # a swap of A and B would show
    assert q.info_gain == pytest.approx(_brute_information(w, psi, config.delta.value, config.weak),
                                        abs=1e-9)
    cost = Cost(config.cost, config.cost_kind)
    assert q.cost == pytest.approx(float(cost(psi[None, :])[0]), abs=1e-12)
    assert q.stop_value == pytest.approx(_brute_stop_value(run, q.learner, cost), abs=1e-9)
    assert q.worth_asking == (q.stop_value >= 0)
