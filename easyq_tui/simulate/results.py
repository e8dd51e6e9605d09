"""Run records and the results file: `RunRecord`, writing, checkpoints and `--resume`.

A results file (`FORMAT`) is one JSON object {"format", "meta", "analysis", "runs"}; a checkpoint
(`partial.json`) has no analysis. Each run is a `RunRecord`: its identity (the `RunSpec` minus
the seeds) and its per-question series. Records are frozen msgspec Structs decoded strictly, so a
kept run is complete or refused with the reason; encoding keeps the field order and the number
spelling of the file that was read, so a file resumed and written again is unchanged byte for
byte (the published `docs/results/*/runs.json.gz` included).
"""

from __future__ import annotations

import gzip
import json
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Generic, TypeVar

import msgspec

from easyq_tui.atomic import write_atomic
from easyq_tui.errors import EasyqError
from easyq_tui.simulate.spec import RunSpec, Variant
from easyq_tui.vocab import DEFAULT_DELTA_PRIOR_MAX, Answer, Experiment, Method, QueryType

FORMAT = "easyq-simulate/1"

PoolPair = tuple[int, int]
"""A question on a pool: the indices (i, j) of trajectories A and B."""
ControlPair = tuple[list[float], list[float]]
"""A question of the continuous experiment: the control vectors (u_A (z,), u_B (z,))."""
P = TypeVar("P", PoolPair, ControlPair)

Bit = Annotated[int, msgspec.Meta(ge=0, le=1)]
Key = tuple[str, str, str, str, int]


class RunIdentity(msgspec.Struct, frozen=True, kw_only=True):
    """Which run a record is: its `RunSpec` without the seeds (the file's meta holds the seed).

    `delta_prior_max` is absent from files written before it existed (then the prior was U[0, 3]).
    """

    experiment: Experiment
    scene: str
    method: Method
    query_type: QueryType
    user: Annotated[int, msgspec.Meta(ge=0)]
    queries: Annotated[int, msgspec.Meta(ge=1)]
    pool_size: int
    variant: str
    n_samples: int
    delta_prior_max: float | msgspec.UnsetType = msgspec.UNSET

    @property
    def key(self) -> Key:
        """The `RunSpec.key` of this run."""
        return (self.scene, self.method, self.query_type, self.variant, self.user)

    @property
    def prior_max(self) -> float:
        return DEFAULT_DELTA_PRIOR_MAX if self.delta_prior_max is msgspec.UNSET \
            else float(self.delta_prior_max)

    def same_settings(self, spec: RunSpec) -> bool:
        """Whether this run was made with `spec`'s settings (its key aside)."""
        return (self.experiment, self.queries, self.pool_size, self.n_samples, self.prior_max) \
            == (spec.experiment, spec.queries, spec.pool_size, spec.n_samples, spec.delta_prior_max)

    @property
    def name(self) -> str:
        """How messages name the run: "lds information weak user 1"."""
        return " ".join(str(k) for k in self.key[:4] if k) + f" user {self.user}"


class RunRecord(RunIdentity, Generic[P], frozen=True, kw_only=True, forbid_unknown_fields=True,
                omit_defaults=True):
    """One finished run: its identity, the true user, and one entry per question.

    Attributes:
        true_w: (d,) the simulated user's true weights.
        true_delta: its About-Equal threshold.
        prior_alignment: alignment m of the prior samples.
        alignment: m after each answer.
        wrong: 1 when the answer contradicts the true reward (About Equal never is).
        about_equal: 1 when the answer was About Equal.
        answer: the answers.
        info_gain: information gain (bits, Eq. 4) of the asked question under the posterior it
            was asked from.
        value: the method's objective of the asked question (stopping: the stop value r*).
        pair: the questions (`PoolPair`, or `ControlPair` for "continuous").
        search_seconds: pool-size: wall seconds choosing the pair.
        seconds: pool-size: wall seconds of the whole question (search, answer, update).
        stop_value: stopping: r* = max_Q [IG(Q) - c(Q)] with epsilon = 0.
        cost: stopping: c(Q) of the asked question with epsilon = 0.
        delta_mean: learned delta: the posterior mean of delta after each answer.
    """

    true_w: list[float]
    true_delta: float
    prior_alignment: float
    alignment: list[float]
    wrong: list[Bit]
    about_equal: list[Bit]
    answer: list[Answer]
    info_gain: list[float]
    value: list[float]
    pair: list[P]
    search_seconds: list[float] | None = None
    seconds: list[float] | None = None
    stop_value: list[float] | None = None
    cost: list[float] | None = None
    delta_mean: list[float] | None = None

    def __post_init__(self) -> None:
        # msgspec turns a ValueError here into a ValidationError on decoding
        wanted = series_names(self.experiment, self.query_type, self.variant)
        for name in SERIES:
            series = getattr(self, name)
            if name not in wanted:
                if series is not None:
                    raise ValueError(f"{name} does not belong to {self.experiment} runs")
            elif series is None:
                raise ValueError(f"no {name}")
            elif len(series) != self.queries:
                raise ValueError(f"{name} is not a list of {self.queries}")


BASE_SERIES = ("alignment", "wrong", "about_equal", "answer", "info_gain", "value", "pair")
SERIES = BASE_SERIES + ("search_seconds", "seconds", "stop_value", "cost", "delta_mean")
"""Every per-question list a record may hold, in the record's order."""


