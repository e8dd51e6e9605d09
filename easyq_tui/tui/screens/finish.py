"""The finish screen: what the robot learned, in words, and the trajectory it would now pick.

The best trajectory is found in a learner worker (`BestFound`); the screen then tells the app
(`BestShown`), which plays it in the viewer.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from rich.table import Table
from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical, VerticalScroll
from textual.widgets import Footer, Static

from easyq_tui.tui import feedback
from easyq_tui.tui.messages import BestFound, BestShown, LearnerFailed
from easyq_tui.tui.screens.base import SessionScreen
from easyq_tui.tui.text import (
    COLOR_W_NEG,
    COLOR_W_POS,
    CREDIBLE,
    LESS_IS_BETTER,
    MORE_IS_BETTER,
    signed_bar,
    weights_in_words,
    with_unit,
)
from easyq_tui.tui.workers import LEARNER, guarded

if TYPE_CHECKING:
    from easyq_tui.tui.protocols import SessionView


VERDICT_NOTE = f"more/less is better: {CREDIBLE:.0%} sure of the sign"
"""The finish table's footnote: the rule behind its words (`text.weight_verdict`)."""


def learned_table(names: Sequence[str], w: np.ndarray) -> Table:
    """The learned weights from most to least important, each with a verdict.

    Args:
        names: (d,) feature names.
        w: (M, d) posterior samples of w (`text.weight_verdict` judges each column).

    Returns:
        A Rich table: feature, bar, mean ± spread of w/|w|, what it means.
    """
    table = Table(box=None, expand=True, padding=(0, 1), show_edge=False)
    table.add_column("feature", no_wrap=True, overflow="ellipsis", ratio=1)
    table.add_column("less │ more", no_wrap=True, width=13)
    table.add_column("weight ± sd", justify="right", no_wrap=True)
    table.add_column("what it means", no_wrap=True, overflow="ellipsis")
    for name, weight, spread, phrase in weights_in_words(names, w):
        style = {MORE_IS_BETTER: COLOR_W_POS, LESS_IS_BETTER: COLOR_W_NEG}.get(phrase, "dim")
        table.add_row(
            name,
            signed_bar(weight, 1.0, 6),
            f"{weight:+.2f}±{spread:.2f}",
            Text(phrase, style=style),
        )
    return table


def summary_text(n_questions: int, reason: str | None, delta: tuple[float, float] | None,
                 skips: int = 0) -> str:
    """How many questions were answered (and how many skipped) and why the session stopped."""
    plural = "question" if n_questions == 1 else "questions"
    lines = [f"You answered [b]{n_questions}[/b] {plural}."]
    if skips:
        lines[0] = (f"You answered [b]{n_questions - skips}[/b] of {n_questions} {plural}; "
                    f"[b]{skips}[/b] you could not tell (skipped, nothing learned from "
                    f"{'it' if skips == 1 else 'them'}).")
    lines.append(f"Stopped because {reason}." if reason else "The session was not finished.")
    if delta is not None:
        lines.append(
            f"Your About-Equal threshold: δ ≈ {delta[0]:.2f} ± {delta[1]:.2f} "
            "(how close two options must be for you to call them equal)."
        )
    return "\n".join(lines)


def best_text(names: Sequence[str], index: int, raw: np.ndarray, units: Sequence[str]) -> str:
    """The pool trajectory best under the learned reward, with its features as measured.

    Args:
        names: (d,) feature names.
        index: The trajectory's index in the pool.
        raw: (d,) its raw features.
        units: (d,) their units ("" for none).
    """
    values = ", ".join(
        f"{n} {with_unit(float(v), u)}" for n, v, u in zip(names, raw, units, strict=True)
    )
    return f"The pool's best trajectory under what you taught it: [b]#{index}[/b]\n{values}"


def posterior_w(session: SessionView) -> np.ndarray:
    """(M, d) the posterior samples of w of the session's first learner (what `belief` shows)."""
    return np.asarray(session.samples[session.config.methods[0]].w, dtype=np.float64)


class FinishScreen(SessionScreen):
    """What was learned, the number of questions, why it stopped, the best trajectory."""

    BINDINGS = [
        Binding("r", "app.replay_viewer", "Replay best"),
        Binding("question_mark", "help", "Help", key_display="?"),
    ]

    def __init__(self, session: SessionView) -> None:
        """Args:
        session: The finished (or quit) `engine.LoopSession`.
        """
        super().__init__()
        self.session = session
        self.names = tuple(session.scene.feature_names)
        self.best: int | None = None

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="finish-body"):
            yield Static(id="finish-summary")
            with Vertical(id="learned"):
                yield Static(id="learned-table")
            yield Static("Finding the best trajectory…", id="best")
            yield Static(id="finish-hint")
        yield Footer()

    def on_mount(self) -> None:
        session = self.session
        belief = session.belief()
        delta = None
        if belief.delta_mean is not None:
            delta = (float(belief.delta_mean), float(belief.delta_std or 0.0))
        summary = summary_text(len(session.records), session.stop_reason, delta,
                               sum(1 for r in session.records if r.answer is None))
        consistency = feedback.finish_text(session.records)
        if consistency is not None:
            summary += "\n" + consistency
        self.query_one("#finish-summary", Static).update(summary)
        learned = self.query_one("#learned")
        learned.border_title = "What the robot learned you want"
        learned.border_subtitle = VERDICT_NOTE
        self.query_one("#learned-table", Static).update(
            learned_table(self.names, posterior_w(session))
        )
        self.query_one("#finish-hint", Static).update(
            f"Saved to {session.path}\nReplay it with: easyq replay {session.path}   ·   q quits"
        )
        self.find_best()

    @work(thread=True, exclusive=True, group=LEARNER, exit_on_error=False)
    def find_best(self) -> None:
        """The pool trajectory with the highest reward under the posterior mean."""

        def job() -> None:
            index = int(self.session.best_index())
            self.post_message(BestFound(index, np.asarray(self.session.pool.features[index])))

        guarded(self, job)

    @on(BestFound)
    def show_best(self, message: BestFound) -> None:
        self.best = message.index
        scene = self.session.scene
        raw = scene.raw_from_normalised(message.features)
        text = best_text(self.names, message.index, raw, scene.feature_units)
        if self.shell.has_viewer:
            text += "\n(playing in the 3D view; r replays it)"
        self.query_one("#best", Static).update(text)
        self.post_message(BestShown(message.index,
                                    f"The best trajectory under what you taught it (#{message.index})",
                                    "The session is finished; its answers are saved."))

    @on(LearnerFailed)
    def best_failed(self, message: LearnerFailed) -> None:
        self.query_one("#best", Static).update(f"Could not find the best trajectory: {message.error}")

    def action_help(self) -> None:
        from easyq_tui.tui.screens.help import HelpScreen

        self.app.push_screen(HelpScreen())
