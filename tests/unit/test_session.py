"""The session file: round trip, atomic save, strict load that never touches a bad file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from easyq_tui import session as store
from easyq_tui.errors import SessionError
from easyq_tui.session import PosteriorRecord, QueryRecord, SessionRecord


def _record(n_queries: int = 2) -> SessionRecord:
    prior = PosteriorRecord(w=[[0.1, 0.2], [-0.3, 0.4]])
    queries = [
        QueryRecord(
            number=k + 1, learner="information", method="information", pair=(k, k + 1),
            features_a=[1.0, 2.0], features_b=[0.5, -1.0], weak=True, info_gain=0.7,
            value=0.7, probs={"A": 0.4, "B": 0.3, "equal": 0.3}, cost=0.1, stop_value=0.6,
            answer=("A", "B", "equal")[k % 3], seconds=1.5, timestamp=store.now(),
            posterior=PosteriorRecord(w=[[0.2, 0.1], [0.0, 0.5]]),
            rng={"bit_generator": "PCG64", "state": {"state": 2**100 + k, "inc": 7}},
        )
        for k in range(n_queries)
    ]
    return SessionRecord(config={"scene": "lds"}, pool={"scene": "lds", "size": 10, "seed": 0,
                         "fingerprint": "f"}, rng={"x": 1}, prior={"information": prior},
                         queries=queries)


def test_round_trip_is_exact(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    record = _record()
    store.save(record, path)
    loaded = store.load(path)
    assert loaded.queries == record.queries
    assert loaded.prior == record.prior
    assert loaded.queries[0].rng["state"]["state"] == 2**100  # big ints survive JSON
    doc = json.loads(path.read_text())
    assert doc["schema"] == store.SCHEMA and doc["version"] == store.VERSION
    assert doc["queries"][1]["answer"] == "B" and doc["scene"] == "lds"


def test_save_leaves_no_temporary_files(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    for n in range(3):
        store.save(_record(n), path)
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]
    assert len(store.load(path).queries) == 2


def _corrupt(doc: dict) -> dict:
    doc["queries"][0]["answer"] = "C"
    return doc


def _newer(doc: dict) -> dict:
    doc["version"] = store.VERSION + 1
    return doc


def _equal_on_strict(doc: dict) -> dict:
    doc["queries"][2]["weak"] = False
    return doc


def _ragged(doc: dict) -> dict:
    doc["prior"]["information"]["w"][1] = [1.0]
    return doc


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (_corrupt, "unknown answer"),
        (_newer, "newer easyq"),
        (_equal_on_strict, "About Equal was not offered"),
        (_ragged, "ragged"),
        (lambda doc: {k: v for k, v in doc.items() if k != "pool"}, "missing field 'pool'"),
        (lambda doc: {**doc, "schema": "other"}, "not an easyq session"),
    ],
)
def test_bad_documents_are_refused_in_one_line(tmp_path: Path, mutate, message: str) -> None:
    path = tmp_path / "s.json"
    store.save(_record(3), path)
    path.write_text(json.dumps(mutate(json.loads(path.read_text()))))
    before = path.read_bytes()
    with pytest.raises(SessionError) as exc:
        store.load(path)
    text = str(exc.value)
    assert message in text and str(path) in text and "\n" not in text
    assert path.read_bytes() == before


def test_truncated_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    store.save(_record(), path)
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(SessionError, match="truncated or corrupt"):
        store.load(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(SessionError, match="no such session file"):
        store.load(tmp_path / "nope.json")


def test_incremental_encoding_matches_a_full_dump_after_every_change() -> None:
    from dataclasses import replace

    def full(record: SessionRecord) -> dict:
        return json.loads(json.dumps(record.to_json()))

    record = _record(3)
    record.meta["note"] = "\u0000queries\u0000"  # the placeholder text itself, in user data
    assert json.loads(store.encode(record)) == full(record)
    record.queries[-1] = replace(record.queries[-1], extra={"easy": 5})
    assert json.loads(store.encode(record))["queries"][-1]["extra"] == {"easy": 5}
    record.queries.pop()
    record.queries.pop()
    assert json.loads(store.encode(record)) == full(record)
    record.queries.clear()
    assert json.loads(store.encode(record)) == full(record)
