"""The session record: a versioned, append-only file that holds every answer.

The file is the source of truth of a session: `engine.LoopSession` rebuilds its whole state from
it, so a session survives any crash and can be replayed. The format is documented in
docs/sessions.md. Version 2 (written today) is JSON Lines: a header line, then one line per
event (an answer, an undo, questionnaire items, session data, the end), each with a CRC-32 of
its bytes. A save appends one line and fsyncs it, so it costs the same at the 200th answer as
at the first; version-1 files (one JSON document) are read and rewritten as version 2 at their
first save.

Loading is strict: the whole file is decoded against typed msgspec Structs (`strict=True`:
no number for a string, no 200.0 for an int, no NaN or Infinity, ranges from
`easyq_tui.options`), then checked for consistency, before anything is built from it. A file that
is not exactly what this module writes raises `SessionError` with one line naming the file and
the problem, and the file is never touched. The one exception is what a kill during a save
leaves: a last line cut short (no newline, or a bad checksum) is that unfinished save, and it
is dropped (the answer being saved is lost, every earlier one is kept).
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import stat
import zlib
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec
from msgspec import Meta, Struct

from easyq_tui import options
from easyq_tui.atomic import fsync_dir, umask, write_atomic
from easyq_tui.errors import EasyqError, SessionError

SCHEMA = "easyq.session"
VERSION = 2
"""The version written; versions 1 and 2 are read."""
ANSWERS = ("A", "B", "equal")
MAX_BYTES = 256 * 2**20
"""A session file larger than this is refused unread (200 answers of 100 samples are ~2 MB)."""
FLOAT_MAX = 1e300
"""Any number in a file must lie in [-FLOAT_MAX, FLOAT_MAX]: nothing easyq stores comes near."""
D_MAX = 64
"""Most features a scene may have."""


def now() -> str:
    """The current UTC time, ISO 8601 with milliseconds."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


# ---- the records the engine works with -------------------------------------------------------


@dataclass(frozen=True)
class PosteriorRecord:
    """Posterior samples as stored in the file (after an answer, or the prior)."""

    w: list[list[float]]
    """(M, d) samples of the weights."""
    delta: list[float] | None = None
    """(M,) samples of the About-Equal threshold, when it is learned."""
    beta: list[float] | None = None
    """(M,) samples of the rationality, when it is learned."""


@dataclass(frozen=True)
class QueryRecord:
    """One answered question."""

    number: int
    """1-based question number."""
    learner: str
    """Which posterior asked it (its method name; the study has two)."""
    method: str
    pair: tuple[int, int]
    """Pool indices of option A and option B."""
    features_a: list[float]
    features_b: list[float]
    weak: bool
    """Whether "About Equal" was offered."""
    info_gain: float
    """Expected information of the question, bits."""
    value: float
    """The method's own objective for the question."""
    probs: dict[str, float]
    """Predicted chance of each answer before it was given."""
    cost: float
    stop_value: float
    """max_Q [IG(Q) - c(Q)] when the question was asked (Theorem 3)."""
    answer: str
    """"A", "B" or "equal"."""
    seconds: float
    """Time the person took to answer."""
    timestamp: str
    posterior: PosteriorRecord
    """The learner's posterior samples after this answer."""
    rng: dict[str, Any]
    """The session's random generator state after this answer (for exact resume and undo)."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Items recorded after the answer (the study's questionnaire)."""


