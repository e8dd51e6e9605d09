"""Past-tense messages between the session's workers, the viewer and the screens.

Workers run the learner (posterior update, best pair) off the event loop and end by posting
one of these; handlers only display what a message carries, they never compute.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from textual.message import Message


@dataclass
class AnswerGiven(Message):
    """The person answered the question on screen (a key, or a button in the viewer)."""

    answer: str
    """"A", "B" or "equal"."""
    source: str = "keyboard"
    """"keyboard" or "viewer"."""


@dataclass
class QuestionReady(Message):
    """The learner chose the next question (None once the session has no more to ask)."""

    question: Any
    """`engine.Question`, or None when the session is finished."""
    belief: Any
    """`engine.Belief` of the learner that asks it."""
    history: tuple[float, ...]
    """Expected information (bits) of every answered question, in order."""
    costs: tuple[float, ...]
    """The cost c(Q) of every answered question, in order."""


@dataclass
class AnswerRecorded(Message):
    """An answer was added to the session and saved."""

    record: Any
    """`session.QueryRecord` as saved."""


@dataclass
class AnswerUndone(Message):
    """The last answer was removed from the session (saved)."""

    record: Any
    """The removed `session.QueryRecord`, or None when there was nothing to undo."""


@dataclass
class SessionFinished(Message):
    """The session was marked finished (saved)."""

    reason: str


@dataclass
class BestFound(Message):
    """The pool trajectory that is best under the learned reward."""

    index: int
    features: Any
    """(d,) its normalised features."""


@dataclass
class LearnerFailed(Message):
    """A worker raised; the message is shown and the session stays as last saved."""

    error: str
