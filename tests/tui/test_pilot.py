"""Whole sessions driven by key presses (Textual Pilot) on the real engine and a tiny pool."""

from __future__ import annotations

import threading

import pytest

from easyq_tui.engine import LoopSession
from easyq_tui.tui.app import make_app
from easyq_tui.tui.messages import AnswerGiven
from easyq_tui.tui.screens.finish import FinishScreen
from easyq_tui.tui.screens.help import HelpScreen
from easyq_tui.tui.screens.question import (
    STOP_REASON_ALL_ASKED,
    STOP_REASON_PERSON,
    QuestionScreen,
)
from easyq_tui.tui.screens.replay import NO_ANSWERS, ReplayScreen
from easyq_tui.tui.widgets.stopping import stopping_text
from easyq_tui.viewer import Viewer
from tests.tui.helpers import footer_keys, save_threads, screen_text, settle, text_of, until

SIZE = (100, 30)


def saved_answers(session: LoopSession) -> list[str]:
    """The answers in the session file on disk (not the object in memory)."""
    from easyq_tui import session as store

    return [q.answer.word for q in store.load(session.path).queries]


async def answer(pilot, *keys: str) -> None:
    """Press each key once the screen has settled (keys pressed while busy are not taken)."""
    for key in keys:
        await pilot.press(key)
        await settle(pilot)


def toasts(pilot) -> str:
    """The text of the notifications on screen, in one line."""
    lines = screen_text(pilot).split("\n")
    shown = [line[toast.region.x : toast.region.right].strip(" ▌")
             for toast in pilot.app.screen.query("Toast")
             for line in lines[toast.region.y : toast.region.bottom]]
    return " ".join(" ".join(shown).split())


def shown_pair(pilot) -> tuple[int, int]:
    """Pool indices of the question on screen."""
    question = pilot.app.screen.question
    return question.i, question.j


async def test_weak_session_answers_undo_and_finish(new_session) -> None:
    session = new_session()
    threads = save_threads(session)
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
    # 4 answers, the undo and finishing, each saved in a worker, never on the event loop.
    assert len(threads) == 6 and "MainThread" not in threads, threads
    reopened = LoopSession.open(session.path)
    assert reopened.finished and reopened.stop_reason == STOP_REASON_PERSON


async def test_strict_session_refuses_about_equal(new_session) -> None:
    session = new_session(query_type="strict")
    app = make_app(session)
    async with app.run_test(size=SIZE, notifications=True) as pilot:
        await settle(pilot)
        keys = footer_keys(pilot)
        assert "About equal" not in keys and keys["A"] and keys["B"]
        for key in ("equals_sign", "0"):
            await pilot.press(key)
            await settle(pilot)
            # Not silently ignored: the screen says why the key did nothing.
            assert "About Equal is not offered in strict questions" in toasts(pilot)
            app.clear_notifications()
            await pilot.pause()
        assert saved_answers(session) == []
        await answer(pilot, "2", "1")
        await settle(pilot)
        assert saved_answers(session) == ["B", "A"]
        assert "About equal" not in text_of(pilot, "#prediction")