@dataclass
class SessionRecord:
    """The whole session: what the file holds, folded into its current state."""

    config: dict[str, Any]
    pool: dict[str, Any]
    """scene, size, seed and fingerprint of the pool the questions come from."""
    rng: dict[str, Any]
    """Generator state at the start, before any question."""
    prior: dict[str, PosteriorRecord]
    """Each learner's samples before its first answer."""
    queries: list[QueryRecord] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)
    finished: dict[str, Any] | None = None
    created: str = field(default_factory=now)
    updated: str = field(default_factory=now)
    disk: DiskState | None = field(default=None, repr=False, compare=False)
    """What is on disk: None until the record is written or when it was read from a version-1
    file (the next save rewrites the whole file); else where the next line is appended."""

    @property
    def scene(self) -> str:
        return str(self.config["scene"])

    def to_json(self, queries: bool = True) -> dict[str, Any]:
        """The whole session as one JSON document in the version-1 layout (which easyq reads).

        `queries=False` leaves the answers out.
        """
        return {
            "schema": SCHEMA,
            "version": 1,
            "created": self.created,
            "updated": self.updated,
            "scene": self.scene,
            "config": self.config,
            "pool": self.pool,
            "rng": self.rng,
            "prior": {name: asdict(p) for name, p in self.prior.items()},
            "queries": [asdict(q) for q in self.queries] if queries else [],
            "meta": self.meta,
            "finished": self.finished,
        }


@dataclass
class DiskState:
    """The version-2 file as this process last left it."""

    end: int
    """Bytes of complete lines; the next event is written here."""
    size: int
    """The file's size (end, plus any cut-short line a kill left, removed at the next save)."""
    newline: bool = True
    """Whether the last complete line ends with its newline."""


# ---- the schema ------------------------------------------------------------------------------

Finite = Annotated[float, Meta(ge=-FLOAT_MAX, le=FLOAT_MAX)]
Probability = Annotated[float, Meta(ge=0.0, le=1.0)]
Method = Literal["information", "volume", "random", "disagreement", "max-regret", "thompson"]
Text = Annotated[str, Meta(max_length=200)]
Index = Annotated[int, Meta(ge=0, lt=options.POOL_MAX)]
U128 = Annotated[int, Meta(ge=0)]


class _Struct(Struct, forbid_unknown_fields=True):
    pass


class ConfigDoc(_Struct, omit_defaults=True):
    """engine.SessionConfig (ranges from easyq_tui.options)."""

    scene: Text
    methods: Annotated[list[Method], Meta(min_length=1, max_length=3)]
    query_type: Literal["weak", "strict"]
    delta: Annotated[float, Meta(ge=0.0, le=options.DELTA_MAX)] | Literal["learn"]
    cost: Annotated[float, Meta(ge=0.0, le=options.COST_MAX)]
    cost_kind: Literal["constant", "interpretability"]
    pool_size: Annotated[int, Meta(ge=options.POOL_MIN, le=options.POOL_MAX)]
    seed: Annotated[int, Meta(ge=0, le=options.SEED_MAX)]
    n_samples: Annotated[int, Meta(ge=options.SAMPLES_MIN, le=options.SAMPLES_MAX)]
    schedule: Annotated[list[Method], Meta(max_length=options.QUESTIONS_MAX)] | None
    max_questions: Annotated[int, Meta(ge=1, le=options.QUESTIONS_MAX)] | None
    mode: Literal["run", "study"]
    trajectories: Annotated[str, Meta(min_length=1, max_length=4096)] | None = None


class PoolDoc(_Struct, omit_defaults=True):
    scene: Text
    size: Annotated[int, Meta(ge=options.POOL_MIN, le=options.POOL_MAX)]
    seed: Annotated[int, Meta(ge=0, le=options.SEED_MAX)]
    fingerprint: Text
    definition: Text | None = None
    """The scene's definition hash (absent in files made before it was stored)."""


class _PCG64State(_Struct):
    state: U128
    inc: U128

    def __post_init__(self) -> None:
        if self.state >= 2**128 or self.inc >= 2**128:
            raise ValueError("a PCG64 state must be below 2**128")


class RngDoc(_Struct):
    """numpy's PCG64 bit_generator.state."""

    bit_generator: Literal["PCG64"]
    state: _PCG64State
    has_uint32: Annotated[int, Meta(ge=0, le=1)]
    uinteger: Annotated[int, Meta(ge=0, lt=2**32)]


