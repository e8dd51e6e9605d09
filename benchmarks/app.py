"""Benchmark of the interactive session (issue 4): keypress -> next question on screen.

Two measurements. `terminal_latency` (what a person sees): the installed `easyq run` in a
real terminal (tmux), a key sent and the screen polled until the next question's number is
on it, plus a breakdown timed inside the process. The headless one below, under Pilot:

The app runs headless under Textual's Pilot on the default scene and pool (1000 trajectories).
Each answer key is timed from the press to the refresh that drew the next question (the
posterior update, the choice of the next pair and the redraw). The baseline is measured in
the same run, interleaved with the app's answers (one engine step right before each key
press) on an identical session with the same answers: `LoopSession.answer` then
`next_question` called directly. So `ui_overhead_ms` is what the app adds to the learner,
and the pairing keeps it meaningful on a busy machine.

(Just over 400 lines: the headless and the real-terminal measurement share their keys, answers
and session setup, and one `--suite app` runs both.)
"""

from __future__ import annotations

import asyncio
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.timing import load_average, ratio, stats_ms

TARGET_MS = 200.0
"""Keypress to next question on screen, median, at the default pool."""

KEYS = ("1", "2", "equals_sign")
ANSWERS = {"1": "A", "2": "B", "equals_sign": "equal"}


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


class _Drawn:
    """Textual's `message_hook`: when each question was drawn, without a hook in the app.

    The hook sees every message the app dispatches; on a `QuestionReady` with a question it
    asks the screen for a callback after its next refresh, the one that draws the question.
    """

    def __init__(self) -> None:
        self.times: dict[int, float] = {}
        """Question number -> perf_counter time of the refresh that drew it."""
        self.changed = asyncio.Event()
        self._asked: set[int] = set()

    def __call__(self, message: Any) -> None:
        from textual._context import active_app

        from easyq_tui.tui.messages import QuestionReady

        if not isinstance(message, QuestionReady) or message.question is None:
            return
        number = int(message.question.number)
        if number in self._asked:  # the message bubbles: the screen, then the app
            return
        self._asked.add(number)
        active_app.get().screen.call_after_refresh(self._drawn, number)

    def _drawn(self, number: int) -> None:
        self.times[number] = time.perf_counter()
        self.changed.set()

    async def wait(self, number: int) -> float:
        while number not in self.times:
            self.changed.clear()
            await asyncio.wait_for(self.changed.wait(), timeout=120)
        return self.times[number]


async def _drive(app: Any, keys: list[str], size: tuple[int, int],
                 before: Callable[[str, bool], None] | None = None) -> list[float]:
    """Press `keys` (after one untimed warm-up answer); each press's latency in seconds."""
    from easyq_tui.tui.screens.question import QuestionScreen

    latencies: list[float] = []
    drawn = _Drawn()  # an event, not polling: polling would take the CPU from the worker
    async with app.run_test(size=size, message_hook=drawn) as pilot:
        await drawn.wait(1)
        assert isinstance(app.screen, QuestionScreen)
        for k, key in enumerate(["1", *keys]):
            await pilot.pause()
            if before is not None:
                before(ANSWERS[key], k > 0)
            t0 = time.perf_counter()
            await pilot.press(key)
            t1 = await drawn.wait(k + 2)
            if k > 0:  # the first answer warms the kernels and caches up
                latencies.append(t1 - t0)
        await pilot.press("q")
    return latencies


