"""Benchmark of the interactive session (issue 4): keypress -> next question on screen.

The app runs headless under Textual's Pilot on the default scene and pool (1000 trajectories).
Each answer key is timed from the press to the refresh that drew the next question (the
posterior update, the choice of the next pair and the redraw). The baseline, measured in the
same run on an identical session with the same answers, calls `LoopSession.answer` and
`next_question` directly, so `ui_overhead_ms` is what the app adds on top of the learner.
"""

from __future__ import annotations

import asyncio
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

TARGET_MS = 200.0
"""Keypress to next question on screen, median, at the default pool."""

KEYS = ("1", "2", "equals_sign")
ANSWERS = {"1": "A", "2": "B", "equals_sign": "equal"}


def _stats(seconds: list[float]) -> dict[str, float]:
    ms = np.asarray(seconds) * 1e3
    return {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)),
            "max_ms": float(ms.max()), "n": int(ms.size)}


def _keys(n: int) -> list[str]:
    return [KEYS[k % len(KEYS)] for k in range(n)]


def engine_only(config: Any, path: Path, n: int) -> dict[str, Any]:
    """The same answers straight to the LoopSession: (answer, next question) times."""
    from easyq_tui.engine import LoopSession

    session = LoopSession.create(config, path)
    session.next_question()
    session.answer("A", 1.0)  # warm-up: kernels loaded, caches filled
    session.next_question()
    total, update, select = [], [], []
    for key in _keys(n):
        t0 = time.perf_counter()
        session.answer(ANSWERS[key], 1.0)
        t1 = time.perf_counter()
        session.next_question()
        t2 = time.perf_counter()
        total.append(t2 - t0)
        update.append(t1 - t0)
        select.append(t2 - t1)
    return {"total": _stats(total), "posterior_update_and_save": _stats(update),
            "next_question": _stats(select)}


async def _drive(app: Any, n: int, size: tuple[int, int]) -> list[float]:
    from easyq_tui.tui.screens.question import QuestionScreen

    latencies: list[float] = []
    changed = asyncio.Event()
    record = app.question_drawn

    def drawn_hook(number: int) -> None:
        record(number)
        changed.set()

    # An event, not polling: a polling loop would take the CPU (and the GIL) from the worker.
    app.question_drawn = drawn_hook  # type: ignore[method-assign]
    async with app.run_test(size=size) as pilot:

        async def drawn(number: int) -> float:
            while not app.drawn or app.drawn[-1][0] < number:
                changed.clear()
                await asyncio.wait_for(changed.wait(), timeout=120)
            return app.drawn[-1][1]

        await drawn(1)
        assert isinstance(app.screen, QuestionScreen)
        await pilot.press("1")  # warm-up, as in the baseline
        await drawn(2)
        for k, key in enumerate(_keys(n)):
            await pilot.pause()
            t0 = time.perf_counter()
            await pilot.press(key)
            latencies.append(await drawn(k + 3) - t0)
        await pilot.press("q")
    return latencies


def run(quick: bool = False) -> dict[str, Any]:
    """Measure the keypress-to-next-question latency of `easyq run` at the default pool.

    Args:
        quick: 4 answers instead of 12.

    Returns:
        A JSON-able dict: app and engine-only medians / p90 (ms), their ratio, the UI overhead
        and whether the 200 ms target is met.
    """
    from easyq_tui.engine import LoopSession, SessionConfig
    from easyq_tui.pool import load_pool
    from easyq_tui.scenes import DEFAULT_SCENE
    from easyq_tui.tui.app import make_app

    n = 4 if quick else 12
    size = (100, 30)
    config = SessionConfig(scene=DEFAULT_SCENE, pool_size=1000, seed=0)
    t = time.perf_counter()
    load_pool(config.scene, config.pool_size, config.seed)
    pool_s = time.perf_counter() - t
    with tempfile.TemporaryDirectory(prefix="easyq-bench-app-") as folder:
        base = engine_only(config, Path(folder) / "engine.json", n)
        session = LoopSession.create(config, Path(folder) / "app.json")
        app = make_app(session)
        latencies = asyncio.run(_drive(app, n, size))
        saved = len(LoopSession.open(session.path).records)
    ui = _stats(latencies)
    return {
        "scene": config.scene, "pool": config.pool_size, "answers_timed": n,
        "terminal": f"{size[0]}x{size[1]} headless",
        "pool_load_s": round(pool_s, 3),
        "keypress_to_next_question": ui,
        "engine_only": base,
        "app_over_engine_median": ui["median_ms"] / base["total"]["median_ms"],
        "ui_overhead_median_ms": ui["median_ms"] - base["total"]["median_ms"],
        "answers_saved": saved,
        "target_ms": TARGET_MS,
        "target_met": ui["median_ms"] <= TARGET_MS,
    }
