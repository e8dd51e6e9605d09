"""The app drives the real viewer: a click in a (pure-Python) browser answers the question."""

from __future__ import annotations

import asyncio

from easyq_tui.tui.app import make_app
from easyq_tui.tui.screens.finish import FinishScreen
from easyq_tui.viewer import Viewer
from tests.tui.helpers import settle, text_of
from tests.viewer.fake_client import FakeClient


async def until(pilot, condition, what: str, tries: int = 400) -> None:
    for _ in range(tries):
        if condition():
            return
        await pilot.pause(0.025)
    raise AssertionError(f"never happened: {what}")


async def test_browser_click_answers_and_finish_shows_the_best(new_session) -> None:
    session = new_session()
    viewer = Viewer(session.scene, port=0)
    app = make_app(session, viewer=viewer)
    async with app.run_test(size=(100, 30)) as pilot:
        await settle(pilot)
        await until(pilot, lambda: app.viewer_url is not None, "the viewer started")
        assert app.viewer_url == viewer.url and f":{viewer.port}" in text_of(pilot, "#status")
        client = await asyncio.to_thread(FakeClient, viewer.url)
        try:
            await asyncio.to_thread(
                client.wait_for, lambda m: any(x["type"] == "GuiButtonMessage" for x in m))
            await settle(pilot)
            # The question's chances and main feature reach the browser panel too.
            await until(pilot, lambda: viewer.gui["chance"].visible, "the chances in the viewer")
            assert "▶" in viewer.gui["features"].content
            await asyncio.to_thread(client.click, viewer.gui["B"]._impl.uuid)
            await until(pilot, lambda: len(session.records) == 1, "the click was recorded")
            await settle(pilot)
            assert session.records[0].answer == "B"
            assert app.screen.question.number == 2
            await pilot.press("r")  # replay in the viewer: no error, nothing answered
            await pilot.press("s")
            await settle(pilot)
            assert isinstance(app.screen, FinishScreen)
            assert "3D view" in text_of(pilot, "#best")
        finally:
            await asyncio.to_thread(client.close)
    assert [r.answer for r in session.records] == ["B"]


async def test_a_viewer_that_cannot_start_leaves_the_terminal_working(new_session) -> None:
    from easyq_tui.tui.messages import ViewerFailed

    session = new_session()
    viewer = Viewer(session.scene, host="192.0.2.1", port=0)  # TEST-NET: not this machine's
    failures: list[ViewerFailed] = []
    app = make_app(session, viewer=viewer)
    async with app.run_test(size=(100, 30), message_hook=lambda m: isinstance(m, ViewerFailed)
                            and failures.append(m)) as pilot:
        await settle(pilot)
        await until(pilot, lambda: not app.has_viewer, "the viewer dropped")
        assert failures and failures[0].fatal and "192.0.2.1" in failures[0].error
        assert app.viewer_url is None and "no 3D view" in text_of(pilot, "#status")
        await pilot.press("2")
        await settle(pilot)
        assert [r.answer for r in session.records] == ["B"]
        await pilot.press("r", "s")  # replay says there is no viewer; finishing works
        await settle(pilot)
        assert isinstance(app.screen, FinishScreen)
        assert "3D view" not in text_of(pilot, "#best")  # it does not claim to play it