def run(quick: bool = False) -> dict[str, Any]:
    """Measure the keypress-to-next-question latency of `easyq run` at the default pool.

    Args:
        quick: 4 answers instead of 12, no run with the viewer and none in a real terminal.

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
            viewer_stats = stats_ms(asyncio.run(_drive(make_app(session, viewer=viewer), keys, size)))
    ui = stats_ms(latencies)
    base = stats_ms(engine.times["total"])
    paired = np.asarray(latencies) - np.asarray(engine.times["total"])
    return {
        "scene": config.scene, "pool": config.pool_size, "answers_timed": len(keys),
        "terminal": f"{size[0]}x{size[1]} headless",
        "pool_load_s": round(pool_s, 3),
        "keypress_to_next_question": ui,
        "keypress_to_next_question_with_viewer": viewer_stats,
        "engine_only": {"total": base,
                        "posterior_update_and_save": stats_ms(engine.times["update"]),
                        "next_question": stats_ms(engine.times["select"])},
        "app_over_engine_median": ratio(ui, base),
        "ui_overhead_ms": {"median": float(np.median(paired) * 1e3),
                           "p90": float(np.percentile(paired, 90) * 1e3)},
        "answers_saved": saved,
        "target_ms": TARGET_MS,
        "target_met": ui["median_ms"] <= TARGET_MS,
        # The headless numbers above miss the terminal; this is what a person sees.
        "real_terminal": None if quick else terminal_latency(),
        "first_question": None if quick else first_question(),
    }


# ---- the real terminal: the installed `easyq run` in tmux, the screen polled ----------------

TERMINAL_SIZE = (100, 30)
TERMINAL_ANSWERS = 30
LARGE_POOL, LARGE_ANSWERS, LARGE_READ_S, LARGE_TARGET_MS = 4000, 15, 4.0, 400.0
"""The large-pool run: N, timed answers, reading seconds before each key, target (ms)."""
FIRST_QUESTION_TARGET_S = 3.0
"""A fresh install's first question on screen, from the command's start (issue 19)."""
TMUX_KEYS = ("1", "2", "=")
POLL_S = 0.005
"""Seconds between two `capture-pane` polls (each poll is one short tmux client process)."""


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Tmux:
    """A private tmux server (its own socket) running one command in one pane."""

    def __init__(self, folder: Path) -> None:
        self.socket = str(folder / "tmux.sock")

    def __call__(self, *args: str) -> str:
        import subprocess

        done = subprocess.run(["tmux", "-S", self.socket, *args], capture_output=True,
                              text=True, timeout=60)
        return done.stdout

    def screen(self) -> str:
        return self("capture-pane", "-p", "-t", "bench")

    def wait_for(self, text: str, timeout: float) -> float:
        """Poll the screen until `text` is on it; the time it was first seen (perf_counter)."""
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            if text in self.screen():
                return time.perf_counter()
            time.sleep(POLL_S)
        raise TimeoutError(f"never saw {text!r} on the screen:\n{self.screen()}")

    def wait_exit(self, timeout: float = 30.0) -> None:
        """Wait until the pane's command has ended (the pane's shell runs its `sleep`)."""
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            if self("display-message", "-p", "-t", "bench", "#{pane_current_command}").strip() \
                    == "sleep":
                return
            time.sleep(0.1)
        raise TimeoutError(f"the command did not end:\n{self.screen()}")

    def close(self) -> None:
        self("kill-server")

    def start(self, argv: list[str], env: dict[str, str]) -> float:
        """Run `argv` (with `env`) in a new session's pane; the perf_counter time just before."""
        import shlex

        settings = " ".join(f"{k}={shlex.quote(v)}" for k, v in env.items())
        t0 = time.perf_counter()
        self("-f", "/dev/null", "new-session", "-d", "-s", "bench", "-x", str(TERMINAL_SIZE[0]),
             "-y", str(TERMINAL_SIZE[1]), f"env {settings} {shlex.join(argv)}; sleep 30")
        return t0


