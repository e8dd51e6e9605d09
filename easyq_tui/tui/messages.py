"""Past-tense messages between the workers, the screens, the app and the viewer.

Workers run the learner (posterior update, best pair, saving) off the event loop and end by
posting one of these to their screen; handlers only display what a message carries, they
never compute. A screen tells the app what it shows (`QuestionShown`, `PairShown`,
`BestShown`, `AnswersClosed`) and when its part is over (`SessionFinished`, `StepDone`);
messages bubble from the screen to the app, which owns the viewer and the order of screens.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from textual.message import Message

if TYPE_CHECKING:
    from easyq_tui.engine import Belief, Question
    from easyq_tui.session import QueryRecord

# ---- from the person (keys, or the viewer's buttons) ---------------------------------------


@dataclass
class AnswerGiven(Message):
    """The person answered the question on screen (a key, or a button in the viewer)."""

    answer: str
    """"A", "B" or "equal"."""
    source: str = "keyboard"
    """"keyboard" or "viewer"."""


# ---- from the workers -------------------------------------------------------------------


@dataclass
class QuestionReady(Message):
    """The learner chose the next question (None once the session has no more to ask)."""

    question: Question | None
    """The question, or None when the session is finished (or every question is asked)."""
    belief: Belief
    """The belief of the learner that asks it."""
    history: tuple[float, ...]
    """Expected information (bits) of every answered question, in order."""
    costs: tuple[float, ...]
    """The cost c(Q) of every answered question, in order."""
    saved: QueryRecord | None = None
    """The answer just saved, when its next question was ready at once (the lookahead's): one
    message, so both show in one frame instead of `AnswerRecorded`'s frame and then this one's."""


@dataclass
class AnswerRecorded(Message):
    """An answer was added to the session and saved."""

    record: QueryRecord
    """The record as saved."""


@dataclass
class AnswerUndone(Message):
    """The last answer was removed from the session (saved)."""

    record: QueryRecord | None
    """The removed record, or None when there was nothing to undo."""


@dataclass
class ItemsRecorded(Message):
    """The study's two items of the last answered question were saved."""


@dataclass
class SessionFinished(Message):
    """The session was marked finished (saved): the app shows what comes after it."""

    reason: str


@dataclass
class StepDone(Message):
    """A step of the study is over and saved (the ranking, the questions): the app shows the next."""


@dataclass
class BestFound(Message):
    """The pool trajectory that is best under the learned reward."""

    index: int
    features: np.ndarray
    """(d,) its normalised features."""


@dataclass
class FinalReady(Message):
    """The study's final pair is optimised and its sides fixed (saved)."""

    final: dict[str, Any]
    """The study meta's "final" dict (its trajectories and sides)."""
    features_a: np.ndarray
    """(d,) normalised features of the trajectory shown as A."""
    features_b: np.ndarray
    """(d,) of B."""


@dataclass
class LearnerFailed(Message):
    """A worker raised; the message is shown and the session stays as last saved."""

    error: str


# ---- from the screens to the app (the viewer shows what the terminal shows) ---------------


@dataclass
class QuestionShown(Message):
    """A question is on screen and takes answers: the viewer shows its options, buttons on."""

    question: Question
    title: str
    """The viewer's title line."""
    status: str
    """The viewer's status line."""
    details: bool = True
    """Also send the options' features and the predicted chances (not in the blind study)."""


@dataclass
class PairShown(Message):
    """Two trajectories are on screen read-only (replay, the study's final pair), buttons off."""

    a: int | np.ndarray
    """Option A: a pool index, or (z,) controls."""
    b: int | np.ndarray
    """Option B, the same way."""
    title: str
    status: str
    weak: bool = False
    more: tuple[int, ...] = ()
    """Pool indices of options C (and D) of a question of K > 2 options."""


@dataclass
class BestShown(Message):
    """The finish screen shows the best pool trajectory: the viewer plays it, buttons off."""

    index: int
    title: str
    status: str


@dataclass
class AnswersClosed(Message):
    """The screen takes no answers now (busy, the study's items, the end): buttons off."""

    status: str | None = None
    """The viewer's new status line, or None to keep it."""


# ---- from the viewer's thread to the app ----------------------------------------------------


@dataclass
class ViewerStarted(Message):
    """The viewer's server runs."""

    url: str
    """Its address, exactly as the viewer gives it."""
    warning: str | None
    """The "visible on the network" line, or None on a loopback address."""


@dataclass
class ViewerFailed(Message):
    """A call to the viewer raised; the terminal goes on without (`fatal`) or with it."""

    error: str
    fatal: bool = False
    """The viewer could not start: the app drops it."""