async def test_other_keys_and_keys_while_busy_are_ignored(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        for key in ("z", "3", "a", "enter", "space", "9"):
            await pilot.press(key)
        await settle(pilot)
        assert saved_answers(session) == []
        assert isinstance(app.screen, QuestionScreen)
        # While a question is being computed, answer keys are not taken, and the screen says so.
        app.screen._set_busy("Choosing the next question…")
        for key, shown in (("1", "1"), ("2", "2"), ("equals_sign", "="), ("u", "u"), ("s", "s")):
            await pilot.press(key)
            await settle(pilot)
            stopping = text_of(pilot, "#stopping")
            assert "Choosing the next question" in stopping
            assert f"your key {shown} was not taken" in stopping, stopping
        assert saved_answers(session) == [] and isinstance(app.screen, QuestionScreen)


async def test_quit_saves_and_resume_asks_the_same_question(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await answer(pilot, "1", "2")
        await settle(pilot)
        on_screen = shown_pair(pilot)
        await pilot.press("q")
        await pilot.pause()
    assert app.return_code == 0
    resumed = LoopSession.open(session.path)
    assert [r.answer.word for r in resumed.records] == ["A", "B"]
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
        await answer(pilot, "2", "s")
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
        await answer(pilot, "1", "2")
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
        await answer(pilot, "1", "equals_sign", "2")
        await settle(pilot)
    before = session.path.read_bytes()
    replayed = LoopSession.open(session.path, read_only=True)
    app = make_app(replayed, replay=True)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, ReplayScreen)
        assert "Answer: A" in text_of(pilot, "#prediction")
        assert "dots: the cost" in text_of(pilot, "#history")  # as on the question screen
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
        assert "dots: the cost" in text_of(pilot, "#history")  # the plot's dotted line, named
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


async def test_a_failed_save_says_the_answer_was_not_recorded(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        first = shown_pair(pilot)
        # A real failing save: the session file's path is now a folder, so the atomic
        # replace of the file fails (chmod would not stop root).
        session.path.unlink()
        session.path.mkdir()
        await pilot.press("2")
        await settle(pilot)
        shown = text_of(pilot, "#stopping") + app.screen.query_one("#question-panel").border_subtitle
        assert "NOT saved" in shown and "not recorded" in shown, shown
        assert "Recorded" not in shown and "Saved B" not in shown and "Choosing" not in shown
        assert "0 saved" in text_of(pilot, "#status")
        assert session.records == [] and shown_pair(pilot) == first
        # Once the folder is gone again, the same question takes the answer.
        session.path.rmdir()
        await pilot.press("2")
        await settle(pilot)
        assert saved_answers(session) == ["B"] and app.screen.question.number == 2
        assert "NOT saved" not in text_of(pilot, "#stopping")


@pytest.mark.parametrize("margin", [0.003, -0.003, 0.0004, -0.0004, 1e-9, -1e-9, 0.0, 0.004999])
def test_the_stopping_margin_has_no_signed_zero_and_its_sign_is_the_verdict(margin) -> None:
    worth = margin >= 0  # Theorem 3 (engine): worth asking iff r* >= 0
    text = stopping_text(0.2, 0.1, margin, worth).plain
    assert text.startswith("Worth asking" if worth else "No longer worth asking")
    number = text.split("gains ")[1].split(" bits")[0]
    assert number not in ("+0.00", "-0.00", "−0.00"), text
    if margin > 0:
        assert number.startswith("+"), text
    elif margin < 0:
        assert number.startswith("-"), text
    else:
        assert number == "0.00", text


async def test_replay_has_its_own_help(new_session) -> None:
    session = new_session()
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("1")
        await settle(pilot)
    app = make_app(LoopSession.open(session.path, read_only=True), replay=True)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("question_mark")
        await pilot.pause()
        assert isinstance(app.screen, HelpScreen)
        shown = text_of(pilot, "#help-text")
        assert "Replay" in shown and "previous / next" in shown and "read-only" in shown
        assert "A is better" not in shown and "undo" not in shown  # the run mode's keys


async def test_replaying_a_session_without_answers_says_so(new_session) -> None:
    session = new_session()
    app = make_app(LoopSession.open(session.path, read_only=True), replay=True)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, ReplayScreen)
        shown = screen_text(pilot)
        assert NO_ANSWERS in shown and "no answers yet" in text_of(pilot, "#status")
        assert NO_ANSWERS in screen.query_one("#question-panel").border_title
        # No empty boxes: the feature table and the belief/history panels are not drawn.
        for selector in ("#features", "#lower"):
            assert not screen.query_one(selector).display, selector
        await pilot.press("right", "end")  # nothing to step to; no error
        await settle(pilot)
        assert app.screen is screen and NO_ANSWERS in screen_text(pilot)


@pytest.mark.parametrize("host", ["0.0.0.0", "127.0.0.1"])
async def test_the_header_warns_when_the_viewer_is_visible_on_the_network(new_session, host) -> None:
    session = new_session()
    viewer = Viewer(session.scene, host=host, port=0)
    app = make_app(session, viewer=viewer)
    async with app.run_test(size=(160, 40)) as pilot:  # wide: the whole URL fits the status
        await settle(pilot)
        for _ in range(400):
            if app.viewer_url is not None:
                break
            await pilot.pause(0.025)
        assert app.viewer_url == viewer.url  # the URL exactly as the viewer gives it
        await pilot.pause()
        assert viewer.url in text_of(pilot, "#status")
        warning = app.screen.query_one("#network")
        if host == "0.0.0.0":
            assert warning.display
            shown = text_of(pilot, "#network")
            assert "Visible on the network" in shown and f"0.0.0.0:{viewer.port}" in shown
            await pilot.press("1")  # it stays on the next question
            await settle(pilot)
            assert app.screen.query_one("#network").display
            assert "Visible on the network" in text_of(pilot, "#network")
        else:
            assert not warning.display


async def test_quit_does_not_wait_for_a_long_search(sessions_dir) -> None:
    from easyq_tui.engine import SessionConfig

    # 8000 trajectories: the first question is a search over 32 million pairs, seconds here
    # even with the float32 kernel on a quiet machine (q is pressed within ~0.1 s of its start).
    session = LoopSession.create(SessionConfig(scene="lds", pool_size=8000, seed=0),
                                 sessions_dir / "big.json")
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        for _ in range(500):  # the search starts once the pool is loaded: ~0.1 s, more on a busy machine
            if any(t.name == "easyq-search" for t in threading.enumerate()):
                break
            await pilot.pause(0.01)
        await pilot.press("q")
        await pilot.pause()
    # The app has exited while the search is still running: q did not wait for it.
    assert app.return_code == 0
    assert any(t.name == "easyq-search" and t.is_alive() for t in threading.enumerate())
    assert session._question is None  # no question was ever shown or asked


@pytest.mark.parametrize("compiled", [False, True])
async def test_a_first_search_that_compiles_says_so(new_session, monkeypatch, compiled) -> None:
    # Whether numba's cache holds the kernels is the machine's state: set it both ways here
    # (tests/unit/test_best_pair.py checks `search_compiled` itself on an empty cache).
    from easyq_tui import acquisition

    monkeypatch.setattr(acquisition, "search_compiled", lambda weak: compiled)
    session = new_session()
    release = threading.Event()
    search = session.next_question

    def held():  # the real search, once the screen has been read
        release.wait(30)
        return search()

    monkeypatch.setattr(session, "next_question", held)
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        for _ in range(10 if compiled else 60):  # (no note: 0.5 s is time enough to show one)
            await pilot.pause(0.05)
            if "compiles the search" in text_of(pilot, "#stopping"):
                break
        stopping = text_of(pilot, "#stopping")
        assert "Choosing the first question" in stopping
        assert ("the first run on this machine compiles the search" in stopping) != compiled
        release.set()
        await settle(pilot)
        assert app.screen.question is not None
        assert "compiles the search" not in text_of(pilot, "#stopping")


async def test_a_ready_next_question_draws_no_busy_line_and_a_slow_one_does(new_session,
                                                                            monkeypatch) -> None:
    # A busy line drawn for the few ms an answer takes when its next question is ready (the
    # lookahead's) cost a whole extra frame of latency: it waits BUSY_AFTER before it is drawn.
    import time

    session = new_session()
    session.lookahead = True
    drawn: list[str] = []
    real = QuestionScreen._stopping_line

    def spy(self, text, *, failed=False):  # noqa: ANN001, ANN202
        drawn.append(str(text))
        real(self, text, failed=failed)

    monkeypatch.setattr(QuestionScreen, "_stopping_line", spy)
    app = make_app(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.pause(0.4)  # the lookahead starts 0.2 s after the question is drawn
        assert session.wait_for_lookahead()
        drawn.clear()
        await answer(pilot, "1")
        assert app.screen.question.number == 2 and saved_answers(session) == ["A"]
        assert not any("Saving" in t or "Choosing" in t for t in drawn), drawn
        original = session.answer

        def slow(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            time.sleep(0.6)
            return original(*args, **kwargs)

        monkeypatch.setattr(session, "answer", slow)
        await pilot.press("2")
        assert await until(pilot, lambda: "Saving your answer B" in text_of(pilot, "#stopping"))
        await settle(pilot)
        assert app.screen.question.number == 3 and saved_answers(session) == ["A", "B"]
        # A slow next question: the header counts the saved answer at once, and shows no
        # numbers of the question just answered.
        monkeypatch.setattr(session, "answer", original)
        await pilot.pause(0.4)
        session.wait_for_lookahead()
        choose = session.next_question

        def slow_question(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            time.sleep(1.0)
            return choose(*args, **kwargs)

        monkeypatch.setattr(type(session), "question_ready", property(lambda self: False))
        monkeypatch.setattr(session, "next_question", slow_question)
        await pilot.press("1")
        assert await until(pilot, lambda: "choosing" in text_of(pilot, "#progress"))
        assert saved_answers(session) == ["A", "B", "A"]
        assert text_of(pilot, "#progress").strip() == "3 answered · choosing the next question…"
        await settle(pilot)
        assert app.screen.question.number == 4
        assert text_of(pilot, "#progress").strip().startswith("3 answered · best question ")


async def test_an_answer_whose_next_question_is_ready_comes_with_it(new_session) -> None:
    # The lookahead's next question and the saved answer come in one message (one frame);
    # a next question still to compute follows the answer's own message, as before.
    from easyq_tui.tui.messages import AnswerRecorded, QuestionReady

    for ready in (True, False):
        session = new_session()
        session.lookahead = ready
        messages: list[object] = []
        app = make_app(session)
        async with app.run_test(size=SIZE, message_hook=messages.append) as pilot:
            await settle(pilot)
            await pilot.pause(0.4)  # the lookahead starts 0.2 s after the question is drawn
            assert session.wait_for_lookahead() is ready
            messages.clear()
            await answer(pilot, "1")
            screen = app.screen
            assert screen.question.number == 2 and saved_answers(session) == ["A"]
            distinct = {id(m): m for m in messages}.values()  # a message bubbles: seen twice
            recorded = [m for m in distinct if isinstance(m, AnswerRecorded)]
            shown = [m for m in distinct if isinstance(m, QuestionReady)]
            assert len(shown) == 1 and shown[0].question.number == 2
            if ready:
                assert not recorded and shown[0].saved is session.records[0]
            else:
                assert len(recorded) == 1 and shown[0].saved is None
            assert screen.saving is None  # the save was taken as done either way
            assert screen.query_one("#belief").border_subtitle == "after 1 answer"
            assert "Saving" not in text_of(pilot, "#stopping")