def _terminal_session(folder: Path, answers: int, argv: list[str], env: dict[str, str],
                      read_s: float = 0.3) -> list[float]:
    """Run `argv` in tmux; send `answers` + 1 keys, each `read_s` after its question showed;
    each key's latency (s) after the warm-up one."""
    tmux = _Tmux(folder)
    tmux.start(argv, env)
    try:
        tmux.wait_for("Question 1 —", timeout=900)
        latencies = []
        for k in range(answers + 1):
            time.sleep(read_s)  # a person reads (the lookahead computes meanwhile)
            t0 = time.perf_counter()
            tmux("send-keys", "-t", "bench", TMUX_KEYS[k % len(TMUX_KEYS)])
            t1 = tmux.wait_for(f"Question {k + 2} —", timeout=120)
            if k > 0:  # the first answer warms the kernels and caches up
                latencies.append(t1 - t0)
        tmux("send-keys", "-t", "bench", "q")
        tmux.wait_for("saved in", timeout=60)
        return latencies
    finally:
        tmux.close()


def _first_question_s(folder: Path, argv: list[str], env: dict[str, str]) -> float:
    """Seconds from starting `argv` in tmux to its first question on the screen."""
    tmux = _Tmux(folder)
    t0 = tmux.start(argv, env)
    try:
        seconds = tmux.wait_for("Question 1 —", timeout=900) - t0
        # quit, so that no process of this run shares the machine with the next run
        tmux("send-keys", "-t", "bench", "q")
        tmux.wait_exit()
        return seconds
    finally:
        tmux.close()


def first_question(runs: int = 3) -> dict[str, Any]:
    """Start to first question on screen: the installed `easyq run` in tmux (Driver, pool 1000,
    weak, viewer on), as an editable install leaves it (the search kernels compiled ahead of
    time and numba's cache filled: hatch_build.py); without the ahead-of-time kernels
    (EASYQ_NO_AOT: numba loads its cached kernels first); and without either (an empty
    NUMBA_CACHE_DIR too: what a fresh install had before). Runs alternate; medians in s."""
    import os
    import shutil

    from easyq_tui.pool import load_pool
    from easyq_tui.scenes import DEFAULT_SCENE

    easyq = shutil.which("easyq")
    if easyq is None or shutil.which("tmux") is None:
        return {"skipped": "needs the installed easyq command and tmux"}
    load_pool(DEFAULT_SCENE, 1000, 0)
    names = ("EASYQ_CACHE_DIR", "PYTHONPATH", "MUJOCO_GL", "NUMBA_CACHE_DIR", "EASYQ_NO_AOT")
    env = {n: os.environ[n] for n in names if n in os.environ}
    times: dict[str, list[float]] = {"installed": [], "no_aot": [], "no_aot_empty_numba_cache": []}
    load_before = load_average()
    for k in range(runs):
        for kind in times:
            with tempfile.TemporaryDirectory(prefix="easyq-bench-first-") as name:
                run_env = {**env, "EASYQ_SESSIONS_DIR": name}
                if kind != "installed":
                    run_env["EASYQ_NO_AOT"] = "1"
                if kind == "no_aot_empty_numba_cache":
                    run_env["NUMBA_CACHE_DIR"] = name
                argv = [easyq, "run", "--scene", DEFAULT_SCENE, "--pool", "1000", "--seed",
                        str(k), "--weak", "--port", str(_free_port()),
                        "--session", str(Path(name) / "first.json")]
                times[kind].append(_first_question_s(Path(name), argv, run_env))
    return {**{k: {"median_s": float(np.median(v)), "all_s": [round(x, 2) for x in v]}
               for k, v in times.items()},
            "target_s": FIRST_QUESTION_TARGET_S,
            "target_met": float(np.median(times["installed"])) <= FIRST_QUESTION_TARGET_S,
            "load_average_before": load_before, "load_average_after": load_average()}


