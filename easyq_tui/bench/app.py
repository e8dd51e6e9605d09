"""Benchmark of the interactive session (issue 4): keypress -> next question on screen.

The app runs headless under Textual's Pilot on the default scene and pool (1000 trajectories).
Each answer key is timed from the press to the refresh that drew the next question (the
posterior update, the choice of the next pair and the redraw). The baseline is measured in
the same run, interleaved with the app's answers (one engine step right before each key
press) on an identical session with the same answers: `LoopSession.answer` then
`next_question` called directly. So `ui_overhead_ms` is what the app adds to the learner,
and the pairing keeps it meaningful on a busy machine.
"""

from __future__ import annotations

import asyncio
import tempfile
import time
from collections.abc import Callable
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


class EngineOnly:
    """The same answers straight to a LoopSession, one step at a time."""

    def __init__(self, config: Any, path: Path) -> None:
        from easyq_tui.engine import LoopSession

        self.session = LoopSession.create(config, path)
        self.session.next_question()
        self.times: dict[str, list[float]] = {"total": [], "update": [], "select": []}

    def step(self, answer: str, timed: bool = True) -> None:
        t0 = time.perf_counter()
        self.session.answer(answer, 1.0)
        t1 = time.perf_counter()
        self.session.next_question()
        t2 = time.perf_counter()
        if timed:
            self.times["total"].append(t2 - t0)
            self.times["update"].append(t1 - t0)
            self.times["select"].append(t2 - t1)


async def _drive(app: Any, keys: list[str], size: tuple[int, int],
                 before: Callable[[str, bool], None] | None = None) -> list[float]:
    """Press `keys` (after one untimed warm-up answer); each press's latency in seconds."""
    from easyq_tui.tui.screens.question import QuestionScreen

    latencies: list[float] = []
    changed = asyncio.Event()
    record = app.question_drawn

    def drawn_hook(number: int) -> None:
        record(number)
        changed.set()

    # An event, not polling: a polling loop would take the CPU (and the GIL) from the worker.
    app.question_drawn = drawn_hook
    async with app.run_test(size=size) as pilot:

        async def drawn(number: int) -> float:
            while not app.drawn or app.drawn[-1][0] < number:
                changed.clear()
                await asyncio.wait_for(changed.wait(), timeout=120)
            return app.drawn[-1][1]

        await drawn(1)
        assert isinstance(app.screen, QuestionScreen)
        for k, key in enumerate(["1", *keys]):
            await pilot.pause()
            if before is not None:
                before(ANSWERS[key], k > 0)
            t0 = time.perf_counter()
            await pilot.press(key)
            t1 = await drawn(k + 2)
            if k > 0:  # the first answer warms the kernels and caches up
                latencies.append(t1 - t0)
        await pilot.press("q")
    return latencies


def run(quick: bool = False) -> dict[str, Any]:
    """Measure the keypress-to-next-question latency of `easyq run` at the default pool.

    Args:
        quick: 4 answers instead of 12, and no run with the viewer.

    Returns:
        A JSON-able dict: app and engine-only medians / p90 (ms), their ratio, the UI overhead,
        the same with the 3D viewer running, and whether the 200 ms target is met.
    """
    from easyq_tui.engine import LoopSession, SessionConfig
    from easyq_tui.pool import load_pool
    from easyq_tui.scenes import DEFAULT_SCENE
    from easyq_tui.tui.app import make_app

    keys = _keys(4 if quick else 12)
    size = (100, 30)
    config = SessionConfig(scene=DEFAULT_SCENE, pool_size=1000, seed=0)
    t = time.perf_counter()
    load_pool(config.scene, config.pool_size, config.seed)
    pool_s = time.perf_counter() - t
    with tempfile.TemporaryDirectory(prefix="easyq-bench-app-") as folder:
        engine = EngineOnly(config, Path(folder) / "engine.json")
        session = LoopSession.create(config, Path(folder) / "app.json")
        latencies = asyncio.run(_drive(make_app(session), keys, size, engine.step))
        saved = len(LoopSession.open(session.path).records)
        viewer_stats = None
        if not quick:  # the same with the 3D viewer running (rollouts + poses sent per question)
            from easyq_tui.viewer import Viewer

            session = LoopSession.create(config, Path(folder) / "viewer.json")
            viewer = Viewer(session.scene, port=0)
            viewer_stats = _stats(asyncio.run(_drive(make_app(session, viewer=viewer), keys, size)))
    ui = _stats(latencies)
    base = _stats(engine.times["total"])
    paired = np.asarray(latencies) - np.asarray(engine.times["total"])
    return {
        "scene": config.scene, "pool": config.pool_size, "answers_timed": len(keys),
        "terminal": f"{size[0]}x{size[1]} headless",
        "pool_load_s": round(pool_s, 3),
        "keypress_to_next_question": ui,
        "keypress_to_next_question_with_viewer": viewer_stats,
        "engine_only": {"total": base,
                        "posterior_update_and_save": _stats(engine.times["update"]),
                        "next_question": _stats(engine.times["select"])},
        "app_over_engine_median": ui["median_ms"] / base["median_ms"],
        "ui_overhead_ms": {"median": float(np.median(paired) * 1e3),
                           "p90": float(np.percentile(paired, 90) * 1e3)},
        "answers_saved": saved,
        "target_ms": TARGET_MS,
        "target_met": ui["median_ms"] <= TARGET_MS,
    }
