"""One writer per session file (an exclusive `flock` beside it), and the leftovers of a kill."""

from __future__ import annotations

import errno
import fcntl
import os
import re
from pathlib import Path

from easyq_tui.errors import EasyqError, SessionError


def lock_path(path: Path) -> Path:
    """The lock file of a session: `.<name>.lock` beside it."""
    return path.with_name(f".{path.name}.lock")


class SessionBusy(SessionError):
    """The session file is open for writing in another easyq process."""


class SessionLock:
    """An exclusive `flock` on a session's lock file, held while the session is open.

    The OS releases it when the process dies, however it dies. Within one process the lock is
    shared (a count), so a test may reopen a session it holds; `append` then refuses the stale
    object's writes.
    """

    _held: dict[str, tuple[int, int]] = {}
    """lock path -> (fd, count) held by this process."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.file = lock_path(self.path)
        self._key = str(self.file.resolve())
        self._released = False

    @classmethod
    def acquire(cls, path: Path | str) -> SessionLock:
        """Lock `path` for writing.

        Raises:
            SessionBusy: another process holds it ("... is open in another easyq (pid N)").
            EasyqError: the folder cannot be written.
        """
        lock = cls(Path(path))
        held = cls._held.get(lock._key)
        if held is not None:
            cls._held[lock._key] = (held[0], held[1] + 1)
            return lock
        for _ in range(20):
            try:
                fd = os.open(lock.file, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                raise EasyqError(f"{lock.path}: cannot write in {lock.path.parent or '.'} "
                                 f"({exc.strerror or exc.__class__.__name__})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                pid = _read_pid(fd)
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    who = f"pid {pid}" if pid else "another process"
                    raise SessionBusy(f"{lock.path}: is open in another easyq ({who}); "
                                      f"'easyq replay' can show it meanwhile") from None
                raise EasyqError(f"{lock.path}: cannot lock ({exc.strerror})") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(lock.file).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # its holder removed it as we opened it: lock the new one
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            cls._held[lock._key] = (fd, 1)
            return lock
        raise EasyqError(f"{lock.path}: cannot lock (its lock file keeps changing)")

    @property
    def count(self) -> int:
        """How many session objects of this process hold this lock (0 once released)."""
        held = self._held.get(self._key)
        return 0 if held is None or self._released else held[1]

    def release(self) -> None:
        """Give the lock up (the last holder in this process removes the lock file)."""
        if self._released:
            return
        self._released = True
        held = self._held.get(self._key)
        if held is None:
            return
        fd, n = held
        if n > 1:
            self._held[self._key] = (fd, n - 1)
            return
        del self._held[self._key]
        # Remove it while still holding it: whoever opens the old file then sees it is gone.
        try:
            self.file.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(fd)


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        return int(text) if text.isdigit() else None
    except OSError:
        return None


_TMP = re.compile(r"^\.(?P<name>.+)\.[a-z0-9_]{8}\.tmp$")


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Delete `.<name>.XXXXXXXX.tmp` files a kill during a save left beside `path`.

    Call it only while holding the session's lock: then no save of this session is under way.
    Returns the files removed.
    """
    removed: list[Path] = []
    try:
        entries = list(os.scandir(path.parent if str(path.parent) else "."))
    except OSError:
        return removed
    for entry in entries:
        found = _TMP.match(entry.name)
        if found and found.group("name") == path.name and entry.is_file(follow_symlinks=False):
            try:
                os.unlink(entry.path)
                removed.append(Path(entry.path))
            except OSError:
                pass
    return removed
