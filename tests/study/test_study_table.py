"""The study's feature table shows its rows on the first question and the final pair (issue 13.3).

Both are the first table drawn on a new screen; the table once kept its empty one-line height
there (only the header showed) until the terminal was resized.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pytest

from easyq_tui import session as store
from easyq_tui.commands.study import open_or_create
from easyq_tui.tui.app import make_study_app
from easyq_tui.tui.screens.final import FinalScreen
from easyq_tui.tui.screens.study_question import StudyQuestionScreen
from tests.tui.helpers import text_of


def _session(path: Path):
    args = argparse.Namespace(scene="lds", participant="P09", questions=2, session=str(path),
                              no_viewer=True, port=0, no_ranking=True, pool=400, samples=40,
                              final_budget=20)
    return open_or_create(args)


async def _until(pilot, condition, what: str, patience: float = 120.0,
                 errors: bool = False) -> None:
    deadline = time.monotonic() + patience
    while time.monotonic() < deadline:
        assert errors or not pilot.app.errors, pilot.app.errors
        if condition():
            return
        await pilot.pause(0.02)
    raise AssertionError(f"never reached: {what}")


def table_rows(pilot, names: tuple[str, ...]) -> list[str]:
    """The table's lines below its header that start with a feature's name (as drawn)."""
    lines = text_of(pilot, "#features").split("\n")
    assert lines and "feature" in lines[0], lines
    rows = [line for line in lines[1:] if line.strip()]
    for row, name in zip(rows, names, strict=False):
        assert row.strip().startswith(name[:5]), (row, name)
    return rows


@pytest.mark.parametrize("size", [(80, 24), (160, 50)])
async def test_the_table_has_its_rows_on_the_first_question_and_the_final_pair(
        tmp_path: Path, size: tuple[int, int]) -> None:
    session = _session(tmp_path / "p09.json")
    names = tuple(session.scene.feature_names)
    app = make_study_app(session, ranking=False, debounce=0.0, final_evaluations=20)
    async with app.run_test(size=size) as pilot:
        await _until(pilot, lambda: isinstance(app.screen, StudyQuestionScreen)
                     and app.screen.phase == "answer", "question 1")
        await pilot.pause()
        assert len(table_rows(pilot, names)) == len(names), text_of(pilot, "#features")
        for _ in range(2):
            await _until(pilot, lambda: isinstance(app.screen, StudyQuestionScreen)
                         and app.screen.phase == "answer", "a question")
            await pilot.press("1")
            await _until(pilot, lambda: app.screen.phase == "easy", "the items")
            await pilot.press("4", "y")
        await _until(pilot, lambda: isinstance(app.screen, FinalScreen) and app.screen.ready,
                     "the final pair")
        await pilot.pause()
        assert len(table_rows(pilot, names)) == len(names), text_of(pilot, "#features")
        # A rating key while the pair is still being prepared is not taken, and it says so.
        app.screen.preparing = True
        await pilot.press("5")
        assert "your key 5 was not taken" in text_of(pilot, "#items")
        assert app.session.meta["study"]["final"].get("rating") is None
        if size != (80, 24):
            return
        # A rating whose save fails is said NOT saved, and the pair can be rated again.
        app.screen.preparing = False
        session.path.unlink()
        session.path.mkdir()
        await pilot.press("6")
        await _until(pilot, lambda: bool(app.errors), "the failed save", errors=True)
        await _until(pilot, lambda: app.screen.ready, "the pair open again", errors=True)
        assert "NOT saved" in text_of(pilot, "#items")
        assert app.session.meta["study"]["final"].get("rating") is None
        session.path.rmdir()
        await pilot.press("3")
        await _until(pilot, lambda: app.session.finished, "the study finished", errors=True)
    assert store.load(session.path).meta["study"]["final"]["rating"] == 3


async def test_a_failed_save_and_a_key_while_busy_are_said_on_the_study_screen(
        tmp_path: Path) -> None:
    session = _session(tmp_path / "p10.json")
    app = make_study_app(session, ranking=False, debounce=0.0, final_evaluations=20)
    async with app.run_test(size=(100, 30)) as pilot:
        await _until(pilot, lambda: isinstance(app.screen, StudyQuestionScreen)
                     and app.screen.phase == "answer", "question 1")
        session.path.unlink()
        session.path.mkdir()  # the atomic replace of the file now fails (root ignores chmod)
        await pilot.press("1")
        await _until(pilot, lambda: bool(app.errors), "the failed save", errors=True)
        await _until(pilot, lambda: app.screen.phase == "answer", "the question open again",
                     errors=True)
        items = text_of(pilot, "#items")
        assert "NOT saved" in items and "not recorded" in items, items
        assert not session.records
        session.path.rmdir()
        app.screen._busy("Saved. Choosing the next question…")
        await pilot.press("3")
        assert "your key 3 was not taken" in text_of(pilot, "#items")
