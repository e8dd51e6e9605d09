"""Issue 13's "done means": a person who prefers the car that holds speed 1 and keeps away from
the other car answers Driver's questions by key presses, and the finish screen says exactly
that in words. Also: the question table shows each feature as measured, in its unit.
"""

from __future__ import annotations

import re

import numpy as np

from easyq_tui.engine import LoopSession, SessionConfig
from easyq_tui.tui.app import make_app
from easyq_tui.tui.screens.finish import FinishScreen
from easyq_tui.tui.screens.question import QuestionScreen
from easyq_tui.tui.text import (
    HARDLY_MATTERS,
    LESS_IS_BETTER,
    NOT_LEARNED,
    normalised_number,
    raw_number,
)
from easyq_tui.users import SimulatedUser, answer
from tests.tui.helpers import settle, text_of

DRIVER = dict(scene="driver", pool_size=200, seed=0, query_type="strict")
ANSWERS = 25
HOLDS_SPEED_1_AND_KEEPS_AWAY = np.array([0.0, -1.0, 0.0, -1.0]) / np.sqrt(2)
"""True weights over [in a lane centre, off the target speed, heading along the road,
close to the other car]: less off the speed, less close to the other car; the rest is
indifferent."""


def verdicts(table: str, names: tuple[str, ...]) -> dict[str, str]:
    """Feature name -> the words of its row in the finish screen's learned table."""
    out = {}
    for line in table.split("\n"):
        for name in names:
            if line.strip().startswith(name):
                out[name] = line
    return out


async def test_a_person_who_wants_speed_1_and_distance_reads_exactly_that(sessions_dir) -> None:
    session = LoopSession.create(SessionConfig(**DRIVER), sessions_dir / "driver.json")
    names = session.scene.feature_names
    user = SimulatedUser(w=HOLDS_SPEED_1_AND_KEEPS_AWAY, delta=0.0)
    rng = np.random.default_rng(0)
    app = make_app(session)
    async with app.run_test(size=(100, 30)) as pilot:
        await settle(pilot)
        for _ in range(ANSWERS):
            assert isinstance(app.screen, QuestionScreen)
            q = app.screen.question
            pick = answer(user, np.asarray(q.features_a) - np.asarray(q.features_b), False, rng)
            await pilot.press("1" if pick == 0 else "2")
            await settle(pilot)
        assert len(session.records) == ANSWERS
        await pilot.press("s")
        await settle(pilot)
        assert isinstance(app.screen, FinishScreen)
        rows = verdicts(text_of(pilot, "#learned-table"), names)
    assert set(rows) == set(names)
    assert rows["off the target speed"].endswith(LESS_IS_BETTER)
    assert rows["close to the other car"].endswith(LESS_IS_BETTER)
    # The weights the person does not care about: no claim either way.
    for name in ("in a lane centre", "heading along the road"):
        assert rows[name].endswith((NOT_LEARNED, HARDLY_MATTERS)), rows[name]


async def test_the_question_table_shows_raw_values_in_their_units(sessions_dir) -> None:
    session = LoopSession.create(SessionConfig(**DRIVER), sessions_dir / "driver.json")
    scene = session.scene
    app = make_app(session)
    async with app.run_test(size=(80, 24)) as pilot:
        await settle(pilot)
        q = app.screen.question
        table = text_of(pilot, "#features")
        narrow = table
        await pilot.resize_terminal(140, 40)
        await settle(pilot)
        wide = text_of(pilot, "#features")
    raw_a = np.asarray(q.features_a) * scene.feature_std
    raw_b = np.asarray(q.features_b) * scene.feature_std
    header = narrow.split("\n")[0].split()
    assert header[:5] == ["feature", "A", "B", "A/σ", "B/σ"]
    for k, name in enumerate(scene.feature_names):
        row = next(line for line in narrow.split("\n") if line.strip().startswith(name))
        cells = row.strip()[len(name):].split()
        sd = scene.feature_std[k]
        expected = [raw_number(raw_a[k], sd), raw_number(raw_b[k], sd)]
        if scene.feature_units[k]:
            expected.append(scene.feature_units[k])
        expected += [normalised_number(q.features_a[k]), normalised_number(q.features_b[k])]
        assert cells[: len(expected)] == expected, row
    # A wide terminal also says what each raw number computes.
    assert "measures" in wide and re.search(r"mean \(v − 1\)², v in m/s", wide)
    assert "measures" not in narrow
