"""What the user study stores in a session: its items after each answer and its session data.

`easyq_tui.study` writes them through `LoopSession.annotate_last` (a `StudyItems` per answer)
and `LoopSession.set_meta` (a `StudyMeta` under the meta key "study"), building each value as
one of these Structs, and reads them back strictly (`read_items`, `read_meta`), so a study file
whose data is not what the study writes is refused with one line naming the bad field.
Every field is optional (UNSET: not given yet; None: given as nothing, e.g. a ranking skipped):
the study fills them in as the participant goes.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, TypeVar

import msgspec
from msgspec import UNSET, Meta, UnsetType

from easyq_tui import options
from easyq_tui.errors import SessionError
from easyq_tui.session.records import Finite, NonNegative, Record, Text
from easyq_tui.vocab import Method

Likert = Annotated[int, Meta(ge=1, le=7)]
"""A 7-point answer (7 = agree)."""
Participant = Annotated[str, Meta(min_length=1, max_length=64)]
Side = Literal["A", "B"]
S = TypeVar("S", bound=Record)


class StudyItems(Record, frozen=True):
    """The two items asked after every answer."""

    easy: Likert | None | UnsetType = UNSET
    """"It was easy to choose between the trajectories ...", 1-7."""
    distinguish: bool | None | UnsetType = UNSET
    """"Can you tell the difference between the options presented?"."""
    items_seconds: NonNegative | None | UnsetType = UNSET
    """Time taken to give both."""


class OptimisedDoc(Record, frozen=True):
    """A trajectory optimised for one learner's reward (`study.OptimisedTrajectory`)."""

    method: Method
    w: Annotated[list[Finite], Meta(min_length=1)]
    pool_index: Annotated[int, Meta(ge=0, lt=options.POOL_MAX)]
    pool_reward: Finite
    controls: Annotated[list[Finite], Meta(min_length=1)]
    reward: Finite
    evaluations: Annotated[int, Meta(ge=0)]


class FinalPair(Record, frozen=True):
    """The final comparison: two optimised trajectories on random sides, and its rating."""

    sides: dict[Side, Method] | UnsetType = UNSET
    """{"A": method, "B": the other method}."""
    trajectories: dict[Method, OptimisedDoc] | UnsetType = UNSET
    rating: Likert | None | UnsetType = UNSET
    """The raw answer to `study.FINAL_ITEM` (7 = A aligns better)."""
    prefers_information: Likert | UnsetType = UNSET
    """The rating with the sides undone (7 = prefers the information-gain trajectory)."""
    seconds: NonNegative | None | UnsetType = UNSET
    answered_at: Text | UnsetType = UNSET
    skipped: Annotated[str, Meta(max_length=2000)] | None | UnsetType = UNSET
    """Why the final pair is not asked (e.g. optimisation intractable)."""

    def __post_init__(self) -> None:
        if isinstance(self.sides, dict) and (set(self.sides) != {"A", "B"}
                                       or self.sides["A"] == self.sides["B"]):
            raise ValueError("the final sides must show each method once, as A and B")
        if isinstance(self.rating, int) and not isinstance(self.sides, dict):
            raise ValueError("a final rating without its sides")


class StudyMeta(Record, frozen=True):
    """The study's session data (meta key "study")."""

    participant: Participant | UnsetType = UNSET
    seed: Annotated[int, Meta(ge=0, le=options.SEED_MAX)] | UnsetType = UNSET
    """The participant's seed (schedule and sides)."""
    questions: Annotated[int, Meta(ge=2, le=options.QUESTIONS_MAX)] | UnsetType = UNSET
    feature_ranking: list[Annotated[int, Meta(ge=0)]] | None | UnsetType = UNSET
    """The participant's order of the features, most important first (indices)."""
    feature_ranking_names: list[Text] | None | UnsetType = UNSET
    ranking_seconds: NonNegative | None | UnsetType = UNSET
    """Time taken to rank the features."""
    final: FinalPair | None | UnsetType = UNSET


def _read(kind: type[S], value: Any, what: str) -> S:
    try:
        return msgspec.convert(value, kind, strict=True)
    except msgspec.ValidationError as exc:
        raise SessionError(f"bad study data ({what}): {exc}") from None


def read_meta(meta: dict[str, Any], key: str = "study") -> StudyMeta:
    """The study data of a session's meta (empty when none is stored yet).

    Raises:
        SessionError: one line naming the bad field.
    """
    return _read(StudyMeta, meta.get(key) or {}, "its data")


def read_items(extra: dict[str, Any], number: int) -> StudyItems:
    """The items stored with answer `number` (empty when not given yet).

    Raises:
        SessionError: one line naming the answer and the bad field.
    """
    return _read(StudyItems, extra, f"the items of question {number}")


def to_json(record: Record) -> dict[str, Any]:
    """A study record as the JSON object stored (UNSET fields left out)."""
    out: dict[str, Any] = msgspec.to_builtins(record)
    return out