class PosteriorDoc(_Struct):
    w: Annotated[list[Annotated[list[Finite], Meta(min_length=1, max_length=D_MAX)]],
                 Meta(min_length=1, max_length=options.SAMPLES_MAX)]
    delta: list[Annotated[float, Meta(ge=0.0, le=FLOAT_MAX)]] | None = None
    beta: list[Annotated[float, Meta(gt=0.0, le=FLOAT_MAX)]] | None = None

    def __post_init__(self) -> None:
        if len({len(row) for row in self.w}) != 1:
            raise ValueError("posterior samples of different dimensions")
        for extra in (self.delta, self.beta):
            if extra is not None and len(extra) != len(self.w):
                raise ValueError("posterior samples of different lengths")


class FinishedDoc(_Struct):
    reason: Annotated[str, Meta(max_length=2000)]
    timestamp: Text
    questions: Annotated[int, Meta(ge=0)]


class QueryDoc(_Struct):
    number: Annotated[int, Meta(ge=1)]
    learner: Method
    method: Method
    pair: tuple[Index, Index]
    features_a: Annotated[list[Finite], Meta(min_length=1, max_length=D_MAX)]
    features_b: Annotated[list[Finite], Meta(min_length=1, max_length=D_MAX)]
    weak: bool
    info_gain: Finite
    value: Finite
    probs: dict[Literal["A", "B", "equal"], Probability]
    cost: Finite
    stop_value: Finite
    answer: Literal["A", "B", "equal"]
    seconds: Annotated[float, Meta(ge=0.0, le=FLOAT_MAX)]
    timestamp: Text
    posterior: PosteriorDoc
    rng: RngDoc
    extra: dict[str, Any] = {}


class _Head(Struct):
    """Just enough to tell the schema and its version (unknown fields allowed)."""

    schema: Any = None
    version: Any = None


class DocumentV1(_Struct):
    """A version-1 file: one JSON document."""

    schema: Literal["easyq.session"]
    version: Literal[1]
    created: Text
    updated: Text
    scene: Text
    config: ConfigDoc
    pool: PoolDoc
    rng: RngDoc
    prior: dict[Method, PosteriorDoc]
    queries: list[QueryDoc]
    meta: dict[str, Any]
    finished: FinishedDoc | None


class HeaderV2(_Struct):
    """Line 1 of a version-2 file."""

    schema: Literal["easyq.session"]
    version: Literal[2]
    created: Text
    scene: Text
    config: ConfigDoc
    pool: PoolDoc
    rng: RngDoc
    prior: dict[Method, PosteriorDoc]
    crc: str = ""


class _Event(Struct, forbid_unknown_fields=True, tag_field="event"):
    at: Text


class AnswerEvent(_Event, tag="answer"):
    """An answered question (with the learner's posterior after it)."""

    query: QueryDoc | None = None
    crc: str = ""


class UndoEvent(_Event, tag="undo"):
    """The last answer (question `number`) taken back."""

    number: Annotated[int, Meta(ge=1)] = 1
    crc: str = ""


class ExtraEvent(_Event, tag="extra"):
    """Items added to answer `number` (the last one), e.g. the study's questionnaire."""

    number: Annotated[int, Meta(ge=1)] = 1
    items: dict[str, Any] = {}
    crc: str = ""


class MetaEvent(_Event, tag="meta"):
    """Session-level data merged into `meta` (the study's participant, ranking, rating)."""

    items: dict[str, Any] = {}
    crc: str = ""


class FinishEvent(_Event, tag="finish"):
    """The session ended (or, with `finished` null, was reopened)."""

    finished: FinishedDoc | None = None
    crc: str = ""


Event = AnswerEvent | UndoEvent | ExtraEvent | MetaEvent | FinishEvent

def _builtin(obj: Any) -> Any:
    """numpy scalars and arrays as the Python values they hold (json.dumps took str subclasses)."""
    import numpy as np

    if isinstance(obj, (np.generic, np.ndarray)):
        return obj.tolist()
    if isinstance(obj, str):
        return str(obj)
    raise NotImplementedError(f"cannot save a {type(obj).__name__} in a session file")


_ENCODER = msgspec.json.Encoder(enc_hook=_builtin)
_HEAD = msgspec.json.Decoder(_Head)
_V1 = msgspec.json.Decoder(DocumentV1, strict=True)
_HEADER = msgspec.json.Decoder(HeaderV2, strict=True)
_EVENT = msgspec.json.Decoder(Event, strict=True)