def terminal_latency(answers: int = TERMINAL_ANSWERS) -> dict[str, Any]:
    """Keypress -> next question on a real terminal's screen, and where the time goes.

    Two runs of `easyq run` in tmux (Driver, pool 1000, weak questions, 3D viewer on, a free
    port): the installed command itself, timed from `send-keys` to the first `capture-pane`
    that shows the next question's number; then the same command under `_instrumented_child`,
    which times the posterior update, the search, the stop value, the save and the display
    inside the process (wrapping library functions from outside; no hooks in the product).

    Args:
        answers: Timed answers per run (after one warm-up answer).

    Returns:
        A JSON-able dict (ms): `installed` latency stats, the `instrumented` run's latency stats
        and `breakdown` medians, the poll interval and the load average before and after.
    """
    import os
    import shutil
    import sys

    from easyq_tui.pool import load_pool
    from easyq_tui.scenes import DEFAULT_SCENE

    easyq, tmux = shutil.which("easyq"), shutil.which("tmux")
    if easyq is None or tmux is None:
        return {"skipped": "needs the installed easyq command and tmux"}
    load_pool(DEFAULT_SCENE, 1000, 0)  # the runs load it from the cache
    load_before = load_average()
    names = ("EASYQ_CACHE_DIR", "PYTHONPATH", "MUJOCO_GL")
    env = {n: os.environ[n] for n in names if n in os.environ}
    base_flags = ["--scene", DEFAULT_SCENE, "--seed", "0", "--weak"]
    flags = [*base_flags, "--pool", "1000"]
    out: dict[str, Any] = {"scene": DEFAULT_SCENE, "pool": 1000, "query_type": "weak",
                           "viewer": True, "terminal": f"tmux {TERMINAL_SIZE[0]}x{TERMINAL_SIZE[1]}",
                           "poll_interval_ms": POLL_S * 1e3, "answers_timed": answers}
    with tempfile.TemporaryDirectory(prefix="easyq-bench-term-") as name:
        folder = Path(name)
        run_env = {**env, "EASYQ_SESSIONS_DIR": str(folder)}
        argv = [easyq, "run", *flags, "--port", str(_free_port()),
                "--session", str(folder / "installed.json")]
        out["installed"] = stats_ms(_terminal_session(folder, answers, argv, run_env))
        # The lookahead needs the reading time to compute the answers' branches (~3 searches):
        # at 0.3 s per question some are not ready; a person takes seconds.
        argv = [easyq, "run", *flags, "--port", str(_free_port()),
                "--session", str(folder / "reading.json")]
        out["installed_reading_2s"] = stats_ms(_terminal_session(folder, answers, argv, run_env,
                                                                 read_s=2.0))
        argv = [easyq, "run", *flags, "--no-lookahead", "--port", str(_free_port()),
                "--session", str(folder / "plain.json")]
        out["installed_no_lookahead"] = stats_ms(_terminal_session(folder, answers, argv,
                                                                   run_env))
        out["lookahead_ratio"] = ratio(out["installed"], out["installed_no_lookahead"])
        # N = 4000 (8 million pairs, ~1 s per weak search): the lookahead's ~3 searches need a
        # few seconds of reading, which a person comparing two motions takes anyway.
        load_pool(DEFAULT_SCENE, LARGE_POOL, 0)
        large = [easyq, "run", *base_flags, "--pool", str(LARGE_POOL), "--port", str(_free_port()),
                 "--session", str(folder / "large.json")]
        stats = stats_ms(_terminal_session(folder, LARGE_ANSWERS, large, run_env,
                                           read_s=LARGE_READ_S))
        out["installed_pool_4000"] = {
            "pool": LARGE_POOL, "reading_s": LARGE_READ_S, **stats, "target_ms": LARGE_TARGET_MS,
            "target_met": stats["median_ms"] <= LARGE_TARGET_MS}
        timings = folder / "timings.json"
        # The instrumented child imports this module from the checkout the bench runs from.
        checkout = str(Path(__file__).resolve().parents[1])
        paths = [checkout, *filter(None, run_env.get("PYTHONPATH", "").split(os.pathsep))]
        child_env = {**run_env, "PYTHONPATH": os.pathsep.join(dict.fromkeys(paths))}
        # without the lookahead, so the breakdown is of the work an answer waits for
        argv = [sys.executable, "-m", "benchmarks.app", str(timings), "run", *flags,
                "--no-lookahead", "--port", str(_free_port()),
                "--session", str(folder / "instrumented.json")]
        out["instrumented"] = stats_ms(_terminal_session(folder, answers, argv, child_env))
        out["breakdown"] = _breakdown(timings, answers)
    out["load_average_before"] = load_before
    out["load_average_after"] = load_average()
    return out


