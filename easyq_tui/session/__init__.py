"""The session record: a versioned, append-only file that holds every answer.

The file is the source of truth of a session: `engine.LoopSession` rebuilds its whole state from
it, so a session survives any crash and can be replayed. The format is documented in
docs/sessions.md. Version 2 (written today) is JSON Lines: a header line, then one line per
event (an answer, an undo, questionnaire items, session data, the end), each with a CRC-32 of
its bytes. A save appends one line and fsyncs it, so it costs the same at the 200th answer as
at the first; version-1 files (one JSON document) are read and rewritten as version 2 at their
first save.

- `records`: the typed records (frozen msgspec Structs), which are the file's schema;
- `config`: `SessionConfig`, what a session asks and how;
- `items`: what the study stores in a session (its per-answer items and its data);
- `read`: strict loading, and the session's consistency;
- `store`: the version-2 lines, append and create;
- `lock`: one writer per file.

Callers import this package (`from easyq_tui import session as store`): it names all of them.
"""

from __future__ import annotations

from easyq_tui.session.config import SessionConfig
from easyq_tui.session.lock import SessionBusy, SessionLock, lock_path, remove_stale_temporaries
from easyq_tui.session.read import MAX_BYTES, VERSION, check, dimension, load, parse, read_bytes
from easyq_tui.session.records import (
    D_MAX,
    FLOAT_MAX,
    SCHEMA,
    ConfigDoc,
    DiskState,
    Finished,
    PoolInfo,
    Posterior,
    QueryDoc,
    QueryRecord,
    RngState,
    SessionRecord,
    now,
)
from easyq_tui.session.store import (
    answer_line,
    append,
    create,
    encode,
    extra_line,
    finish_line,
    header_line,
    meta_line,
    save,
    undo_line,
)
from easyq_tui.vocab import AnswerWord

PosteriorRecord = Posterior
"""The name callers know the stored samples by."""

__all__ = [
    "D_MAX", "FLOAT_MAX", "MAX_BYTES", "SCHEMA", "VERSION", "AnswerWord", "ConfigDoc", "DiskState",
    "Finished", "PoolInfo", "Posterior", "PosteriorRecord", "QueryDoc", "QueryRecord", "RngState",
    "SessionBusy", "SessionConfig", "SessionLock", "SessionRecord", "answer_line", "append",
    "check", "create", "dimension", "encode", "extra_line", "finish_line", "header_line",
    "load", "lock_path", "meta_line", "now", "parse", "read_bytes", "remove_stale_temporaries",
    "save", "undo_line",
]