# ---- reading ---------------------------------------------------------------------------------


def read_bytes(path: Path, limit: int = MAX_BYTES) -> bytes:
    """The bytes of a session file: a regular file of at most `limit` bytes, read without blocking.

    Raises:
        SessionError: missing, not a regular file (a FIFO, a device), too large, unreadable.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise SessionError(f"{path}: no such session file") from None
    except OSError as exc:
        raise SessionError(f"{path}: cannot read ({exc.strerror or exc.__class__.__name__})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise SessionError(f"{path}: not a regular file (a session is a file easyq wrote)")
        if info.st_size > limit:
            raise SessionError(f"{path}: {info.st_size / 2**20:.0f} MiB is larger than a session "
                               f"file can be ({limit // 2**20} MiB)")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                break
            total += len(chunk)
            if total > limit:
                raise SessionError(f"{path}: larger than a session file can be ({limit // 2**20} MiB)")
            chunks.append(chunk)
        return b"".join(chunks)
    except OSError as exc:
        raise SessionError(f"{path}: cannot read ({exc.strerror or exc.__class__.__name__})") from None
    finally:
        os.close(fd)


def load(path: Path | str) -> SessionRecord:
    """Read a session file strictly (version 1 or 2).

    Raises:
        SessionError: one line naming the file and what is wrong with it.
    """
    path = Path(path)
    data = read_bytes(path)
    try:
        return parse(data)
    except SessionError as exc:
        raise SessionError(f"{path}: {exc}") from None


def parse(data: bytes) -> SessionRecord:
    """The record of a session file's bytes (see `load`; messages do not name the file)."""
    if not data.strip():
        raise SessionError("empty file, not a session")
    first, newline, _ = data.partition(b"\n")
    try:
        head = _HEAD.decode(first)
        lines = True
    except msgspec.ValidationError:
        raise SessionError("not an easyq session file") from None
    except (msgspec.DecodeError, RecursionError):
        lines = False  # a version-1 document spans many lines
    try:
        if not lines:
            head = _HEAD.decode(data)
    except msgspec.ValidationError:
        raise SessionError("not an easyq session file") from None
    except (msgspec.DecodeError, RecursionError) as exc:
        raise _not_json(exc, data) from None
    if head.schema != SCHEMA:
        raise SessionError("not an easyq session file")
    version = head.version
    if not isinstance(version, int) or isinstance(version, bool):
        raise SessionError("no schema version")
    if version > VERSION:
        raise SessionError(f"made by a newer easyq (schema version {version}, this one reads "
                           f"up to {VERSION})")
    if version < 1:
        raise SessionError(f"unknown schema version {version}")
    if version == 1:
        if lines and newline and data[len(first) + 1:].strip():
            # one line of a version-1 document followed by more: not what easyq writes
            raise SessionError("not valid JSON, truncated or corrupt (data after the document)")
        record = _from_v1(_decode(_V1, data, ""))
    else:
        record = _from_v2(data)
    check(record)
    return record


def _decode(decoder: msgspec.json.Decoder, data: bytes, where: str) -> Any:
    try:
        return decoder.decode(data)
    except msgspec.ValidationError as exc:
        raise SessionError(f"malformed session{where} ({_short(exc)})") from None
    except (msgspec.DecodeError, RecursionError) as exc:
        raise _not_json(exc, data, where) from None


def _not_json(exc: Exception, data: bytes, where: str = "") -> SessionError:
    if isinstance(exc, RecursionError):
        return SessionError(f"malformed session{where} (nested too deeply)")
    if re.search(rb"[:,\[]\s*-?(NaN|Infinity)\b", data):
        return SessionError(f"holds NaN or Infinity{where}, which no session file can "
                            f"(not valid JSON: {_short(exc)})")
    return SessionError(f"not valid JSON{where}, truncated or corrupt ({_short(exc)})")


def _short(exc: Exception) -> str:
    text = " ".join(str(exc).split()) or exc.__class__.__name__
    return text if len(text) <= 160 else text[:157] + "..."


