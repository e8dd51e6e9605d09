"""The words of easyq: answers, methods, query types, costs, experiments, and delta.

Every command, the learner, the session file, the viewer and the analysis import these instead
of spelling the strings themselves. Only the standard library is imported here, so `easyq --help`
stays fast and any module may import it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, StrEnum
from typing import Literal

DEFAULT_QUESTIONS = 30
"""Questions per simulated user, and per study participant (the paper's 30)."""
DEFAULT_POOL = 1000
"""Trajectories in a pool (the paper's N)."""
DEFAULT_SAMPLES = 100
"""Posterior samples M."""
DEFAULT_COST = 0.1
"""epsilon of the stopping cost c(Q), bits."""
DEFAULT_DELTA_PRIOR_MAX = 3.0
"""Upper end of a learned delta's uniform prior U[0, max]."""


class Answer(IntEnum):
    """An answer to a pairwise question; the value is the code the likelihood indexes."""

    A = 0
    B = 1
    EQUAL = 2

    @property
    def word(self) -> AnswerWord:
        """How the session file and the screen spell it: "A", "B" or "equal"."""
        return ANSWER_WORDS[self]

    def __str__(self) -> str:
        """Its word, so that a screen showing an answer shows "A", not its code."""
        return ANSWER_WORDS[self]

    @classmethod
    def from_word(cls, word: str) -> Answer:
        """The answer spelled `word` ("A", "B", "equal").

        Raises:
            ValueError: any other word.
        """
        try:
            return _BY_WORD[word]
        except (KeyError, TypeError):
            raise ValueError(f"an answer is A, B or equal, not {word!r}") from None


AnswerWord = Literal["A", "B", "equal"]
"""An answer as the session file and the screen spell it."""
ANSWER_WORDS: dict[Answer, AnswerWord] = {Answer.A: "A", Answer.B: "B", Answer.EQUAL: "equal"}
_BY_WORD: dict[str, Answer] = {w: a for a, w in ANSWER_WORDS.items()}


def answers_of(weak: bool) -> tuple[Answer, ...]:
    """The answers a question offers: A and B, and About Equal when it is weak."""
    return (Answer.A, Answer.B, Answer.EQUAL) if weak else (Answer.A, Answer.B)


class Method(StrEnum):
    """How the next question is chosen (the acquisition function)."""

    INFORMATION = "information"
    """Maximise the expected information gain (paper Eq. 4)."""
    VOLUME = "volume"
    """Maximise the expected volume removal (paper Eq. 1/2)."""
    RANDOM = "random"
    """A uniformly random unasked pair."""
    DISAGREEMENT = "disagreement"
    """The best trajectories of the two posterior samples farthest apart (Katz et al. 2019)."""
    MAX_REGRET = "max-regret"
    """The best trajectories of the two samples with the largest mutual regret (Wilde et al. 2020)."""
    THOMPSON = "thompson"
    """The best trajectories of two random posterior samples (Tucker et al. 2020)."""


class QueryType(StrEnum):
    """Whether About Equal is offered."""

    WEAK = "weak"
    STRICT = "strict"

    @property
    def weak(self) -> bool:
        return self is QueryType.WEAK


class CostKind(StrEnum):
    """c(Q) of the stopping rule (paper Sec. 6)."""

    CONSTANT = "constant"
    """c(Q) = epsilon."""
    INTERPRETABILITY = "interpretability"
    """Eq. 9: epsilon - |psi_i*| + max_{j != i*} |psi_j|, cheaper when one feature dominates."""


class Experiment(StrEnum):
    """The simulated-user experiments of `easyq simulate`."""

    ALIGNMENT = "alignment"
    STOPPING = "stopping"
    ABOUT_EQUAL = "about-equal"
    UNKNOWN_DELTA = "unknown-delta"
    CONTINUOUS = "continuous"
    POOL_SIZE = "pool-size"


def names(enum: type[StrEnum]) -> tuple[str, ...]:
    """The spellings of a StrEnum's members, in order (for argparse choices and messages)."""
    return tuple(m.value for m in enum)


@dataclass(frozen=True)
class Known:
    """The About-Equal threshold delta is known: `value` >= 0 (0 for strict questions)."""

    value: float

    def to_json(self) -> float:
        return self.value

    def __str__(self) -> str:
        return f"{self.value:g}"


@dataclass(frozen=True)
class Learned:
    """delta is learned with the weights, from the prior U[0, prior_max]."""

    prior_max: float = DEFAULT_DELTA_PRIOR_MAX

    def to_json(self) -> Literal["learn"]:
        return "learn"

    def __str__(self) -> str:
        return "learn"


Delta = Known | Learned


def parse_delta(value: float | int | str | Known | Learned, *,
                prior_max: float = DEFAULT_DELTA_PRIOR_MAX) -> Delta:
    """delta as a typed value from its spelling: a number, or "learn".

    Raises:
        ValueError: anything else (the caller words the message for its option).
    """
    if isinstance(value, (Known, Learned)):
        return value
    if value == "learn":
        return Learned(prior_max)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"delta is a number or 'learn', not {value!r}")
    return Known(float(value))
