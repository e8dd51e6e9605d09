"""The viewer's side panel: the question, its answer buttons, playback, and what the features mean.

`QuestionPanel` builds viser's GUI once per server (three folders: "Question", "Playback",
"What the features measure") and afterwards only sets contents, visibility and values. The text
of the panel comes from pure functions (`feature_panel`, `chance_text`, `options_legend`,
`moments_text`, `question_focus`). Commands add their own folders below it through
`Viewer.add_panel`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from easyq_tui.viewer.moments import key_feature
from easyq_tui.viewer.tracks import LABELS
from easyq_tui.vocab import Answer

LEGEND = "**A** (blue) is on the left, **B** (orange) on the right."
WAITING = "**Waiting for the first question...**"
SPEEDS = (0.25, 0.5, 1.0, 2.0)
COLOR_WORDS = {"A": "blue", "B": "orange", "C": "pink", "D": "cyan"}
"""Option position -> the name of its colour (tracks.TINTS)."""
EQUAL = Answer.EQUAL.word
BUTTONS: dict[str, tuple[str, Any]] = {
    "A": ("Prefer A", "blue"),
    "B": ("Prefer B", "orange"),
    "C": ("Prefer C", "pink"),
    "D": ("Prefer D", "cyan"),
    EQUAL: ("About equal", "gray"),
}
"""Button key (an option position's letter, or "equal") -> (label, colour)."""
JUMP = "Jump to key moment"


def question_focus(
    features_a: np.ndarray, features_b: np.ndarray, weights: np.ndarray | None = None
) -> int:
    """The feature a question is mostly about.

    With the robot's mean weights, the feature whose term |w_k (phi_A,k - phi_B,k)| of the
    reward difference is largest; without, the largest normalised |phi_A,k - phi_B,k|
    (moments.key_feature for two options).

    Args:
        features_a: (d,) normalised features of A.
        features_b: (d,) normalised features of B.
        weights: (d,) posterior mean weights, or None.

    Returns:
        The feature index.
    """
    return key_feature(np.stack([features_a, features_b]), weights)


def _number(x: float) -> str:
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.1e}"


def feature_panel(
    scene: Any,
    features: Sequence[np.ndarray] | None,
    focus: int | None,
    labels: Sequence[str] = LABELS[:2],
) -> str:
    """Markdown: one line per feature with what it measures and its unit, each option's value.

    The raw values are shown when the scene can undo the normalisation (`raw_from_normalised`)
    and names each raw quantity with its unit (`feature_phrase(k)`, or `feature_units`);
    otherwise the normalised values, said to be so.

    Args:
        scene: the Scene (feature_names; optional feature_phrase, feature_units,
            raw_from_normalised).
        features: (d,) normalised features of each option (A, B, ...), or None for names only.
        focus: index of the feature the question is mostly about, or None.
        labels: the options' labels, one per features row.
    """
    names = tuple(getattr(scene, "feature_names", ()))
    phrase = getattr(scene, "feature_phrase", None)
    units = getattr(scene, "feature_units", None)
    values: list[np.ndarray] | None = None
    raw = False
    if features is not None:
        values = [np.asarray(f, dtype=float) for f in features]
        to_raw = getattr(scene, "raw_from_normalised", None)
        if callable(to_raw) and (callable(phrase) or units is not None):
            values = [np.asarray(to_raw(f), dtype=float) for f in values]
            raw = True
    lines = []
    if focus is not None:
        lines.append(f"This question is mostly about **{names[focus]}** (▶).")
        lines.append("")
    for k, name in enumerate(names):
        what = ""
        if callable(phrase):
            what = str(phrase(k))
        elif units is not None and units[k]:
            what = f"in {units[k]}"
        head = f"▶ **{name}**" if k == focus else f"**{name}**"
        line = f"{head}: {what}" if what else head
        if values is not None:
            line += "".join(f" · {label} {_number(v[k])}" for label, v in zip(labels, values, strict=True))
        lines.append(f"- {line}")
    if values is not None and not raw:
        lines.append("")
        lines.append("Values are divided by each feature's spread over random trajectories.")
    return "\n".join(lines)


def answer_probs(probs: Mapping[Any, float] | None) -> dict[Answer, float] | None:
    """Predicted answer chances keyed by Answer; keys may be Answers or their words."""
    if probs is None:
        return None
    return {k if isinstance(k, Answer) else Answer.from_word(k): float(v) for k, v in probs.items()}