def series_names(experiment: str, query_type: str, variant: str) -> tuple[str, ...]:
    """The names of the per-question lists of a run of (experiment, query_type, variant)."""
    names: tuple[str, ...] = BASE_SERIES
    if experiment == Experiment.POOL_SIZE:
        names += ("search_seconds", "seconds")
    if experiment == Experiment.STOPPING:
        names += ("stop_value", "cost")
    if (experiment == Experiment.UNKNOWN_DELTA and query_type == QueryType.WEAK
            and variant == Variant.LEARN):
        names += ("delta_mean",)
    return names


AnyRecord = RunRecord[PoolPair] | RunRecord[ControlPair]


def record_type(experiment: str) -> type[AnyRecord]:
    """The record type of an experiment's runs (its questions are pool pairs or controls)."""
    return RunRecord[ControlPair] if experiment == Experiment.CONTINUOUS else RunRecord[PoolPair]


def in_plan_order(specs: Sequence[RunSpec], done: Mapping[Key, AnyRecord]) -> list[AnyRecord]:
    """The run records of `done` (by key) that `specs` plans, in the plan's order."""
    return [done[s.key] for s in specs if s.key in done]


def to_json(runs: Sequence[AnyRecord]) -> list[dict[str, Any]]:
    """The records as JSON-able dicts (field order kept; absent series left out)."""
    return [msgspec.to_builtins(r) for r in runs]


def document_text(doc: dict[str, Any]) -> str:
    """A results document as written: compact JSON (runs as `to_json`)."""
    return json.dumps(doc, separators=(",", ":"))


def write_checkpoint(runs: Sequence[AnyRecord], out: str | Path, settings: dict[str, Any]) -> Path:
    """Save the finished runs so far (out/partial.json), so a crash loses little (`--resume` it)."""
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT, "meta": settings, "runs": to_json(runs)}
    write_atomic(path / "partial.json", document_text(doc).encode())
    return path / "partial.json"


RESUME_SETTINGS = ("experiment", "seed", "queries", "pool", "samples")
"""The settings (meta keys, as `settings`) every kept run must share with the resuming command."""


def load_resume(path: str | Path, settings: Mapping[str, Any], specs: Sequence[RunSpec],
                widen: str) -> tuple[dict[Key, AnyRecord], dict[str, Any]]:
    """The runs of an earlier results file that this command would make, by key, and its meta.

    Every run in the file must belong to this command's plan with the same settings and be
    complete, so that writing the merged results can never drop a saved run.

    Args:
        path: results.json, partial.json or a .json.gz of them.
        settings: the command's `RESUME_SETTINGS` (pool is checked per run for pool-size).
        specs: the command's plan.
        widen: the options that would make the plan cover more runs (for the message).

    Raises:
        EasyqError: one line saying why the file cannot be resumed.
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise EasyqError(f"cannot read --resume {path}: {exc.strerror or exc}") from None
    try:
        if raw[:2] == b"\x1f\x8b":
            raw = gzip.decompress(raw)
        doc = json.loads(raw)
    except (ValueError, EOFError, OSError, zlib.error):  # gzip.BadGzipFile is an OSError
        raise EasyqError(f"--resume {path} is not JSON (or a damaged .gz)") from None
    if not (isinstance(doc, dict) and doc.get("format") == FORMAT and isinstance(doc.get("runs"), list)
            and isinstance(doc.get("meta"), dict)):
        raise EasyqError(f"--resume {path} is not an easyq simulate results file ({FORMAT} with meta)")
    meta: dict[str, Any] = doc["meta"]
    experiment = settings["experiment"]
    for name in RESUME_SETTINGS:
        if name == "pool" and experiment == Experiment.POOL_SIZE:
            continue  # each run's own pool_size is checked against the plan below
        if meta.get(name) != settings[name]:
            flag = "--experiment" if name == "experiment" else f"--{name}"
            raise EasyqError(f"--resume {path} was run with {flag} {meta.get(name)}, "
                             f"this command has {flag} {settings[name]}")
    planned = {s.key: s for s in specs}
    kind = record_type(experiment)
    kept: dict[Key, AnyRecord] = {}
    for run in doc["runs"]:
        try:
            ident = msgspec.convert(run, RunIdentity)
        except msgspec.ValidationError as exc:
            raise EasyqError(f"--resume {path} holds a run without its settings ({exc})") from None
        spec = planned.get(ident.key)
        if spec is None:
            raise EasyqError(f"--resume {path} holds runs this command would not make (first: "
                             f"{ident.name}); widen {widen}")
        if not ident.same_settings(spec):
            raise EasyqError(f"--resume {path}: run {ident.name} has other settings")
        try:
            kept[ident.key] = msgspec.convert(run, kind)
        except msgspec.ValidationError as exc:
            raise EasyqError(f"--resume {path}: run {ident.name} is incomplete ({exc})") from None
    return kept, meta


def from_json(runs: Sequence[Any], experiment: str) -> list[AnyRecord]:
    """Run records from their JSON form (as in a results file), decoded strictly.

    Raises:
        msgspec.ValidationError: a run that is not a complete record.
    """
    kind = record_type(experiment)
    return [msgspec.convert(r, kind) for r in runs]
