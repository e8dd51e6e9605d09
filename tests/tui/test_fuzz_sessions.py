"""A fuzz corpus of broken session files: each gets one line, exit code 2, and is left untouched.

Every case runs through the real command line (`easyq_tui.cli.main`, in-process for speed; a
few through the installed `easyq`). The cases are the ones found by fuzzing (issue 14), in both
file versions: version 1 (one JSON document, as older easyq wrote) and version 2 (JSON Lines),
where the edited line gets a valid checksum so that the schema, not the checksum, must refuse
it. Then random truncations and byte changes of both.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from easyq_tui import cli
from easyq_tui import session as store
from easyq_tui.engine import LoopSession, SessionConfig
from tests.tui.helpers import TINY

Edit = Callable[[dict], None]


def _nested(doc: dict) -> None:
    doc["meta"] = {"deep": "NESTED"}


def _wrong_dimension(doc: dict) -> None:
    for p in [*doc["prior"].values(), *(q["posterior"] for q in doc["queries"])]:
        p["w"] = [row + [0.0] for row in p["w"]]
    for q in doc["queries"]:
        q["features_a"].append(0.0)
        q["features_b"].append(0.0)


def _set(path: str, value: object) -> Edit:
    def edit(doc: dict) -> None:
        *parents, leaf = path.split(".")
        node = doc
        for name in parents:
            node = node[int(name)] if name.isdigit() else node[name]
        node[int(leaf) if leaf.isdigit() else leaf] = value
    return edit


def _both(*edits: Edit) -> Edit:
    def edit(doc: dict) -> None:
        for e in edits:
            e(doc)
    return edit


BIG = "BIGINT"
CASES: dict[str, Edit] = {
    "100,000 nested lists": _nested,
    "a 5000-digit integer": _set("config.seed", BIG),
    "pool_size 200.0": _both(_set("config.pool_size", 200.0), _set("pool.size", 200.0)),
    "pool_size 1e308": _both(_set("config.pool_size", 1e308), _set("pool.size", 1e308)),
    "pool_size 10^9": _both(_set("config.pool_size", 10**9), _set("pool.size", 10**9)),
    "seed 0.5": _set("config.seed", 0.5),
    "seed '0'": _set("config.seed", "0"),
    "methods null": _set("config.methods", None),
    "rng state 10^60": _set("rng.state.state", 10**60),
    "finished {}": _set("finished", {}),
    "query cost -Infinity": _set("queries.1.cost", float("-inf")),
    "posterior of the wrong dimension": _wrong_dimension,
    "NaN in a feature": _set("queries.0.features_a.0", float("nan")),
    "Infinity in the prior": _set("prior.information.w.3.1", float("inf")),
    "delta Infinity": _set("config.delta", float("inf")),
    "delta 1e308": _set("config.delta", 1e308),
    "cost 1e308": _set("config.cost", 1e308),
    "cost -1": _set("config.cost", -1.0),
    "weak with delta 0": _set("config.delta", 0.0),
    "an unknown answer": _set("queries.0.answer", "maybe"),
    "a pair outside the pool": _set("queries.0.pair", [3, 40]),
    "a repeated pair": lambda doc: doc["queries"][1].update(pair=list(doc["queries"][0]["pair"])),
    "a probability of 2": _set("queries.0.probs.A", 2.0),
    "seconds -5": _set("queries.0.seconds", -5.0),
}


def _dump(doc: dict) -> bytes:
    text = json.dumps(doc, indent=1)  # NaN and Infinity as Python writes them
    text = text.replace('"NESTED"', "[" * 100_000 + "]" * 100_000)
    text = text.replace('"BIGINT"', "9" * 5000)
    return text.encode()


def _v2_lines(doc: dict) -> bytes:
    """The version-2 file of a (possibly broken) document, every line with a valid checksum."""
    header = {k: doc[k] for k in ("schema", "created", "scene", "config", "pool", "rng", "prior")}
    header["version"] = 2
    events = [{"event": "answer", "at": q["timestamp"], "query": q} for q in doc["queries"]]
    if doc.get("meta"):
        events.append({"event": "meta", "at": doc["updated"], "items": doc["meta"]})
    if doc.get("finished") is not None:
        events.append({"event": "finish", "at": doc["updated"], "finished": doc["finished"]})
    out = []
    for obj in [header, *events]:
        body = _dump(obj).replace(b"\n", b"")[:-1]  # without its closing brace
        out.append(body + b',"crc":"%08x"}\n' % zlib.crc32(body))
    return b"".join(out)


@pytest.fixture(scope="module")
def answered(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, dict]:
    """A real session file (version 2) with three answers, and its document (version-1 layout)."""
    folder = tmp_path_factory.mktemp("fuzz")
    session = LoopSession.create(SessionConfig(**TINY), folder / "s.json")  # type: ignore[arg-type]
    for answer in ("A", "equal", "B"):
        session.answer(answer, 1.0)
    session.finish("done")
    session.close()
    raw = session.path.read_bytes()
    return raw, store.load(session.path).to_json()


def _refused(path: Path, capsys: pytest.CaptureFixture[str], command: str = "replay") -> str:
    before = path.read_bytes() if path.is_file() else None
    argv = (["replay", "--no-viewer", str(path)] if command == "replay"
            else ["run", "--no-viewer", "--session", str(path)])
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert str(path) in lines[0] or "--pool" in lines[0]
    if before is not None:
        assert path.read_bytes() == before
    return lines[0]


@pytest.mark.parametrize("version", [1, 2])
@pytest.mark.parametrize("case", sorted(CASES))
def test_fuzzed_case(answered, tmp_path: Path, case: str, version: int, capsys) -> None:
    doc = json.loads(json.dumps(answered[1]))
    CASES[case](doc)
    path = tmp_path / "bad.json"
    path.write_bytes(_dump(doc) if version == 1 else _v2_lines(doc))
    _refused(path, capsys, "run" if version == 2 else "replay")


def test_the_corpus_files_are_valid_before_they_are_broken(answered, tmp_path: Path) -> None:
    # Without an edit, both writers above give a file easyq reads: the refusals are the edits'.
    doc = json.loads(json.dumps(answered[1]))
    for version, data in ((1, _dump(doc)), (2, _v2_lines(doc))):
        path = tmp_path / f"v{version}.json"
        path.write_bytes(data)
        session = LoopSession.open(path, read_only=True)
        assert [q.answer.word for q in session.records] == ["A", "equal", "B"]


def test_special_files_are_refused_at_once(tmp_path: Path, capsys) -> None:
    link = tmp_path / "zero.json"
    link.symlink_to("/dev/zero")
    assert "not a regular file" in _refused(link, capsys)
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    assert "not a regular file" in _refused(fifo, capsys, "run")
    folder = tmp_path / "folder.json"
    folder.mkdir()
    assert "not a regular file" in _refused(folder, capsys)


def test_a_large_pool_in_a_file_is_refused_before_it_is_built(answered, tmp_path: Path, capsys) -> None:
    from easyq_tui.pool import cache_path
    from easyq_tui.scenes import load

    doc = json.loads(json.dumps(answered[1]))
    doc["config"]["pool_size"] = doc["pool"]["size"] = 150_000
    path = tmp_path / "big.json"
    path.write_bytes(_dump(doc))
    line = _refused(path, capsys, "run")
    assert "over the 30 s limit" in line and "--force" in line
    assert not cache_path(load("lds"), 150_000, 0).exists()


def _prefix_of(loaded: store.SessionRecord, full: store.SessionRecord) -> bool:
    n = len(loaded.queries)
    return loaded.queries == full.queries[:n] and loaded.prior == full.prior


def test_random_truncations(answered, tmp_path: Path, capsys) -> None:
    raw2, doc = answered
    raw1 = _dump(doc)
    full = store.parse(raw2)
    rng = np.random.default_rng(14)
    header_end = raw2.index(b"\n") + 1
    for version, raw in ((1, raw1), (2, raw2)):
        for k, cut in enumerate(sorted(rng.integers(1, len(raw) - 1, 25))):
            path = tmp_path / f"cut-v{version}-{k}.json"
            path.write_bytes(raw[:cut])
            if version == 1 or cut < header_end:
                _refused(path, capsys)
                continue
            # Version 2 cut after its header: exactly what a kill during a save leaves. Every
            # complete line before the cut is kept, and the file is not changed by reading it.
            loaded = store.load(path)
            complete = raw[:cut].count(b"\n") - 1
            assert len(loaded.queries) == min(complete, 3) and _prefix_of(loaded, full)
            assert path.read_bytes() == raw[:cut]


def test_random_byte_changes(answered, tmp_path: Path, capsys) -> None:
    raw2, doc = answered
    raw1 = _dump(doc)
    rng = np.random.default_rng(19)
    for version, raw in ((1, raw1), (2, raw2)):
        for k, at in enumerate(rng.integers(0, len(raw) - 1, 25)):  # not the final newline
            data = bytearray(raw)
            if version == 1:
                data[at] = 0xFF  # never valid in JSON text (a changed digit would still be)
            else:
                data[at] ^= int(rng.integers(1, 256))  # any change: the line checksum sees it
            path = tmp_path / f"flip-v{version}-{k}.json"
            path.write_bytes(bytes(data))
            _refused(path, capsys, "run" if k % 2 else "replay")


@pytest.mark.parametrize("case", ["pool_size 10^9", "100,000 nested lists", "query cost -Infinity"])
def test_installed_command(answered, tmp_path: Path, easyq_env, case: str) -> None:
    easyq = shutil.which("easyq")
    assert easyq, "the easyq command is not installed (pip install -e .)"
    doc = json.loads(json.dumps(answered[1]))
    CASES[case](doc)
    path = tmp_path / "bad.json"
    path.write_bytes(_dump(doc))
    before = path.read_bytes()
    done = subprocess.run([easyq, "run", "--no-viewer", "--session", str(path)], env=easyq_env,
                          capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and str(path) in done.stderr
    assert "Traceback" not in done.stderr and path.read_bytes() == before
