"""Whole sessions driven by key presses (Textual Pilot) on the real engine and a tiny pool."""

from __future__ import annotations

from easyq_tui.engine import LoopSession
from easyq_tui.tui.app import make_app
from easyq_tui.tui.messages import AnswerGiven
from easyq_tui.tui.screens.finish import FinishScreen
from easyq_tui.tui.screens.question import (
    STOP_REASON_ALL_ASKED,
    STOP_REASON_PERSON,
    QuestionScreen,
)
from easyq_tui.tui.screens.replay import ReplayScreen
from tests.tui.helpers import footer_keys, settle, text_of

SIZE = (100, 30)


def saved_answers(session: LoopSession) -> list[str]:
    """The answers in the session file on disk (not the object in memory)."""
    from easyq_tui import session as store

    return [q.answer for q in store.load(session.path).queries]


def shown_pair(pilot) -> tuple[int, int]:
    """Pool indices of the question on screen."""
    question = pilot.app.screen.question
    return question.i, question.j


async def test_weak_session_answers_undo_and_finish(new_session) -> None:
    session = new_session()
    messages: list[object] = []
    app = make_app(session)
    async with app.run_test(size=SIZE, message_hook=messages.append) as pilot:
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, QuestionScreen)
        assert screen.question.number == 1
        assert "Question 1" in screen.query_one("#question-panel").border_title
        first = shown_pair(pilot)
        for key in ("1", "equals_sign", "2", "0"):
            await pilot.press(key)
            await settle(pilot)
        assert saved_answers(session) == ["A", "equal", "B", "equal"]
        # The hook sees a bubbling message once per node it reaches: count distinct messages.
        given = [m.answer for m in {id(m): m for m in messages if isinstance(m, AnswerGiven)}.values()]
        assert given == ["A", "equal", "B", "equal"]  # one message per key, none dropped
        assert session.records[0].pair == first
        assert screen.question.number == 5
        assert "after 4 answers" in screen.query_one("#belief").border_subtitle

        asked_fourth = session.records[-1].pair
        await pilot.press("u")
        await settle(pilot)
        assert saved_answers(session) == ["A", "equal", "B"]
        assert screen.question.number == 4
        assert shown_pair(pilot) == asked_fourth  # undo asks the same question again

        await pilot.press("s")
        await settle(pilot)
        assert isinstance(app.screen, FinishScreen)
        summary = text_of(pilot, "#finish-summary")
        assert "You answered 3 questions." in summary
        assert STOP_REASON_PERSON in summary
        assert "#" in text_of(pilot, "#best")  # the best trajectory of the pool
    reopened = LoopSession.open(session.path)
    assert reopened.finished and reopened.stop_reason == STOP_REASON_PERSON


async def test_strict_session_refuses_about_equal(new_session) -> None:
    session = new_session(query_type="strict")
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        keys = footer_keys(pilot)
        assert "About equal" not in keys and keys["A"] and keys["B"]
        for key in ("equals_sign", "0"):
            await pilot.press(key)
            await settle(pilot)
        assert saved_answers(session) == []
        await pilot.press("2", "1")
        await settle(pilot)
        assert saved_answers(session) == ["B", "A"]
        assert "About equal" not in text_of(pilot, "#prediction")


