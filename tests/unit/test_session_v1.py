"""Version-1 files written by easyq before the append-only format are read and resumed exactly.

The fixtures (tests/fixtures/README.md) were written by the code of commit 307ea3b.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from easyq_tui import session as store
from easyq_tui.engine import LoopSession

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


def _copy(name: str, tmp_path: Path) -> Path:
    path = tmp_path / name
    shutil.copyfile(FIXTURES / name, path)
    return path


def test_the_weak_fixture_reads_as_it_was_written(tmp_path: Path) -> None:
    path = _copy("session-v1-weak.json", tmp_path)
    doc = json.loads(path.read_text())
    assert doc["version"] == 1
    session = LoopSession.open(path, read_only=True)
    assert [q.answer for q in session.records] == ["A", "equal", "B", "B"]
    assert session.records[-1].extra == {"note": "fixture"}
    assert session.meta == {"made_by": "easyq 307ea3b (schema version 1)"}
    assert session.finished and session.stop_reason == "fixture"
    assert [q.pair for q in session.records] == [tuple(q["pair"]) for q in doc["queries"]]
    assert path.read_text() == (FIXTURES / "session-v1-weak.json").read_text()


@pytest.mark.parametrize(("name", "number", "pair"), [
    ("session-v1-learn.json", 4, (17, 39)),
    ("session-v1-study.json", 4, (3, 21)),
])
def test_a_v1_session_resumes_exactly_and_becomes_v2_at_its_next_save(
        tmp_path: Path, name: str, number: int, pair: tuple[int, int]) -> None:
    path = _copy(name, tmp_path)
    old = [q["answer"] for q in json.loads(path.read_text())["queries"]]
    session = LoopSession.open(path)
    question = session.next_question()
    assert (question.number, question.i, question.j) == (number, *pair)
    assert path.read_bytes() == (FIXTURES / name).read_bytes()  # opening writes nothing
    session.answer("A")
    session.close()
    assert json.loads(path.read_bytes().split(b"\n")[0])["version"] == store.VERSION
    again = LoopSession.open(path)
    assert [q.answer for q in again.records] == [*old, "A"]
    assert again.records[-1].pair == pair