_CRC = re.compile(rb',"crc":"([0-9a-f]{8})"\}$')


def _line_ok(line: bytes) -> bool:
    """Whether a version-2 line carries the CRC-32 of its bytes before `,"crc":...`."""
    found = _CRC.search(line)
    return bool(found) and zlib.crc32(line[: found.start()]) == int(found.group(1), 16)


def _from_v2(data: bytes) -> SessionRecord:
    lines = data.split(b"\n")
    tail = lines.pop()  # after the last newline: b"" when the file ends with one
    if not lines:
        raise SessionError("truncated: the header line is cut short")
    header_line = lines[0]
    if not _line_ok(header_line):
        raise SessionError("line 1 is corrupt (its checksum does not match)")
    header = _decode(_HEADER, header_line, " (line 1)")
    if header.scene != header.config.scene:
        raise SessionError("scene and config disagree")
    record = SessionRecord(
        config=msgspec.to_builtins(header.config), pool=msgspec.to_builtins(header.pool),
        rng=msgspec.to_builtins(header.rng),
        prior={name: _posterior(p) for name, p in header.prior.items()},
        created=header.created, updated=header.created,
    )
    end = len(header_line) + 1
    for k, line in enumerate(lines[1:], start=2):
        if not _line_ok(line):
            raise SessionError(f"line {k} is corrupt (its checksum does not match)")
        _apply(record, _decode(_EVENT, line, f" (line {k})"), k)
        end += len(line) + 1
    newline = True
    if tail and _line_ok(tail):
        # a complete last line that lost its newline; the next save writes the newline first
        _apply(record, _decode(_EVENT, tail, f" (line {len(lines) + 1})"), len(lines) + 1)
        end += len(tail)
        newline = False
    # else a last line cut short: a save a kill interrupted. Its answer is lost, the others kept.
    record.disk = DiskState(end=end, size=len(data), newline=newline)
    return record


def _apply(record: SessionRecord, event: Event, line: int) -> None:
    """Fold one event into the record."""
    where = f"line {line}"
    last = record.queries[-1].number if record.queries else 0
    if isinstance(event, AnswerEvent):
        if event.query is None:
            raise SessionError(f"{where}: an answer without its question")
        if event.query.number != last + 1:
            raise SessionError(f"{where}: question {event.query.number} follows question {last}")
        record.queries.append(_query(event.query))
    elif isinstance(event, UndoEvent):
        if event.number != last or not last:
            raise SessionError(f"{where}: undoes question {event.number}, the last is {last}")
        record.queries.pop()
        record.finished = None
    elif isinstance(event, ExtraEvent):
        if event.number != last or not last:
            raise SessionError(f"{where}: items for question {event.number}, the last is {last}")
        q = record.queries[-1]
        record.queries[-1] = _replace_extra(q, {**q.extra, **event.items})
    elif isinstance(event, MetaEvent):
        record.meta.update(event.items)
    else:
        record.finished = None if event.finished is None else msgspec.to_builtins(event.finished)
    record.updated = event.at


def _replace_extra(q: QueryRecord, extra: dict[str, Any]) -> QueryRecord:
    from dataclasses import replace

    return replace(q, extra=extra)


def _from_v1(doc: DocumentV1) -> SessionRecord:
    if doc.scene != doc.config.scene:
        raise SessionError("scene and config disagree")
    return SessionRecord(
        config=msgspec.to_builtins(doc.config), pool=msgspec.to_builtins(doc.pool),
        rng=msgspec.to_builtins(doc.rng),
        prior={name: _posterior(p) for name, p in doc.prior.items()},
        queries=[_query(q) for q in doc.queries], meta=doc.meta,
        finished=None if doc.finished is None else msgspec.to_builtins(doc.finished),
        created=doc.created, updated=doc.updated,
    )


def _posterior(doc: PosteriorDoc) -> PosteriorRecord:
    return PosteriorRecord(w=doc.w, delta=doc.delta, beta=doc.beta)


