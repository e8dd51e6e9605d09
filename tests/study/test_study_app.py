"""The study screens end to end (Textual Pilot, real engine on a tiny LDS pool) and resume."""

from __future__ import annotations

import argparse
import html
import re
import time
from collections import Counter
from pathlib import Path

import pytest

from easyq_tui import session as store
from easyq_tui import study
from easyq_tui.cli import main
from easyq_tui.commands.study import open_or_create
from easyq_tui.engine import LoopSession
from easyq_tui.errors import EasyqError
from easyq_tui.tui.app import EasyqApp, make_study_app
from easyq_tui.tui.screens.final import DoneScreen, FinalScreen
from easyq_tui.tui.screens.ranking import RankingScreen
from easyq_tui.tui.screens.study_question import StudyQuestionScreen
from tests.tui.helpers import save_threads

pytestmark = pytest.mark.slow
SIZE = (110, 36)
WORDS_THAT_TELL = ("volume", "information", "removal", "gain", "bits")


def _args(path: Path, **over) -> argparse.Namespace:
    values = dict(scene="lds", participant="P01", questions=4, session=str(path), no_viewer=True,
                  port=0, no_ranking=False, pool=30, samples=40, final_budget=40)
    values.update(over)
    return argparse.Namespace(**values)


def _app(session: LoopSession, **kw) -> EasyqApp:
    return make_study_app(session, debounce=0.0, final_evaluations=40, **kw)


async def _until(pilot, condition, what: str, patience: float = 120.0) -> None:
    """Let the app run until `condition()` holds; a stuck app fails the test after `patience` s.

    The bound is generous (a loaded 2-core machine): this checks progress, not speed.
    """
    deadline = time.monotonic() + patience
    while time.monotonic() < deadline:
        assert not pilot.app.errors, pilot.app.errors
        if condition():
            return
        await pilot.pause(0.02)
    screen = pilot.app.screen
    raise AssertionError(f"never reached: {what}; screen {screen!r}, "
                         f"phase {getattr(screen, 'phase', None)}, "
                         f"{len(pilot.app.session.records)} answers saved")


def _screen_text(app: EasyqApp) -> str:
    """What the terminal shows, as lower-case plain text (from Textual's SVG screenshot)."""
    svg = app.export_screenshot()
    body = svg[svg.index("<g class=\"terminal-"):] if "<g class=\"terminal-" in svg else svg
    text = html.unescape(re.sub(r"<[^>]+>", "", body)).replace("\xa0", " ")
    return re.sub(r"[ \t]+", " ", text).lower()


async def _answer_question(pilot, app: EasyqApp, answer: str, easy: str, tell: str,
                           seen: list[str]) -> None:
    await _until(pilot, lambda: isinstance(app.screen, StudyQuestionScreen)
                 and app.screen.phase == "answer", "a question on screen")
    seen.append(_screen_text(app))
    await pilot.press(answer)
    await _until(pilot, lambda: app.screen.phase == "easy", "the easiness item")
    seen.append(_screen_text(app))
    await pilot.press(easy)
    assert app.screen.phase == "distinguish"
    seen.append(_screen_text(app))
    await pilot.press(tell)


