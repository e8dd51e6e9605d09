"""The question screen's feedback: the hooks `screens/question.py` calls, and the worker's check.

- `mount(screen)` adds the progress header, the focus line and the (hidden) consistency note
  to a screen laid out by `question_layout`.
- `judge_answer(session, record)` runs in the learner worker right after the answer is saved:
  when the answer was unlikely (`explain.unlikely`), it notes so with the answer in the session
  file (`LoopSession.annotate_last`, under `explain.UNLIKELY_KEY`), so the finish screen counts
  it after a resume too. The answer itself is never changed.
- `question_shown`, `answer_saved`, `answer_undone` display (event loop only, no computing
  beyond a few numpy operations over d features and the answered questions).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np
from rich.markup import escape
from textual.screen import Screen

from easyq_tui.explain import (
    UNLIKELY_AFTER,
    UNLIKELY_BELOW,
    UNLIKELY_KEY,
    focus_feature,
    option_spread,
    questions_left,
    unlikely,
)
from easyq_tui.tui.widgets.progress import (
    ConsistencyNote,
    FocusLine,
    ProgressHeader,
    unlikely_text,
)

if TYPE_CHECKING:
    from easyq_tui.engine import Belief, Question
    from easyq_tui.session import QueryRecord
    from easyq_tui.tui.protocols import SessionView


def mount(screen: Screen[Any]) -> None:
    """Add the feedback widgets to a screen of `question_layout` (before its first question)."""
    screen.mount(ProgressHeader(id="progress"), after=screen.query_one("#status"))
    screen.query_one("#question-panel").mount(FocusLine(id="focus"),
                                              after=screen.query_one("#prediction"))
    note = ConsistencyNote(id="consistency")
    note.display = False
    screen.mount(note, after=screen.query_one("#question-panel"))


def unlikely_of(record: QueryRecord) -> dict[str, Any] | None:
    """What the record's note says about an unlikely answer, or None when it was not one."""
    note = record.extra.get(UNLIKELY_KEY)
    return note if isinstance(note, dict) else None


def count_unlikely(records: Sequence[QueryRecord]) -> int:
    """How many answers the person was told were unlikely given the others."""
    return sum(1 for r in records if unlikely_of(r) is not None)


def judge_answer(session: SessionView, record: QueryRecord,
                 prob: float | None = None) -> QueryRecord:
    """Note an unlikely answer in the session file; returns the record to show.

    Runs in the learner worker after `session.answer` saved `record`. The probability is the
    one the posterior gave the answer before it (`record.probs`, or `prob` when given: a
    K-option answer's `learner.order_probability`), the number of answers it rested on those of
    the same learner before it. A failed note does not undo the answer: the returned
    record then carries the note with "saved": False and the error, and only this screen knows.
    """
    if prob is None:
        prob = float(record.probs.get(record.word, math.nan))  # type: ignore[call-overload]
    earlier = sum(1 for r in session.records  # the answers it rested on (skips teach nothing)
                  if r.learner == record.learner and r.number < record.number and not r.skipped)
    if not unlikely(prob, earlier):
        return record
    note: dict[str, Any] = {"probability": round(prob, 4), "threshold": UNLIKELY_BELOW,
                            "after": earlier}
    try:
        session.annotate_last(**{UNLIKELY_KEY: note})
    except Exception as exc:  # noqa: BLE001 - the answer is saved; say the note is not
        failed = {**note, "saved": False, "error": str(exc) or type(exc).__name__}
        return msgspec.structs.replace(record, extra={**record.extra, UNLIKELY_KEY: failed})
    last = session.records[-1]
    return last if last.number == record.number else record


def stopping_gains(records: Sequence[QueryRecord], question: Question) -> tuple[list[float],
                                                                                list[float]]:
    """(gains, costs) of each answered question and of the one on screen, bits.

    The gain is what the stopping rule compares with the cost: r* + c (the best question's
    expected information when the cost is constant), or the asked question's expected
    information when r* was not computed.
    """
    def gain(stop_value: float, cost: float, info_gain: float) -> float:
        return stop_value + cost if math.isfinite(stop_value) else info_gain

    mine = [r for r in records if r.learner == question.learner]
    gains = [gain(float(r.stop_value), float(r.cost), float(r.info_gain)) for r in mine]
    gains.append(gain(question.stop_value, question.cost, question.info_gain))
    return gains, [float(r.cost) for r in mine] + [float(question.cost)]


