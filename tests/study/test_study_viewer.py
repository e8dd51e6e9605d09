"""The study with the real 3D viewer: the pair is shown and a browser click answers A or B."""

from __future__ import annotations

from pathlib import Path

import pytest

from easyq_tui import session as store
from easyq_tui.commands.study import open_or_create
from easyq_tui.tui.screens.final import DoneScreen, FinalScreen
from easyq_tui.tui.screens.study_question import StudyQuestionScreen
from easyq_tui.viewer import Viewer
from tests.study.test_study_app import SIZE, _app, _args, _until
from tests.viewer.fake_client import FakeClient

pytestmark = pytest.mark.slow


async def test_browser_buttons_answer_and_the_final_pair_is_shown(tmp_path: Path) -> None:
    path = tmp_path / "v.json"
    session = open_or_create(_args(path, participant="V1", questions=2, no_ranking=True))
    viewer = Viewer(session.scene, port=0)
    viewer.start()
    client = FakeClient(viewer.url)
    try:
        app = _app(session, viewer=viewer, ranking=False)
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: isinstance(app.screen, StudyQuestionScreen)
                         and app.screen.phase == "answer", "question 1")
            # The app shows it in the viewer from the viewer's own thread, just after the terminal.
            await _until(pilot, lambda: viewer.gui["B"].visible
                         and "Question 1 of 2" in viewer.gui["title"].content, "question 1 shown")
            client.click(viewer.gui["B"]._impl.uuid)
            await _until(pilot, lambda: app.screen.phase == "easy", "the items after a click")
            # The items are answered in the terminal; the browser buttons are hidden meanwhile.
            await _until(pilot, lambda: not viewer.gui["A"].visible and not viewer.gui["B"].visible
                         and "in the terminal" in viewer.gui["status"].content, "the buttons off")
            await pilot.press("5", "y")
            await _until(pilot, lambda: app.screen.phase == "answer", "question 2")
            await _until(pilot, lambda: "Question 2 of 2" in viewer.gui["title"].content,
                         "question 2 shown")
            await pilot.press("1", "3", "n")
            await _until(pilot, lambda: isinstance(app.screen, FinalScreen) and app.screen.ready,
                         "the final pair")
            await _until(pilot, lambda: "Final" in viewer.gui["title"].content
                         and not viewer.gui["A"].visible, "the final pair shown")
            await pilot.press("7")
            await _until(pilot, lambda: isinstance(app.screen, DoneScreen), "the end")
    finally:
        client.close()
        viewer.stop()
    saved = store.load(path)
    assert [q.answer for q in saved.queries] == ["B", "A"]
    assert saved.meta["study"]["final"]["rating"] == 7
