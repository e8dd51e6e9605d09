"""One writer per session file, free names, and folders that cannot be written.

The two-process tests run the installed `easyq` command: one in a real terminal (tmux), the
second as a plain process that must get one line and exit code 2 while the file stays as it was.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from datetime import datetime
from pathlib import Path

import pytest

from easyq_tui import cli
from easyq_tui import session as store
from easyq_tui.engine import LoopSession, SessionConfig
from easyq_tui.errors import EasyqError, SessionError
from tests.tui.helpers import TINY
from tests.tui.test_terminal import TINY_FLAGS, Terminal, answers_on_disk, easyq_command

tmux = pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ---- two processes, the real command ----------------------------------------------------------


@tmux
@pytest.mark.tmux
def test_a_second_easyq_is_refused_while_the_first_runs(tmp_path: Path, easyq_env, sessions_dir) -> None:
    path = sessions_dir / "shared.json"
    first = Terminal(tmp_path / "a", easyq_env)
    (tmp_path / "a").mkdir()
    replay = Terminal(tmp_path / "b", easyq_env)
    (tmp_path / "b").mkdir()
    easyq = shutil.which("easyq")
    try:
        first.start("exec " + easyq_command(easyq_env, "run", *TINY_FLAGS, "--session", str(path)))
        first.wait_question(1)
        first.keys("1")
        first.wait_question(2)
        before = path.read_bytes()
        second = subprocess.run([easyq, "run", "--no-viewer", "--session", str(path)],
                                env=easyq_env, capture_output=True, text=True, timeout=120,
                                stdin=subprocess.DEVNULL)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in second.stderr
        assert f"is open in another easyq (pid {first.pid()})" in lines[0] and str(path) in lines[0]
        assert path.read_bytes() == before
        # replay only reads: it is allowed meanwhile, and the first one keeps answering
        replay.start("exec " + easyq_command(easyq_env, "replay", "--no-viewer", str(path)))
        replay.wait_for(r"Question 1")
        first.keys("2")
        first.wait_question(3)
        assert answers_on_disk(path) == ["A", "B"]
        os.kill(first.pid(), signal.SIGKILL)  # the OS drops the lock with the process
        while first.alive():
            time.sleep(0.05)
        resumed = LoopSession.open(path)
        assert [r.answer.word for r in resumed.records] == ["A", "B"]
        resumed.close()
    finally:
        first.close()
        replay.close()


def test_a_second_writer_in_another_process_is_refused(tmp_path: Path, sessions_dir) -> None:
    """The same rule through the engine: a locked file is refused, read-only opens are not."""
    import sys

    session = LoopSession.create(SessionConfig(**TINY), sessions_dir / "s.json")  # type: ignore[arg-type]
    session.answer("A")
    code = ("import sys; from easyq_tui.engine import LoopSession\n"
            "LoopSession.open(sys.argv[1], read_only=True)\n"
            "try:\n    LoopSession.open(sys.argv[1])\nexcept Exception as e:\n"
            "    print(type(e).__name__, e); sys.exit(3)\n")
    done = subprocess.run([sys.executable, "-c", code, str(session.path)], capture_output=True,
                          text=True, timeout=120, env={**os.environ, "PYTHONPATH": os.getcwd()})
    assert done.returncode == 3, done.stderr
    assert f"SessionBusy {session.path}: is open in another easyq (pid {os.getpid()})" in done.stdout
    session.close()
    assert not store.lock_path(session.path).exists()  # the last holder removes its lock file
    done = subprocess.run([sys.executable, "-c", code.replace("sys.exit(3)", "sys.exit(4)"),
                           str(session.path)], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.getcwd()})
    assert done.returncode == 0, done.stdout + done.stderr


# ---- names -------------------------------------------------------------------------------------


def test_sessions_started_in_the_same_second_get_their_own_files(sessions_dir, monkeypatch) -> None:
    from easyq_tui import engine

    class Frozen(datetime):
        @classmethod
        def now(cls, tz=None):  # noqa: ANN001, ANN206
            return datetime(2026, 12, 16, 7, 36, 23)

    monkeypatch.setattr(engine, "datetime", Frozen)
    config = SessionConfig(**TINY)  # type: ignore[arg-type]
    first = LoopSession.create(config)
    second = LoopSession.create(config)  # the first still holds its name
    third_lock = store.SessionLock.acquire(sessions_dir / "20261216-073623-lds-3.json")
    third = LoopSession.create(config)  # -3 is being started by another session: skipped
    names = [s.path.name for s in (first, second, third)]
    assert names == ["20261216-073623-lds.json", "20261216-073623-lds-2.json",
                     "20261216-073623-lds-4.json"]
    third_lock.release()
    for s in (first, second, third):
        s.answer("A")
        s.close()
        assert [q.answer.word for q in store.load(s.path).queries] == ["A"]


def test_two_processes_started_together_never_share_a_file(tmp_path: Path, sessions_dir) -> None:
    import sys

    code = ("from easyq_tui.engine import LoopSession, SessionConfig\n"
            "s = LoopSession.create(SessionConfig(scene='lds', pool_size=40, seed=0))\n"
            "s.answer('A'); print(s.path)\n")
    env = {**os.environ, "PYTHONPATH": os.getcwd(), "EASYQ_SESSIONS_DIR": str(sessions_dir)}
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                              env=env) for _ in range(3)]
    paths = [p.communicate(timeout=120)[0].strip() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert len(set(paths)) == 3
    for p in paths:
        assert [q.answer.word for q in store.load(Path(p)).queries] == ["A"]


# ---- leftovers of a kill -----------------------------------------------------------------------


def test_temporaries_a_kill_left_are_removed_when_the_session_is_next_opened(sessions_dir) -> None:
    session = LoopSession.create(SessionConfig(**TINY), sessions_dir / "s.json")  # type: ignore[arg-type]
    session.answer("A")
    session.close()
    stale = sessions_dir / ".s.json.k1ll3d_x.tmp"
    other = sessions_dir / ".t.json.k1ll3d_x.tmp"
    stale.write_text("half a file")
    other.write_text("another session's")
    LoopSession.open(session.path, read_only=True)  # replay never deletes anything
    assert stale.exists()
    LoopSession.open(session.path).close()
    assert not stale.exists() and other.exists()


# ---- the file of a launch that answered nothing ------------------------------------------------


def test_a_new_session_quit_without_answers_leaves_no_file(sessions_dir) -> None:
    session = LoopSession.create(SessionConfig(**TINY))  # type: ignore[arg-type]
    assert session.path.exists()
    assert session.close() is True
    assert list(sessions_dir.iterdir()) == []
    answered = LoopSession.create(SessionConfig(**TINY), sessions_dir / "kept.json")  # type: ignore[arg-type]
    answered.answer("B")
    answered.undo()  # nothing left, but it was answered once: kept, with its history
    assert answered.close() is False and answered.path.exists()
    resumed = LoopSession.open(answered.path)
    assert resumed.close() is False and answered.path.exists()  # a resumed file is never deleted


# ---- folders that cannot be written ------------------------------------------------------------


@pytest.fixture
def immutable_dir(tmp_path: Path):
    """A folder nobody can write in, not even root (chattr +i); skipped where chattr can't."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    done = subprocess.run(["chattr", "+i", str(folder)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"chattr +i is not available here ({done.stderr.decode().strip()})")
    try:
        yield folder
    finally:
        subprocess.run(["chattr", "-i", str(folder)], capture_output=True)


