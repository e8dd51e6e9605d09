"""The feedback's wording: the finish line's count, the header's estimate, the note."""

from __future__ import annotations

import msgspec

from easyq_tui.explain import UNLIKELY_KEY, Remaining
from easyq_tui.tui.feedback import count_unlikely, finish_text
from easyq_tui.tui.widgets.progress import progress_text, remaining_text, unlikely_text
from tests.tui.snapshot_app import record


def flagged(number: int) -> object:
    return msgspec.structs.replace(record(number, 0.5, "B"),
                                   extra={UNLIKELY_KEY: {"probability": 0.07}})


def test_the_finish_line_counts_the_answers_said_to_be_unlikely() -> None:
    plain = [record(k, 0.5, "A") for k in range(1, 9)]
    assert finish_text(plain[:5]) is None  # 5 answers: none could be judged
    assert finish_text(plain).startswith("None of your answers was unlikely")
    one = plain[:6] + [flagged(7)] + plain[7:]
    assert count_unlikely(one) == 1
    assert finish_text(one).startswith("[b]1[/b] answer was unlikely given the others")
    two = [flagged(1)] + one[1:]
    assert count_unlikely(two) == 2
    assert finish_text(two).startswith("[b]2[/b] answers were unlikely given the others")


def test_the_header_says_what_each_number_is() -> None:
    assert progress_text(7, 0.4234, Remaining(5, 8, 0.8)) == (
        "7 answered · best question 0.42 bits · ≈5 more worth asking (fit to last 8)")
    assert progress_text(7, 0.4234, Remaining(5, 8, 0.8), skipped=2).startswith(
        "7 answered (2 can't tell) · ")
    assert remaining_text(Remaining(None, 0, float("nan"), "after 4 answers")) == (
        "more worth asking: — (after 4 answers)")
    assert remaining_text(Remaining(0, 0, float("nan"))) == "no more worth asking (Theorem 3)"
    assert remaining_text(Remaining(3, 8, 0.9, capped=True)) == "3 more until the session's limit"


def test_the_note_names_the_answer_and_its_chance() -> None:
    assert "answer [b]About equal[/b] very unlikely (7%)" in unlikely_text("equal", 0.07)
    assert "Press [b]u[/b] to undo it" in unlikely_text("B", 0.004)
    assert "(<1%)" in unlikely_text("B", 0.004)
    assert "press **u** in the terminal" in unlikely_text("A", 0.05, browser=True)


def test_the_belief_table_says_its_spread_is_one_standard_deviation() -> None:
    import numpy as np
    from rich.console import Console

    from easyq_tui.tui.widgets.belief import belief_table

    console = Console(width=100, record=True, color_system=None)
    console.print(belief_table(("speed", "distance"), np.array([0.6, -0.8]), np.array([0.3, 0.1])))
    text = console.export_text()
    assert "weight ± sd" in text.splitlines()[0]
    rows = {line.split()[0]: line.split()[-1] for line in text.splitlines()[1:] if line.strip()}
    assert rows == {"speed": "+0.60±0.30", "distance": "-0.80±0.10"}
