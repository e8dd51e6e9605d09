"""Snapshots of the main screens at 80x24 on fixed data (layout only; logic is in test_pilot).

Update after a deliberate layout change: `pytest tests/tui/test_snapshots.py --snapshot-update`,
then look at the SVGs in tests/tui/__snapshots__/ before committing them.
"""

from __future__ import annotations

from tests.tui.helpers import settle
from tests.tui.snapshot_app import FixedSession, fixed_app, question

SMALLEST = (80, 24)
"""The smallest terminal the layout must survive."""


def test_weak_question(snap_compare) -> None:
    assert snap_compare(fixed_app(), terminal_size=SMALLEST, run_before=settle)


def test_strict_question_not_worth_asking(snap_compare) -> None:
    session = FixedSession(current=question(weak=False, worth=False))
    assert snap_compare(fixed_app(session), terminal_size=SMALLEST, run_before=settle)


def test_finish_screen_with_learned_delta(snap_compare) -> None:
    session = FixedSession(
        finished=True,
        stop_reason="the best question was no longer worth its cost (Theorem 3)",
        delta=(0.93, 0.21),
    )
    assert snap_compare(fixed_app(session), terminal_size=SMALLEST, run_before=settle)


def test_replay_second_answer(snap_compare) -> None:
    async def second(pilot) -> None:
        await settle(pilot)
        await pilot.press("right")

    assert snap_compare(fixed_app(FixedSession(), replay=True), terminal_size=SMALLEST,
                        run_before=second)


def test_help(snap_compare) -> None:
    assert snap_compare(fixed_app(), terminal_size=SMALLEST, press=["question_mark"],
                        run_before=settle)
