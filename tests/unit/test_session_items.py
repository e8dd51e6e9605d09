"""The study's data in a session file is typed: a bad value is refused in one line, never saved."""

from __future__ import annotations

import json
import shutil
import zlib
from pathlib import Path

import pytest

from easyq_tui import cli, study
from easyq_tui import session as store
from easyq_tui.engine import LoopSession
from easyq_tui.errors import EasyqError, SessionError
from easyq_tui.session import items

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
STUDY = "session-v2-study.json"


def _with_line(path: Path, match: str, edit) -> None:
    """Edit the last line holding `match` as JSON and give it a valid checksum again."""
    lines = path.read_bytes().split(b"\n")
    k = max(i for i, line in enumerate(lines) if match.encode() in line)
    doc = json.loads(lines[k])
    del doc["crc"]
    edit(doc)
    body = json.dumps(doc, separators=(",", ":")).encode()[:-1]
    lines[k] = body + b',"crc":"%08x"}' % zlib.crc32(body)
    path.write_bytes(b"\n".join(lines))


def _final(doc: dict) -> dict:
    return doc["items"]["study"]["final"]


@pytest.mark.parametrize(("match", "edit", "message"), [
    ('"event":"meta"', lambda d: _final(d).update(rating=9), "Expected `int` <= 7"),
    ('"event":"meta"', lambda d: _final(d)["sides"].update(B="information"), "each method once"),
    ('"event":"meta"', lambda d: d["items"]["study"].update(participant=7), "Expected `str`"),
    ('"event":"meta"', lambda d: d["items"]["study"].update(questoins=4), "unknown field"),
    ('"event":"extra"', lambda d: d["items"].update(easy="5"), "question 4"),
    ('"event":"extra"', lambda d: d["items"].update(distinguish=1), "Expected `bool"),
])
def test_a_bad_study_file_is_refused_in_one_line(tmp_path: Path, capsys, match, edit,
                                                 message: str) -> None:
    path = tmp_path / STUDY
    shutil.copyfile(FIXTURES / STUDY, path)
    _with_line(path, match, edit)
    before = path.read_bytes()
    assert cli.main(["study", "--session", str(path), "--no-viewer"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert str(path) in err and message in err, err
    assert path.read_bytes() == before


def test_study_data_that_could_not_be_read_back_is_never_saved(tmp_path: Path) -> None:
    path = tmp_path / STUDY
    shutil.copyfile(FIXTURES / STUDY, path)
    session = LoopSession.open(path)
    before = path.read_bytes()
    for bad in (dict(questions="4"), dict(seed=-1), dict(final={"rating": 5}),
                dict(feature_ranking=[0.5]), dict(participant="")):
        with pytest.raises(EasyqError, match="could not be read back"):
            study.update_meta(session, **bad)
    assert path.read_bytes() == before
    # a skipped ranking (None) stays apart from one never asked (absent)
    study.update_meta(session, feature_ranking=None)
    assert study.study_meta(LoopSession.open(path, read_only=True))["feature_ranking"] is None
    session.close()


def test_bad_items_are_refused_before_the_pool_is_built(tmp_path: Path) -> None:
    path = tmp_path / STUDY
    shutil.copyfile(FIXTURES / STUDY, path)
    _with_line(path, '"event":"extra"', lambda d: d["items"].update(easy=0))
    built = []
    with pytest.raises(SessionError, match=r"question 4\): Expected `int` >= 1 - at `\$.easy`"):
        LoopSession.open(path, read_only=True, before_pool=built.append)
    assert built == []
    record = store.load(path)  # the session itself is sound: `easyq analyze` words its own
    assert items.read_items(record.queries[0].extra, 1).easy == 3
