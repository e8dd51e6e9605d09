"""Writing session files: the version-2 lines, the whole file, an exclusive create, an append.

Every line is read back before it is written (`read.HEADER`, `read.EVENT`), so a record built
in Python with a value no reader accepts (NaN, a word that is not an answer, a state that is
not a PCG64's) is refused with one line and nothing is written.
"""

from __future__ import annotations

import errno
import os
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgspec
from msgspec import Struct

from easyq_tui.atomic import fsync_dir, umask, write_atomic
from easyq_tui.errors import EasyqError, SessionError
from easyq_tui.session.read import EVENT, HEADER, VERSION, short
from easyq_tui.session.records import (
    SCHEMA,
    AnswerEvent,
    DiskState,
    ExtraEvent,
    Finished,
    FinishEvent,
    HeaderV2,
    MetaEvent,
    QueryRecord,
    SessionRecord,
    UndoEvent,
    builtin,
    now,
)

_ENCODER = msgspec.json.Encoder(enc_hook=builtin)


# ---- writing ---------------------------------------------------------------------------------


def _line(struct: Struct) -> bytes:
    """One version-2 line: the struct's JSON with `,"crc":"<crc32>"` before its closing brace."""
    body = _ENCODER.encode(struct)
    assert body.endswith(b',"crc":""}'), body[-20:]
    body = body[: -len(b',"crc":""}')]
    return body + b',"crc":"%08x"}\n' % zlib.crc32(body)


def _checked(line: bytes, decoder: msgspec.json.Decoder[Any]) -> bytes:
    # Read back what is about to be written: a record built in Python is not validated (and
    # msgspec writes NaN as null, which no reader accepts).
    try:
        decoder.decode(line)
    except (msgspec.ValidationError, msgspec.DecodeError) as exc:
        raise EasyqError(f"refusing to save a session that could not be read back ({short(exc)})"
                         ) from None
    return line


def _encoded(make: Callable[[], Struct]) -> bytes:
    try:
        line: bytes = _line(make())
    except (TypeError, ValueError, NotImplementedError) as exc:
        raise EasyqError(f"refusing to save a session that could not be read back ({short(exc)})"
                         ) from None
    return line


def header_line(record: SessionRecord) -> bytes:
    """Line 1 of the version-2 file."""
    return _checked(_encoded(lambda: HeaderV2(
        schema=SCHEMA, version=VERSION, created=record.created, scene=record.scene,
        config=record.config.to_doc(), pool=record.pool, rng=record.rng, prior=record.prior)),
        HEADER)


def answer_line(q: QueryRecord, at: str | None = None) -> bytes:
    """The line of an answered question."""
    return _checked(_encoded(lambda: AnswerEvent(at=at or q.timestamp, query=q.to_doc())), EVENT)


def undo_line(number: int) -> bytes:
    return _checked(_encoded(lambda: UndoEvent(at=now(), number=number)), EVENT)


def extra_line(number: int, items: dict[str, Any]) -> bytes:
    return _checked(_encoded(lambda: ExtraEvent(at=now(), number=number, items=items)), EVENT)


def meta_line(items: dict[str, Any]) -> bytes:
    return _checked(_encoded(lambda: MetaEvent(at=now(), items=items)), EVENT)


def finish_line(finished: Finished | None) -> bytes:
    return _checked(_encoded(lambda: FinishEvent(at=now(), finished=finished)), EVENT)


def encode(record: SessionRecord) -> bytes:
    """The whole version-2 file of a record: its header, its answers, its data and its end."""
    parts = [header_line(record)]
    parts += [answer_line(q) for q in record.queries]
    if record.meta:
        parts.append(meta_line(record.meta))
    if record.finished is not None:
        parts.append(finish_line(record.finished))
    return b"".join(parts)


def save(record: SessionRecord, path: Path | str) -> None:
    """Write the whole record atomically (a temporary file, fsync, rename, fsync of the folder).

    A crash at any moment leaves either the previous file or the new one, never a mix. The
    engine calls this only to start a file or to rewrite a version-1 one; every later change is
    an `append`.
    """
    path = Path(path)
    record.updated = now()
    data = encode(record)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, data)
    record.disk = DiskState(end=len(data), size=len(data))


def create(record: SessionRecord, path: Path | str) -> None:
    """Write a new session file; never over an existing file, even one made a moment ago.

    The complete file is written to a temporary name, fsynced, then hard-linked to `path`,
    which fails if `path` exists (an exclusive create that never shows a half-written file).

    Raises:
        FileExistsError: `path` exists.
    """
    import tempfile

    path = Path(path)
    record.updated = record.created
    data = encode(record)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.link(tmp, path)
        except OSError as exc:
            if exc.errno == errno.EEXIST:
                raise FileExistsError(errno.EEXIST, "already exists", str(path)) from None
            if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV,
                                 errno.EMLINK):
                raise
            _create_excl(path, data)  # a filesystem without hard links
    finally:
        Path(tmp).unlink(missing_ok=True)
    fsync_dir(path.parent)
    record.disk = DiskState(end=len(data), size=len(data))


def _create_excl(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
    try:
        _write_all(fd, data)
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        path.unlink(missing_ok=True)
        raise
    os.close(fd)


def append(record: SessionRecord, path: Path | str, line: bytes) -> None:
    """Add one event line to the file and fsync it (the record already holds the change).

    A version-1 file, a record not yet written, or a file removed meanwhile is written whole
    instead (`save`). A kill during the write leaves the earlier lines intact and this line cut
    short, which `load` drops.

    Raises:
        SessionError: the file changed since this process last wrote or read it (another
            session object of this process wrote to it); nothing is written.
        OSError: the write failed (disk full, ...); the file is as before.
    """
    path = Path(path)
    disk = record.disk
    if disk is None:
        save(record, path)
        return
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        # The file was removed while the session was open: the record in memory holds every
        # answer, so write it whole again rather than lose them.
        save(record, path)
        return
    try:
        if os.fstat(fd).st_size != disk.size:
            raise SessionError(f"{path}: changed on disk since it was opened (reopen it)")
        if disk.size != disk.end:
            os.ftruncate(fd, disk.end)  # the line a kill cut short
            disk.size = disk.end
        os.lseek(fd, disk.end, os.SEEK_SET)
        if not disk.newline:
            line = b"\n" + line  # a complete last line whose newline was lost
        try:
            _write_all(fd, line)
            _sync(fd)
        except BaseException:
            os.ftruncate(fd, disk.end)  # never leave half a line behind a failed write
            raise
    finally:
        os.close(fd)
    disk.end = disk.size = disk.end + len(line)
    disk.newline = True
    record.updated = now()


def _sync(fd: int) -> None:
    # fdatasync flushes the appended bytes and the new size (all a reader needs), without the
    # timestamps that fsync would also write: ~40% faster per answer here.
    getattr(os, "fdatasync", os.fsync)(fd)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]