async def test_other_keys_and_keys_while_busy_are_ignored(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        for key in ("x", "3", "a", "enter", "space", "9"):
            await pilot.press(key)
        await settle(pilot)
        assert saved_answers(session) == []
        assert isinstance(app.screen, QuestionScreen)
        # While a question is being computed, answer keys do nothing.
        app.screen.busy = True
        await pilot.press("1", "2", "u", "s")
        await settle(pilot)
        assert saved_answers(session) == [] and isinstance(app.screen, QuestionScreen)


async def test_quit_saves_and_resume_asks_the_same_question(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("1", "2")
        await settle(pilot)
        on_screen = shown_pair(pilot)
        await pilot.press("q")
        await pilot.pause()
    assert app.return_code == 0
    resumed = LoopSession.open(session.path)
    assert [r.answer for r in resumed.records] == ["A", "B"]
    app = make_app(resumed)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert app.screen.question.number == 3
        assert shown_pair(pilot) == on_screen


async def test_ctrl_c_quits(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("1")
        await settle(pilot)
        await pilot.press("ctrl+c")
        await pilot.pause()
    assert app.return_code == 0
    assert saved_answers(session) == ["A"]


async def test_a_finished_session_resumes_on_the_finish_screen(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("2", "s")
        await settle(pilot)
    before = session.path.read_bytes()
    app = make_app(LoopSession.open(session.path))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert isinstance(app.screen, FinishScreen)
        assert "You answered 1 question." in text_of(pilot, "#finish-summary")
        await pilot.press("1", "2", "u")  # nothing to answer any more
        await settle(pilot)
    assert session.path.read_bytes() == before


async def test_the_last_question_of_a_capped_session_ends_on_the_finish_screen(new_session) -> None:
    session = new_session(max_questions=2)
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("1", "2")
        await settle(pilot)
        assert isinstance(app.screen, FinishScreen)
        assert STOP_REASON_ALL_ASKED in text_of(pilot, "#finish-summary")
    assert saved_answers(session) == ["A", "B"]
    resumed = LoopSession.open(session.path)
    assert resumed.next_question() is None
    app = make_app(resumed)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert isinstance(app.screen, FinishScreen)
        assert "You answered 2 questions." in text_of(pilot, "#finish-summary")


async def test_learned_delta_is_shown(new_session) -> None:
    session = new_session(delta="learn")
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("equals_sign")
        await settle(pilot)
        assert "δ ≈" in text_of(pilot, "#belief")


async def test_replay_steps_through_the_answers_read_only(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("1", "equals_sign", "2")
        await settle(pilot)
    before = session.path.read_bytes()
    replayed = LoopSession.open(session.path, read_only=True)
    app = make_app(replayed, replay=True)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, ReplayScreen)
        assert "Answer: A" in text_of(pilot, "#prediction")
        await pilot.press("right")
        assert "Answer: About equal" in text_of(pilot, "#prediction")
        await pilot.press("right", "right", "right")  # stops at the last answer
        assert screen.index == 2 and "Answer: B" in text_of(pilot, "#prediction")
        i, j = session.records[2].pair
        assert f"#{i}" in screen.query_one("#question-panel").border_title
        await pilot.press("left")
        assert screen.index == 1
        await pilot.press("1", "u", "s")  # answer keys do nothing in a replay
        await settle(pilot)
        assert "moved" in text_of(pilot, "#belief")
    assert session.path.read_bytes() == before


async def test_layout_survives_a_resize_down_to_80x24(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=(140, 45)) as pilot:
        await settle(pilot)
        await pilot.resize_terminal(80, 24)
        await settle(pilot)
        screen = app.screen
        for selector in ("#status", "#question-panel", "#belief", "#history", "#stopping", "Footer"):
            region = screen.query_one(selector).region
            assert region.width > 0 and region.height > 0, selector
            assert region.right <= 80 and region.bottom <= 24, selector
        table = text_of(pilot, "#features")
        for name in session.scene.feature_names:
            assert name in table  # every feature row is still on screen
        assert "Question 1" in screen.query_one("#question-panel").border_title
        assert footer_keys(pilot)["A"]


async def test_volume_and_random_sessions_ask_and_record(new_session) -> None:
    for method in ("volume", "random"):
        session = new_session(methods=(method,), query_type="strict")
        app = make_app(session)
        async with app.run_test(size=SIZE) as pilot:
            await settle(pilot)
            assert app.screen.question.method == method
            assert ("volume removal" if method == "volume" else "random") in text_of(pilot, "#status")
            await pilot.press("2")
            await settle(pilot)
            assert app.screen.question.number == 2
        assert saved_answers(session) == ["B"]