def chance_text(
    probs: Mapping[Any, float] | None, weak: bool, labels: Sequence[str] | None = None
) -> str:
    """'The robot's guess of your answer: A 62 % · B 30 % · about equal 8 %'.

    Args:
        probs: chance of each answer (keys: Answer or "A" / "B" / "equal"; with `labels`,
            the option labels), or None.
        weak: whether About Equal is offered (then its chance is shown even if absent).
        labels: the options of a question of three or four: their chance of being the best
            is shown, in this order.
    """
    if not probs:
        return ""
    if labels is not None and len(labels) > 2:
        parts = [f"{label} {100 * float(probs.get(label, 0.0)):.0f} %" for label in labels]
        return "The robot's guess of the best: " + " · ".join(parts)
    p = answer_probs(probs) or {}
    parts = [f"A {100 * p.get(Answer.A, 0.0):.0f} %", f"B {100 * p.get(Answer.B, 0.0):.0f} %"]
    if weak or Answer.EQUAL in p:
        parts.append(f"about equal {100 * p.get(Answer.EQUAL, 0.0):.0f} %")
    return "The robot's guess of your answer: " + " · ".join(parts)


def options_legend(labels: Sequence[str], direction: str) -> str:
    """'From left to right: **A** (blue), **B** (orange), **C** (pink).'

    Args:
        labels: the options' labels, in layout order.
        direction: how the layout reads on screen, e.g. "left to right".
    """
    parts = [f"**{label}** ({COLOR_WORDS[LABELS[i]]})" for i, label in enumerate(labels)]
    return f"From {direction}: " + ", ".join(parts) + "."


def moments_text(moments: Sequence[float], feature: str | None) -> str:
    """What the key-moment marks on the time slider are, with their times in seconds."""
    if not moments or feature is None:
        return ""
    times = ", ".join(f"{t:.1f} s" for t in moments)
    many = "moments" if len(moments) > 1 else "moment"
    order = ", the largest difference first" if len(moments) > 1 else ""
    return (
        f"Key {many} (marked on the time slider{order}): **{times}**, where the options "
        f"differ most in **{feature}**."
    )