async def test_a_whole_study_end_to_end(tmp_path: Path, capsys) -> None:
    path = tmp_path / "p01.json"
    session = open_or_create(_args(path))
    schedule = session.config.schedule
    assert Counter(schedule) == {"volume": 2, "information": 2}
    threads = save_threads(session)
    app = _app(session)
    seen: list[str] = []
    answers = [("1", "6", "y"), ("2", "2", "n"), ("1", "7", "y"), ("2", "3", "n")]
    async with app.run_test(size=SIZE) as pilot:
        await _until(pilot, lambda: isinstance(app.screen, RankingScreen), "the ranking")
        await pilot.press("enter")  # refused: nothing ranked yet
        assert isinstance(app.screen, RankingScreen)
        for key in ("3", "1", "6", "2", "5", "4"):
            await pilot.press(key)
        await pilot.press("backspace", "4", "enter")
        for answer in answers:
            await _answer_question(pilot, app, *answer, seen)
        await _until(pilot, lambda: isinstance(app.screen, FinalScreen) and app.screen.ready,
                     "the final pair")
        final_text = _screen_text(app)
        await pilot.press("6")
        await _until(pilot, lambda: isinstance(app.screen, DoneScreen), "the end")
        assert "thank you" in _screen_text(app)
    assert app.steps == ["ranking", "question", "final", "done"]
    # Ranking, 4 answers, 4 × items, the final pair, the rating, finishing: all in workers.
    assert len(threads) >= 12 and "MainThread" not in threads, threads
    # Blind: no screen the participant saw says which method asked.
    for text in [*seen, final_text]:
        for word in WORDS_THAT_TELL:
            assert word not in text, word
    assert study.EASY_ITEM.lower()[:40] in seen[1]
    assert study.DISTINGUISH_ITEM.lower()[:40] in seen[2]
    assert "trajectory a better aligns" in final_text

    record = store.load(path)
    doc = record.to_json()
    assert [q.method for q in record.queries] == list(schedule)
    assert [q.learner for q in record.queries] == list(schedule)
    assert [(q.answer, q.extra["easy"], q.extra["distinguish"]) for q in record.queries] == [
        ("A", 6, True), ("B", 2, False), ("A", 7, True), ("B", 3, False)]
    assert all(q.seconds >= 0 and q.extra["items_seconds"] >= 0 for q in record.queries)
    meta = doc["meta"]["study"]
    assert meta["participant"] == "P01" and meta["feature_ranking"] == [2, 0, 5, 1, 4, 3]
    final = meta["final"]
    assert set(final["sides"].values()) == {"volume", "information"}
    assert final["rating"] == 6
    assert final["prefers_information"] == (6 if final["sides"]["A"] == "information" else 2)
    for method, traj in final["trajectories"].items():
        assert traj["method"] == method and traj["reward"] >= traj["pool_reward"]
    assert doc["finished"]["reason"] == "study complete"

    # The lab's analysis reads it back.
    assert main(["analyze", str(path), "--out", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr().out
    assert "lds" in out and "1 participant (1 finished)" in out
    assert (tmp_path / "figs" / "fig6.png").stat().st_size > 5000


async def test_resume_mid_study_continues_at_the_items(tmp_path: Path) -> None:
    path = tmp_path / "p02.json"
    session = open_or_create(_args(path, participant="P02", no_ranking=True))
    app = _app(session, ranking=False)
    seen: list[str] = []
    async with app.run_test(size=SIZE) as pilot:
        await _answer_question(pilot, app, "1", "5", "y", seen)
        await _until(pilot, lambda: app.screen.phase == "answer", "question 2")
        await pilot.press("2")  # answered, but the participant leaves before the items
        await _until(pilot, lambda: app.screen.phase == "easy", "the items of question 2")
        await pilot.press("q")
    saved = store.load(path)
    assert len(saved.queries) == 2 and "easy" not in saved.queries[1].extra

    again = LoopSession.open(path)
    assert study.next_step(again, ranking=False).kind == "items"
    with pytest.raises(EasyqError, match="belongs to participant"):
        open_or_create(_args(path, participant="someone else"))
    app = _app(open_or_create(_args(path, participant=None)), ranking=False)
    async with app.run_test(size=SIZE) as pilot:
        await _until(pilot, lambda: isinstance(app.screen, StudyQuestionScreen)
                     and app.screen.phase == "easy", "the pending items")
        assert "question 2 of 4" in _screen_text(app)
        await pilot.press("4", "n")
        await _answer_question(pilot, app, "1", "6", "y", seen)
        await _answer_question(pilot, app, "1", "6", "y", seen)
        await _until(pilot, lambda: isinstance(app.screen, FinalScreen) and app.screen.ready,
                     "the final pair")
        sides = study.study_meta(app.session)["final"]["sides"]
        await pilot.press("q")  # leave at the final question
    saved = store.load(path)
    assert [q.extra.get("easy") for q in saved.queries] == [5, 4, 6, 6]
    assert [q.method for q in saved.queries] == list(saved.config["schedule"])
    resumed = LoopSession.open(path)
    assert study.next_step(resumed, ranking=False).kind == "final"
    app = _app(resumed, ranking=False)
    async with app.run_test(size=SIZE) as pilot:
        await _until(pilot, lambda: isinstance(app.screen, FinalScreen) and app.screen.ready,
                     "the final pair again")
        # The same pair on the same sides: the optimisation is not redone.
        assert study.study_meta(app.session)["final"]["sides"] == sides
        await pilot.press("2")
        await _until(pilot, lambda: isinstance(app.screen, DoneScreen), "the end")
    final = study.study_meta(LoopSession.open(path))["final"]
    assert final["rating"] == 2 and final["prefers_information"] == study.prefers_information(
        2, sides["A"])


def test_study_arguments_are_checked(tmp_path: Path) -> None:
    with pytest.raises(EasyqError, match="--participant"):
        open_or_create(_args(tmp_path / "a.json", participant=None))
    with pytest.raises(EasyqError, match="even"):
        open_or_create(_args(tmp_path / "b.json", questions=5))
    with pytest.raises(EasyqError, match="unknown scene"):
        open_or_create(_args(tmp_path / "c.json", scene="moon"))
    assert not any(tmp_path.iterdir())
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(EasyqError, match="bad.json"):
        open_or_create(_args(bad))
    assert bad.read_text() == "{not json"


async def test_undo_debounce_and_a_scene_without_the_final_pair(tmp_path: Path, monkeypatch,
                                                                capsys) -> None:
    # As for Fetch (57 controls): no final optimisation, the study ends after the questions.
    monkeypatch.setattr(study, "MAX_FINAL_CONTROLS", 5)
    path = tmp_path / "p03.json"
    session = open_or_create(_args(path, participant="P03", questions=2, no_ranking=True))
    assert not study.final_is_tractable(session.scene)
    app = _app(session, ranking=False)
    async with app.run_test(size=SIZE) as pilot:
        await _until(pilot, lambda: isinstance(app.screen, StudyQuestionScreen)
                     and app.screen.phase == "answer", "question 1")
        first = app.screen.question
        await pilot.press("1")
        await _until(pilot, lambda: app.screen.phase == "easy", "the items")
        # Keys right after a new prompt are ignored (a double press must not answer it).
        app.debounce = 1000.0
        await pilot.press("7")
        assert app.screen.phase == "easy"
        app.debounce = 0.0
        await pilot.press("u")  # take the answer back: the same question returns
        await _until(pilot, lambda: app.screen.phase == "answer", "question 1 again")
        assert (app.screen.question.i, app.screen.question.j) == (first.i, first.j)
        assert not store.load(path).queries
        await _answer_question(pilot, app, "2", "1", "y", [])
        await _answer_question(pilot, app, "1", "4", "n", [])
        await _until(pilot, lambda: isinstance(app.screen, DoneScreen), "the end")
    assert app.steps == ["question", "final", "done"]
    saved = store.load(path)
    assert [(q.answer, q.extra["easy"]) for q in saved.queries] == [("B", 1), ("A", 4)]
    final = saved.meta["study"]["final"]
    assert "not tractable" in final["skipped"] and final["rating"] is None
    assert saved.finished["reason"] == "study complete"
    assert main(["analyze", str(path), "--out", str(tmp_path / "figs")]) == 0
    assert "n = 0" in capsys.readouterr().out