def _breakdown(path: Path, answers: int) -> dict[str, Any]:
    """Medians (ms) of each step of the last `answers` answers, from the child's event log.

    Each timed answer makes one event of each kind (the first question, the session's
    creation and the warm-up answer come before them), so the last `answers` are theirs.
    """
    import json

    events = json.loads(path.read_text())
    by_kind: dict[str, list[float]] = {}
    for kind, start, end in events:
        by_kind.setdefault(kind, []).append(end - start)
    out: dict[str, Any] = {kind: {"median_ms": float(np.median(np.asarray(v[-answers:]) * 1e3)),
                                  "n": len(v[-answers:])}
                           for kind, v in sorted(by_kind.items())}
    if "stop_value" not in out:
        out["stop_value"] = "no search: with information gain and a constant cost it is the " \
                            "chosen question's value minus epsilon"
    return out


def _instrumented_child(timings: str, argv: list[str]) -> int:
    """`easyq <argv>` with the learner's steps timed from outside; events written at exit.

    Events are (kind, start, end) in perf_counter seconds: "posterior_update"
    (`posterior.sample_posterior`), "save" (`session.save`), "search" and "stop_value"
    (`acquisition.best_pair`; the stop value is the call with a cost), "key_to_worker"
    (the answer key's action to the worker's start), "display" (the `QuestionReady`
    message created to the refresh that drew its question, seen through Textual's message
    hook). Only library functions are wrapped, from outside: the app has no bench hooks.
    """
    import atexit
    import functools
    import json

    from textual._context import active_app, message_hook

    from easyq_tui import acquisition, cli, posterior
    from easyq_tui import session as store
    from easyq_tui.tui import messages
    from easyq_tui.tui.screens import question as question_mod

    events: list[tuple[str, float, float]] = []
    marks: dict[str, float] = {}

    def timed(kind: Callable[..., str], fn: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                events.append((kind(*args, **kwargs), t0, time.perf_counter()))
        return wrapper

    posterior.sample_posterior = timed(lambda *a, **k: "posterior_update", posterior.sample_posterior)
    store.save = timed(lambda *a, **k: "save", store.save)
    acquisition.best_pair = timed(lambda *a, **k: "stop_value" if k.get("cost") is not None
                                  else "search", acquisition.best_pair)

    screen = question_mod.QuestionScreen
    answer_action, record_answer = screen.action_answer, screen.record_answer

    def action_answer(self: Any, answer: str) -> None:
        marks["key"] = time.perf_counter()
        answer_action(self, answer)

    def record(self: Any, answer: str, seconds: float) -> Any:
        if "key" in marks:
            events.append(("key_to_worker", marks.pop("key"), time.perf_counter()))
        return record_answer(self, answer, seconds)

    screen.action_answer, screen.record_answer = action_answer, record  # type: ignore[method-assign]

    # Textual's message hook (what `run_test(message_hook=...)` sets), on a real terminal: the
    # app's tasks inherit this context variable. Display = the QuestionReady message created
    # (its `time`, Textual's monotonic clock) to the refresh that drew its question.
    shown: set[int] = set()

    def hook(message: Any) -> None:
        if not isinstance(message, messages.QuestionReady) or message.question is None:
            return
        number = int(message.question.number)
        if number in shown:  # the message bubbles: the screen, then the app
            return
        shown.add(number)
        created = float(message.time)

        def drawn() -> None:
            events.append(("display", created, time.monotonic()))

        active_app.get().screen.call_after_refresh(drawn)

    message_hook.set(hook)
    atexit.register(lambda: Path(timings).write_text(json.dumps(events)))
    return cli.main(argv)


if __name__ == "__main__":
    import sys

    sys.exit(_instrumented_child(sys.argv[1], sys.argv[2:]))