class QuestionPanel:
    """The viewer's own GUI folders on one server; every callback runs on viser's threads.

    Args:
        gui: the server's `viser.GuiApi`.
        scene: read for `view_legend`, `view_note` and the feature panel.
        on_answer: a button was pressed, with its key ("A" .. "D" by option position, or
            "equal").
        on_play: the Play checkbox was set by a browser.
        on_seek: the time slider was moved by a browser (seconds).
        on_speed: a speed was picked by a browser (1.0 = real time).
        on_replay: "Replay from start" was pressed.
        on_moment: "Jump to key moment" was pressed.
        playing: the checkbox's first value.
        speed: the dropdown's first value, one of SPEEDS.
        status: the status line's first text.
    """

    def __init__(
        self,
        gui: Any,
        scene: Any,
        *,
        on_answer: Callable[[str], None],
        on_play: Callable[[bool], None],
        on_seek: Callable[[float], None],
        on_speed: Callable[[float], None],
        on_replay: Callable[[], None],
        on_moment: Callable[[], object] | None = None,
        playing: bool,
        speed: float,
        status: str,
    ) -> None:
        self.scene = scene
        # A fixed side panel keeps the 3D view (framed by the scene's camera) uncovered;
        # no share button: it would open a public tunnel to this machine.
        gui.configure_theme(control_width="small", show_share_button=False)
        gui.main_panel.dock_right()
        g: dict[str, Any] = {}
        self.handles = g
        """The panel's handles: "title", "legend", "chance", "status", "A" .. "D", "equal",
        "play", "time", "speed", "replay", "moment", "moments", "features" (and "note")."""
        with gui.add_folder("Question"):
            g["title"] = gui.add_markdown(WAITING)
            g["legend"] = gui.add_markdown(getattr(scene, "view_legend", None) or LEGEND)
            g["chance"] = gui.add_markdown("", visible=False)
            g["status"] = gui.add_markdown(status)
            for key, (label, color) in BUTTONS.items():
                g[key] = gui.add_button(label, color=color, visible=False)
        for key in BUTTONS:
            g[key].on_click(lambda _event, key=key: on_answer(key))
        with gui.add_folder("Playback"):
            g["play"] = gui.add_checkbox("Play", initial_value=playing)
            g["time"] = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            g["moment"] = gui.add_button(JUMP, visible=False)
            g["moments"] = gui.add_markdown("", visible=False)
            g["speed"] = gui.add_dropdown(
                "Speed", [f"{s:g}x" for s in SPEEDS], initial_value=f"{speed:g}x"
            )
            g["replay"] = gui.add_button("Replay from start")
        # Only a browser's changes are reported: the viewer's own assignments come back too.
        def played(e: Any) -> None:
            if e.client is not None:
                on_play(bool(e.target.value))

        def seeked(e: Any) -> None:
            if e.client is not None:
                on_seek(e.target.value)

        def sped(e: Any) -> None:
            if e.client is not None:
                on_speed(float(e.target.value[:-1]))

        g["play"].on_update(played)
        g["time"].on_update(seeked)
        g["speed"].on_update(sped)
        g["replay"].on_click(lambda _e: on_replay())
        if on_moment is not None:
            g["moment"].on_click(lambda _e: on_moment())
        with gui.add_folder("What the features measure"):
            note = getattr(scene, "view_note", None)
            if note:
                g["note"] = gui.add_markdown(note)
            g["features"] = gui.add_markdown(feature_panel(scene, None, None))
            g["features"].visible = bool(getattr(scene, "feature_names", ()))

    def show(
        self,
        mode: str,
        *,
        title: str,
        weak: bool,
        features: Sequence[np.ndarray] | None,
        focus: int | None,
        probs: Mapping[Any, float] | None,
        duration: float,
        labels: Sequence[str] = LABELS[:2],
        legend: str | None = None,
        moments: Sequence[float] = (),
    ) -> None:
        """What is shown: "rest" (no question yet), "pair" (a question of K options) or "single".

        Args:
            labels: the options' labels (K of them).
            legend: replaces the scene's legend (a question of three or four options).
            moments: key moments, seconds, marked on the time slider (the focus feature's).
        """
        g = self.handles
        pair = mode == "pair"
        g["title"].content = WAITING if mode == "rest" else f"**{title}**"
        g["legend"].content = legend or getattr(self.scene, "view_legend", None) or LEGEND
        g["legend"].visible = pair
        g["chance"].content = chance_text(probs, weak, labels) if pair else ""
        g["chance"].visible = pair and bool(probs)
        g["features"].content = feature_panel(
            self.scene, features if pair else None, focus if pair else None, labels
        )
        g["time"].value = 0.0
        g["time"].max = max(round(duration, 2), 0.01)
        self.set_moments(moments if pair else (), focus)

    def set_moments(self, moments: Sequence[float], focus: int | None) -> None:
        """Mark the key moments (seconds) of the focus feature on the time slider, list them,
        and show the button that jumps there; none hides both."""
        g = self.handles
        names = tuple(getattr(self.scene, "feature_names", ()))
        shown = tuple(moments) if focus is not None else ()
        feature = names[focus] if shown and focus is not None else None
        g["moments"].content = moments_text(shown, feature)
        g["moments"].visible = g["moment"].visible = bool(shown)
        g["time"]._marks = _marks(shown, float(g["time"].max))

    def buttons(self, *, show: bool, offered: Sequence[str], answered: bool) -> None:
        """Show the answers a question offers (keys of BUTTONS); disabled once answered."""
        for key in BUTTONS:
            button = self.handles[key]
            button.visible = show and key in offered
            button.disabled = answered

    def set_status(self, text: str) -> None:
        self.handles["status"].content = text

    def set_time(self, t: float) -> None:
        self.handles["time"].value = round(t, 2)

    def set_playing(self, playing: bool) -> None:
        self.handles["play"].value = bool(playing)


LABEL_GAP = 0.25
"""A mark's time is written under it only this far (a fraction of the slider's range) from every
other written one: the slider is ~60 px wide in the panel, and "1.2" and "1.4" 0.2 s apart on a
1.5 s slider were drawn over each other ("1.21.4"). Unwritten marks keep their dot; the panel's
text lists every moment."""


def _marks(moments: Sequence[float], duration: float) -> tuple[Any, ...] | None:
    """viser's slider marks (its private `_marks` prop; viser is pinned to 1.1) at the moments,
    most important first; each labelled with its time unless a more important label is near."""
    if not moments:
        return None
    from viser._messages import GuiSliderMark

    labelled: list[float] = []
    marks = []
    for t in moments:
        free = all(abs(t - u) >= LABEL_GAP * duration for u in labelled)
        if free:
            labelled.append(t)
        marks.append(GuiSliderMark(value=round(float(t), 2), label=f"{t:.1f}" if free else None))
    return tuple(marks)