def question_psi(question: Question) -> np.ndarray:
    """(d,) what the options of a question differ by: φ_A − φ_B, or for K options (a question
    with `option_features` (K, d)) each feature's range over them."""
    options = getattr(question, "option_features", None)
    if options is not None:
        return option_spread(np.asarray(options))
    psi: np.ndarray = np.subtract(question.features_a, question.features_b, dtype=np.float64)
    return psi


def question_shown(screen: Screen[Any], question: Question, belief: Belief,
                   records: Sequence[QueryRecord], limit: int, names: Sequence[str]) -> None:
    """Show the progress and the focus of the question now on screen.

    The header's bits per question are the best question's expected information (r* + c, the
    question on screen's own for information gain), what the stopping rule weighs: a random
    question's own information can be near 0 while asking is still worth it.

    Args:
        screen: The question screen (after `mount`).
        question: The question on screen.
        belief: The belief of its learner (its mean weights pick the focus).
        records: The answered questions.
        limit: The most questions the session asks (`SessionConfig.limit`).
        names: (d,) the scene's feature names.
    """
    gains, costs = stopping_gains(records, question)
    remaining = questions_left(gains, costs, at_most=limit - len(records))
    skipped = sum(1 for r in records if r.skipped)
    screen.query_one(ProgressHeader).show(len(records) - skipped, gains[-1], remaining, skipped)
    learned = belief.n_answers > 0
    psi = question_psi(question)
    mean = np.asarray(belief.mean) if learned else np.zeros_like(psi)
    screen.query_one(FocusLine).show(names[focus_feature(mean, psi)], learned)
    rows = len(names) + 1 + (belief.delta_mean is not None)  # the belief table's header and lines
    screen.call_after_refresh(fit_focus, screen, rows)


def fit_focus(screen: Screen[Any], rows: int) -> None:
    """Hide the focus line when the belief table would lose a line to it; show it when it fits.

    The question screen fits 80×24 with six features (LDS) only without it: the belief panel
    then has exactly its header and six lines. Checked after the layout of each new question,
    so a terminal made taller brings the line back at the next question.

    Args:
        screen: The question screen.
        rows: The lines the belief table needs (its header, one per feature, δ when learned).
    """
    if not screen.is_attached:
        return
    focus = screen.query_one(FocusLine)
    room = screen.query_one("#belief").content_size.height
    if focus.display and room < rows:
        focus.display = False
    elif not focus.display and room - 1 >= rows:
        focus.display = True


def answer_saved(screen: Screen[Any], record: QueryRecord) -> None:
    """After an answer: the consistency note when it was unlikely, else none."""
    note = unlikely_of(record)
    text = browser = None
    if note is not None:
        prob = float(note["probability"])
        text = unlikely_text(record.word, prob)
        browser = unlikely_text(record.word, prob, browser=True)
        if note.get("saved") is False:
            text += ("\n(Your answer is saved; this note could not be saved with it: "
                     f"{escape(str(note.get('error')))}.)")
    screen.query_one(ConsistencyNote).show(text, browser)


def choosing_next(screen: Screen[Any], records: Sequence[QueryRecord]) -> None:
    """An answer is saved and its next question is still to compute: the header counts it (and
    shows no numbers of the question just answered)."""
    skipped = sum(1 for r in records if r.skipped)
    screen.query_one(ProgressHeader).waiting(len(records) - skipped, skipped)


def viewer_status(screen: Screen[Any], status: str) -> str:
    """The viewer's status line for the question shown: after an unlikely answer, the note first."""
    note = screen.query_one(ConsistencyNote).browser
    return status if note is None else f"{note}  \n{status}"


def answer_undone(screen: Screen[Any]) -> None:
    """The last answer was taken back: its note goes with it."""
    screen.query_one(ConsistencyNote).show(None)


def finish_text(records: Sequence[QueryRecord]) -> str | None:
    """The finish screen's line about unlikely answers; None when too few answers to judge."""
    if len(records) <= UNLIKELY_AFTER:
        return None
    n = count_unlikely(records)
    rule = f"under {UNLIKELY_BELOW:.0%} predicted from the answers before it"
    if n == 0:
        return f"None of your answers was unlikely given the others ({rule})."
    if n == 1:
        return f"[b]1[/b] answer was unlikely given the others ({rule}); it is kept as you gave it."
    return f"[b]{n}[/b] answers were unlikely given the others ({rule}); they are kept as you gave them."


__all__ = ["answer_saved", "answer_undone", "count_unlikely", "finish_text", "judge_answer",
           "mount", "question_shown", "viewer_status"]