def _query(doc: QueryDoc) -> QueryRecord:
    return QueryRecord(
        number=doc.number, learner=doc.learner, method=doc.method,
        pair=(doc.pair[0], doc.pair[1]), features_a=doc.features_a, features_b=doc.features_b,
        weak=doc.weak, info_gain=doc.info_gain, value=doc.value, probs=dict(doc.probs),
        cost=doc.cost, stop_value=doc.stop_value, answer=doc.answer, seconds=doc.seconds,
        timestamp=doc.timestamp, posterior=_posterior(doc.posterior),
        rng=msgspec.to_builtins(doc.rng), extra=doc.extra,
    )


def check(record: SessionRecord) -> None:
    """The consistency of a decoded record: what the types alone cannot say.

    Raises:
        SessionError: the first inconsistency found.
    """
    from easyq_tui import scenes

    config, pool = record.config, record.pool
    if config.get("trajectories") is not None:
        from easyq_tui.trajectories import RECORDED

        if config["scene"] != RECORDED:
            raise SessionError(f"recorded trajectories with scene {config['scene']!r}")
    elif not scenes.is_locator(config["scene"]):
        raise SessionError(f"unknown scene {config['scene']!r}")
    if not (config["scene"] == pool["scene"]):
        raise SessionError("scene and pool disagree")
    if pool["size"] != config["pool_size"] or pool["seed"] != config["seed"]:
        raise SessionError(f"the pool ({pool['size']}, seed {pool['seed']}) is not the config's "
                           f"({config['pool_size']}, seed {config['seed']})")
    if set(record.prior) != set(config["methods"]):
        raise SessionError(f"learners {sorted(record.prior)} do not match the config's methods")
    learn = config["delta"] == "learn"
    weak = config["query_type"] == "weak"
    dims = set()
    for name, p in record.prior.items():
        _check_posterior(p, learn, f"the prior of {name}")
        dims.add(len(p.w[0]))
    schedule = config["schedule"]
    limit = min(n for n in (config["max_questions"], None if schedule is None else len(schedule),
                            options.QUESTIONS_MAX) if n)
    if len(record.queries) > limit:
        raise SessionError(f"{len(record.queries)} answers, more than the session may ask ({limit})")
    pairs = set()
    for k, q in enumerate(record.queries, start=1):
        where = f"question {k}"
        if q.number != k:
            raise SessionError(f"{where} is numbered {q.number}")
        expected = schedule[k - 1] if schedule is not None else config["methods"][0]
        if q.learner != expected or q.method != q.learner:
            raise SessionError(f"{where} was asked by {q.learner!r}, the config says {expected!r}")
        if q.weak != weak:
            raise SessionError(f"{where}: About Equal {'not ' if weak else ''}offered in a "
                               f"{config['query_type']} session")
        if q.answer == "equal" and not q.weak:
            raise SessionError(f"{where} is answered 'equal' but About Equal was not offered")
        if set(q.probs) != (set(ANSWERS) if q.weak else {"A", "B"}):
            raise SessionError(f"{where}: predicted chances of {sorted(q.probs)}")
        i, j = q.pair
        if i == j or max(i, j) >= pool["size"]:
            raise SessionError(f"{where} has a bad pair {list(q.pair)} for a pool of {pool['size']}")
        key = (min(i, j), max(i, j))
        if key in pairs:
            raise SessionError(f"{where} repeats the pair {list(q.pair)}")
        pairs.add(key)
        if len(q.features_a) != len(q.features_b):
            raise SessionError(f"{where}: options of different dimension")
        dims.add(len(q.features_a))
        _check_posterior(q.posterior, learn, where)
        dims.add(len(q.posterior.w[0]))
    if len(dims) != 1:
        raise SessionError(f"features and samples of different dimensions {sorted(dims)}")
    if record.finished is not None and record.finished["questions"] > len(record.queries):
        raise SessionError("finished after more questions than it holds")


def _check_posterior(p: PosteriorRecord, learned_delta: bool, where: str) -> None:
    if learned_delta != (p.delta is not None):
        raise SessionError(f"{where} {'lacks' if learned_delta else 'has'} samples of delta")
    if p.delta is not None and max(p.delta) > options.DELTA_MAX:
        raise SessionError(f"{where} has a delta above {options.DELTA_MAX:g}")