def test_session_in_a_folder_that_cannot_be_written(immutable_dir: Path, capsys) -> None:
    path = immutable_dir / "s.json"
    assert cli.main(["run", "--no-viewer", *TINY_FLAGS[1:], "--session", str(path)]) == 2
    line = _one_line(capsys)
    assert f"cannot write in {immutable_dir}" in line and not path.exists()


def test_sessions_dir_that_cannot_be_written(immutable_dir: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("EASYQ_SESSIONS_DIR", str(immutable_dir))
    assert cli.main(["run", "--no-viewer", *TINY_FLAGS[1:]]) == 2
    assert f"cannot write in {immutable_dir}" in _one_line(capsys)
    assert list(immutable_dir.iterdir()) == []


def test_sessions_dir_that_cannot_be_created(immutable_dir: Path, monkeypatch, capsys) -> None:
    monkeypatch.delenv("EASYQ_SESSIONS_DIR")
    monkeypatch.chdir(immutable_dir)  # ./sessions cannot be made here
    assert cli.main(["run", "--no-viewer", *TINY_FLAGS[1:]]) == 2
    assert "cannot create the sessions folder sessions" in _one_line(capsys)
    monkeypatch.setenv("EASYQ_SESSIONS_DIR", str(immutable_dir / "deeper" / "sessions"))
    assert cli.main(["study", "--no-viewer", "--scene", "lds", "--participant", "p1",
                     "--pool", "40"]) == 2
    assert "cannot create EASYQ_SESSIONS_DIR" in _one_line(capsys)


@pytest.mark.parametrize("make", ["under a file", "env under a file"])
def test_a_path_under_a_regular_file(tmp_path: Path, monkeypatch, capsys, make: str) -> None:
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    if make == "under a file":
        argv = ["run", "--no-viewer", *TINY_FLAGS[1:], "--session", str(blocker / "s.json")]
        expected = "is not a folder"
    else:
        monkeypatch.setenv("EASYQ_SESSIONS_DIR", str(blocker / "sessions"))
        argv = ["run", "--no-viewer", *TINY_FLAGS[1:]]
        expected = "cannot create EASYQ_SESSIONS_DIR"
    assert cli.main(argv) == 2
    assert expected in _one_line(capsys)
    assert blocker.read_text() == "x"


def test_a_busy_file_is_refused_before_anything_is_read(sessions_dir) -> None:
    session = LoopSession.create(SessionConfig(**TINY), sessions_dir / "s.json")  # type: ignore[arg-type]
    session.answer("A")
    # in-process a second object shares the lock; a stale one cannot write over a newer one
    other = LoopSession.open(session.path)
    other.answer("B")
    with pytest.raises(SessionError, match="changed on disk"):
        session.answer("A")
    assert [q.answer.word for q in store.load(session.path).queries] == ["A", "B"]
    other.close()
    session.close()
    with pytest.raises(EasyqError, match="closed"):
        session.answer("A")
