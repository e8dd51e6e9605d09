"""The session record: a versioned JSON file that holds every answer, saved atomically.

The file is the source of truth of a session: `engine.LoopSession` rebuilds its whole state from
it, so a session survives any crash and can be replayed. The schema is documented in
docs/sessions.md. Loading is strict: a file that is not exactly what this module writes raises
`SessionError` with one line naming the file and the problem, and the file is never touched.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from easyq_tui.atomic import write_atomic
from easyq_tui.errors import SessionError

SCHEMA = "easyq.session"
VERSION = 1
ANSWERS = ("A", "B", "equal")


def now() -> str:
    """The current UTC time, ISO 8601 with seconds."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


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
    """The whole session file."""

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
    _encoded: dict[int, tuple[QueryRecord, str]] = field(default_factory=dict, repr=False,
                                                         compare=False)
    """Each question's JSON text, kept while the record is unchanged (see `encode`)."""

    @property
    def scene(self) -> str:
        return str(self.config["scene"])

    def to_json(self, queries: bool = True) -> dict[str, Any]:
        """The JSON document, keys in a readable order (`queries=False` leaves them out)."""
        return {
            "schema": SCHEMA,
            "version": VERSION,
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


def save(record: SessionRecord, path: Path) -> None:
    """Write the session atomically: a temporary file in the same folder, fsync, rename.

    A crash at any moment leaves either the previous file or the new one, never a mix.
    """
    record.updated = now()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, encode(record).encode("utf-8"))


_QUERIES = "\u0000queries\u0000"


def encode(record: SessionRecord) -> str:
    """The file's text: one line per question, each encoded once and then reused.

    A save after every answer then costs the new question's encoding, not the whole session's
    (a question carries M x d posterior samples).
    """
    lines = []
    for k, q in enumerate(record.queries):
        cached = record._encoded.get(k)
        if cached is None or cached[0] is not q:
            cached = (q, json.dumps(asdict(q), separators=(",", ":"), allow_nan=False))
            record._encoded[k] = cached
        lines.append(cached[1])
    for k in [k for k in record._encoded if k >= len(record.queries)]:
        del record._encoded[k]
    doc = record.to_json(queries=False)
    doc["queries"] = _QUERIES
    head = json.dumps(doc, indent=1, allow_nan=False)
    body = "[\n" + ",\n".join(lines) + "\n ]" if lines else "[]"
    return head.replace(json.dumps(_QUERIES), body, 1)


def load(path: Path) -> SessionRecord:
    """Read a session file strictly.

    Raises:
        SessionError: one line naming the file and what is wrong with it.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SessionError(f"{path}: no such session file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SessionError(f"{path}: cannot read ({exc.__class__.__name__})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SessionError(f"{path}: not valid JSON, truncated or corrupt (line {exc.lineno})") from None
    try:
        return _parse(doc)
    except SessionError as exc:
        raise SessionError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise SessionError(f"{path}: malformed session ({_describe(exc)})") from None


def _describe(exc: Exception) -> str:
    if isinstance(exc, KeyError):
        return f"missing field {exc.args[0]!r}"
    return str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__


def _parse(doc: Any) -> SessionRecord:
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise SessionError("not an easyq session file")
    version = doc.get("version")
    if not isinstance(version, int):
        raise SessionError("no schema version")
    if version > VERSION:
        raise SessionError(f"made by a newer easyq (schema version {version}, this one reads {VERSION})")
    if version < 1:
        raise SessionError(f"unknown schema version {version}")
    config = _dict(doc["config"], "config")
    if doc["scene"] != config.get("scene"):
        raise SessionError("scene and config disagree")
    pool = _dict(doc["pool"], "pool")
    for key in ("scene", "size", "seed", "fingerprint"):
        if key not in pool:
            raise KeyError(f"pool.{key}")
    prior = {str(k): _posterior(v) for k, v in _dict(doc["prior"], "prior").items()}
    queries = [_query(q, k + 1) for k, q in enumerate(_list(doc["queries"], "queries"))]
    for q in queries:
        if q.learner not in prior:
            raise SessionError(f"question {q.number} names an unknown learner {q.learner!r}")
    finished = doc.get("finished")
    if finished is not None:
        _dict(finished, "finished")
    return SessionRecord(
        config=config,
        pool=pool,
        rng=_dict(doc["rng"], "rng"),
        prior=prior,
        queries=queries,
        meta=_dict(doc.get("meta", {}), "meta"),
        finished=finished,
        created=str(doc["created"]),
        updated=str(doc["updated"]),
    )


def _dict(value: Any, name: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise SessionError(f"{name} is not an object")
    return value


def _list(value: Any, name: str) -> list[Any]:
    if not isinstance(value, list):
        raise SessionError(f"{name} is not a list")
    return value


def _floats(value: Any, name: str) -> list[float]:
    out = [float(v) for v in _list(value, name)]
    if not all(math.isfinite(v) for v in out):
        raise SessionError(f"{name} holds a non-finite number")
    return out


def _posterior(doc: Any) -> PosteriorRecord:
    doc = _dict(doc, "posterior")
    w = [_floats(row, "posterior.w") for row in _list(doc["w"], "posterior.w")]
    if not w or len({len(row) for row in w}) != 1:
        raise SessionError("posterior samples are empty or ragged")
    delta = None if doc.get("delta") is None else _floats(doc["delta"], "posterior.delta")
    beta = None if doc.get("beta") is None else _floats(doc["beta"], "posterior.beta")
    for extra in (delta, beta):
        if extra is not None and len(extra) != len(w):
            raise SessionError("posterior samples of different lengths")
    return PosteriorRecord(w=w, delta=delta, beta=beta)


def _query(doc: Any, number: int) -> QueryRecord:
    doc = _dict(doc, f"question {number}")
    if doc["number"] != number:
        raise SessionError(f"question {number} is numbered {doc['number']}")
    answer = doc["answer"]
    if answer not in ANSWERS:
        raise SessionError(f"question {number} has an unknown answer {answer!r}")
    weak = bool(doc["weak"])
    if answer == "equal" and not weak:
        raise SessionError(f"question {number} is answered 'equal' but About Equal was not offered")
    pair = _list(doc["pair"], "pair")
    if len(pair) != 2 or not all(isinstance(i, int) and i >= 0 for i in pair):
        raise SessionError(f"question {number} has a bad pair {pair!r}")
    features_a = _floats(doc["features_a"], "features_a")
    features_b = _floats(doc["features_b"], "features_b")
    if len(features_a) != len(features_b):
        raise SessionError(f"question {number}: options of different dimension")
    return QueryRecord(
        number=number,
        learner=str(doc["learner"]),
        method=str(doc["method"]),
        pair=(pair[0], pair[1]),
        features_a=features_a,
        features_b=features_b,
        weak=weak,
        info_gain=float(doc["info_gain"]),
        value=float(doc["value"]),
        probs={str(k): float(v) for k, v in _dict(doc["probs"], "probs").items()},
        cost=float(doc["cost"]),
        stop_value=float(doc["stop_value"]),
        answer=answer,
        seconds=float(doc["seconds"]),
        timestamp=str(doc["timestamp"]),
        posterior=_posterior(doc["posterior"]),
        rng=_dict(doc["rng"], "rng"),
        extra=_dict(doc.get("extra", {}), "extra"),
    )
