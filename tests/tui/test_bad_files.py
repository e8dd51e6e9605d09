"""Session files that cannot be resumed: one line naming the file, exit 2, file untouched."""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest

from easyq_tui import cli
from easyq_tui import session as store
from easyq_tui.engine import LoopSession, SessionConfig
from tests.tui.helpers import TINY


def edit(field: str, value: object) -> Callable[[bytes], bytes]:
    """A change of one top-level (or dotted) field of the JSON document."""

    def change(raw: bytes) -> bytes:
        doc = store.parse(raw).to_json()  # the version-1 layout, which easyq reads too
        *parents, leaf = field.split(".")
        node = doc
        for name in parents:
            node = node[name]
        node[leaf] = value
        return json.dumps(doc).encode()

    return change


def unknown_scene(raw: bytes) -> bytes:
    doc = store.parse(raw).to_json()
    doc["scene"] = doc["config"]["scene"] = doc["pool"]["scene"] = "moonbase"
    return json.dumps(doc).encode()


BAD = {
    "corrupt": lambda raw: raw[:40] + b"\x00\xff not json \x00" + raw[40:],
    # cut inside the header line (a cut after it is what a kill mid-save leaves, and keeps the
    # complete answers: tests/tui/test_fuzz_sessions.py)
    "truncated": lambda raw: raw[: raw.index(b"\n") // 2],
    "empty": lambda raw: b"",
    "unknown scene": unknown_scene,
    "different pool": edit("pool.fingerprint", "0" * 64),
    "newer schema": edit("version", 99),
}


@pytest.fixture(scope="module")
def valid_bytes(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """The bytes of a valid session file with two answers (built once)."""
    config = SessionConfig(**TINY)  # type: ignore[arg-type]
    session = LoopSession.create(config, tmp_path_factory.mktemp("valid") / "valid.json")
    for answer in ("A", "B"):
        session.next_question()
        session.answer(answer, 1.0)
    return session.path.read_bytes()


@pytest.fixture
def answered(valid_bytes: bytes, sessions_dir: Path) -> Path:
    """A valid session file with two answers, this test's own copy."""
    path = sessions_dir / "answered.json"
    path.write_bytes(valid_bytes)
    return path


def one_line_error(capsys: pytest.CaptureFixture[str], path: Path) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(path) in lines[0] and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("command", ["run", "replay"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_session_file(answered: Path, case: str, command: str, capsys) -> None:
    bad = answered.with_name(f"bad-{case.replace(' ', '-')}.json")
    bad.write_bytes(BAD[case](answered.read_bytes()))
    before = bad.read_bytes()
    argv = ["run", "--no-viewer", "--session", str(bad)] if command == "run" else [
        "replay", "--no-viewer", str(bad)]
    assert cli.main(argv) == 2
    one_line_error(capsys, bad)
    assert bad.read_bytes() == before


@pytest.mark.parametrize("flags", [["--scene", "driver"], ["--pool", "50"], ["--strict"],
                                   ["--delta", "learn"], ["--method", "volume"]])
def test_flags_that_conflict_with_a_resumed_session(answered: Path, flags, capsys) -> None:
    before = answered.read_bytes()
    assert cli.main(["run", "--no-viewer", "--session", str(answered), *flags]) == 2
    line = one_line_error(capsys, answered)
    assert flags[0].split("=")[0].lstrip("-") in line
    assert answered.read_bytes() == before


def test_flags_that_agree_with_the_session_are_accepted(answered: Path) -> None:
    from easyq_tui.cli import build_parser
    from easyq_tui.commands.run import check_conflicts, chosen_config

    args = build_parser().parse_args(
        ["run", "--session", str(answered), "--scene", "lds", "--pool", "40", "--weak", "--delta", "1"]
    )
    check_conflicts(answered, LoopSession.open(answered).config, chosen_config(args))


def test_installed_command_reports_a_corrupt_file(answered: Path, easyq_env) -> None:
    easyq = shutil.which("easyq")
    assert easyq, "the easyq command is not installed (pip install -e .)"
    raw = answered.read_bytes()
    answered.write_bytes(raw[:100] + b"#" + raw[101:])  # a changed byte in line 1
    before = answered.read_bytes()
    done = subprocess.run([easyq, "run", "--no-viewer", "--session", str(answered)],
                          env=easyq_env, capture_output=True, text=True, timeout=120,
                          stdin=subprocess.DEVNULL)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and str(answered) in done.stderr
    assert answered.read_bytes() == before