def dimension(record: SessionRecord) -> int:
    """d, the number of features of the session's questions and samples."""
    first = next(iter(record.prior.values()))
    return len(first.w[0])


# ---- writing ---------------------------------------------------------------------------------


def _line(struct: Struct) -> bytes:
    """One version-2 line: the struct's JSON with `,"crc":"<crc32>"` before its closing brace."""
    body = _ENCODER.encode(struct)
    assert body.endswith(b',"crc":""}'), body[-20:]
    body = body[: -len(b',"crc":""}')]
    return body + b',"crc":"%08x"}\n' % zlib.crc32(body)


def _checked(line: bytes, decoder: msgspec.json.Decoder) -> bytes:
    # Read back what is about to be written: msgspec writes NaN as null, which no reader accepts.
    try:
        decoder.decode(line)
    except (msgspec.ValidationError, msgspec.DecodeError) as exc:
        raise EasyqError(f"refusing to save a session that could not be read back ({_short(exc)})"
                         ) from None
    return line


def _posterior_doc(p: PosteriorRecord) -> PosteriorDoc:
    return PosteriorDoc(w=p.w, delta=p.delta, beta=p.beta)


def _query_doc(q: QueryRecord) -> QueryDoc:
    # Built field by field: dataclasses.asdict would deep-copy the M x d samples (5 ms at M = 100).
    # The line is decoded again before it is written (`_checked`), which validates every field.
    try:
        return QueryDoc(
            number=q.number, learner=q.learner, method=q.method, pair=tuple(q.pair),
            features_a=q.features_a, features_b=q.features_b, weak=q.weak,
            info_gain=q.info_gain, value=q.value, probs=q.probs, cost=q.cost,
            stop_value=q.stop_value, answer=q.answer, seconds=q.seconds, timestamp=q.timestamp,
            posterior=_posterior_doc(q.posterior), rng=msgspec.convert(q.rng, RngDoc),
            extra=q.extra)
    except (msgspec.ValidationError, ValueError) as exc:
        raise EasyqError(f"refusing to save an answer that could not be read back ({_short(exc)})"
                         ) from None


def header_line(record: SessionRecord) -> bytes:
    """Line 1 of the version-2 file."""
    try:
        header = HeaderV2(
            schema=SCHEMA, version=VERSION, created=record.created, scene=record.scene,
            config=msgspec.convert(record.config, ConfigDoc),
            pool=msgspec.convert(record.pool, PoolDoc), rng=msgspec.convert(record.rng, RngDoc),
            prior={name: _posterior_doc(p) for name, p in record.prior.items()},
        )
    except (msgspec.ValidationError, ValueError) as exc:
        raise EasyqError(f"refusing to save a session that could not be read back ({_short(exc)})"
                         ) from None
    return _checked(_line(header), _HEADER)


def answer_line(q: QueryRecord, at: str | None = None) -> bytes:
    """The line of an answered question."""
    return _checked(_line(AnswerEvent(at=at or q.timestamp, query=_query_doc(q))), _EVENT)


def undo_line(number: int) -> bytes:
    return _checked(_line(UndoEvent(at=now(), number=number)), _EVENT)


def extra_line(number: int, items: dict[str, Any]) -> bytes:
    return _checked(_line(ExtraEvent(at=now(), number=number, items=items)), _EVENT)


def meta_line(items: dict[str, Any]) -> bytes:
    return _checked(_line(MetaEvent(at=now(), items=items)), _EVENT)


def finish_line(finished: dict[str, Any] | None) -> bytes:
    try:
        doc = None if finished is None else msgspec.convert(finished, FinishedDoc)
    except msgspec.ValidationError as exc:
        raise EasyqError(f"refusing to save a session end that could not be read back "
                         f"({_short(exc)})") from None
    return _checked(_line(FinishEvent(at=now(), finished=doc)), _EVENT)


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
    instead (`save`). A kill
    during the write leaves the earlier lines intact and this line cut short, which `load` drops.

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


# ---- one writer per file ---------------------------------------------------------------------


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
    removed = []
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
