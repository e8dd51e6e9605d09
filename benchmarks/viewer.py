"""Benchmark of the 3D viewer (issue 5): per-frame server cost and question-switch latency.

Per scene, a real viser server with one connected websocket client (a browser stand-in that
reads and decodes every frame the server sends):

- frame: the work of one animation frame on the playback thread (`Viewer.render_frame`:
  the moving bodies' position/wxyz of both copies inside `server.atomic()`, plus flush).
  Target <= 2 ms for Fetch. Baseline, measured in the same run: the naive frame that
  assigns every drawn body of both copies, without atomic(); `speedup` = baseline / frame.
  Also measured: viser's public setters on the moving bodies inside atomic() (what the
  viewer did before its batched PoseWriter).
- switch: `show_pair` with a new pair, from the call until the nodes hold the new poses
  and traces (target <= 200 ms), and until the client has received the new traces.

- answer: a websocket client's click on "Prefer A" until the answer handler runs.

Both clients are benchmarks/wire.py's, the one the viewer's tests use. The one that reads
runs in its own process (as a browser would), so its decoding does not compete for this
process's GIL. Timings are `timing.stats_ms` (median, IQR, p90, max in ms).

The machine is shared: read medians and ratios with the load average.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from benchmarks.timing import load_average, ratio, stats_ms

FRAME_TARGET_MS = 2.0
SWITCH_TARGET_MS = 200.0

def _client_main(url: str, arrivals: Any, ready: Any) -> None:
    """A browser stand-in in its own process (benchmarks/wire.py's client), until terminated.

    Puts the perf_counter time (system-wide monotonic clock) of each arrival of B's new trace
    on `arrivals`.
    """
    import threading

    from benchmarks.wire import FakeClient

    def on_frame(now: float, messages: list[dict[str, Any]]) -> None:
        for m in messages:
            if (
                m.get("type") == "SceneNodeUpdateMessage"
                and m.get("name") == "/cand_b/trace0"
                and "points" in m["updates"]
            ):
                arrivals.put(now)

    FakeClient(url, on_frame=on_frame, keep=False)
    ready.set()
    threading.Event().wait()


class _Client:
    """Runs _client_main in a spawned process, so its decoding does not share our GIL."""

    def __init__(self, url: str) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        self.arrivals = ctx.Queue()
        ready = ctx.Event()
        self.proc = ctx.Process(target=_client_main, args=(url, self.arrivals, ready), daemon=True)
        self.proc.start()
        if not ready.wait(60):
            raise RuntimeError("the benchmark client did not connect")

    def next_arrival(self, timeout: float = 5.0) -> float | None:
        import queue

        try:
            return float(self.arrivals.get(timeout=timeout))
        except queue.Empty:
            return None

    def drain(self) -> None:
        import queue

        while True:
            try:
                self.arrivals.get_nowait()
            except queue.Empty:
                return

    def close(self) -> None:
        self.proc.terminate()
        self.proc.join(10)


def _naive_frame(viewer: Any, t: float) -> None:
    """Baseline: assign every drawn body of both copies, no atomic()."""
    for key, track in viewer._tracks.items():
        bodies = viewer.body_nodes[key]
        k = track.frame(t)
        for b, frame in bodies.items():
            frame.position = track.xpos[k, b]
            frame.wxyz = track.xquat[k, b]
    viewer._server.flush()


def _click_ms(viewer: Any, n: int) -> dict[str, float] | None:
    """Browser click -> answer handler called: the wire client sends the button's update."""
    import threading

    from benchmarks.wire import FakeClient

    got = threading.Event()
    uuid = viewer.gui["A"]._impl.uuid
    seconds = []
    client = FakeClient(viewer.url, keep=False)
    try:
        time.sleep(0.3)
        for _ in range(n):
            got.clear()
            viewer.set_answer_handler(lambda answer: got.set())  # re-arms the buttons
            s = time.perf_counter()
            client.click(uuid)
            if got.wait(5.0):
                seconds.append(time.perf_counter() - s)
    finally:
        client.close()
    return stats_ms(seconds) if seconds else None


def _setter_frame(viewer: Any, t: float) -> None:
    """Reference: viser's public setters on the moving bodies only, inside atomic()."""
    with viewer._server.atomic():
        for key, track in viewer._tracks.items():
            bodies = viewer.body_nodes[key]
            k = track.frame(t)
            for b in track.moving:
                bodies[b].position = track.xpos[k, b]
                bodies[b].wxyz = track.xquat[k, b]


def bench_scene(name: str, quick: bool) -> dict[str, Any]:
    """Frame and switch timings of one scene."""
    from easyq_tui import scenes
    from easyq_tui.viewer import Viewer

    scene = scenes.load(name)
    n_pairs = 3 if quick else 6
    rng = np.random.default_rng(0)
    controls = scene.sample_controls(2 * n_pairs, rng)
    rollouts = [scene.rollout(u) for u in controls]
    viewer = Viewer(scene, port=0)
    viewer.start()
    client = _Client(viewer.url)
    try:
        viewer.set_answer_handler(lambda answer: None)
        viewer.set_playing(False)  # the bench drives frames itself
        viewer.show_pair(rollouts[0], rollouts[1], title="bench", weak=True)
        track = viewer._tracks["a"]
        frames = track.xpos.shape[0]
        n_frames = 60 if quick else 300
        times = [k / track.fps for k in range(frames)]
        ours, naive, setters = [], [], []
        for i in range(n_frames):
            t = times[(i + frames // 3) % frames]
            s = time.perf_counter()
            _setter_frame(viewer, t)
            setters.append(time.perf_counter() - s)
            t = times[i % frames]
            s = time.perf_counter()
            viewer.render_frame(t)
            ours.append(time.perf_counter() - s)
            t = times[(i + frames // 2) % frames]
            s = time.perf_counter()
            _naive_frame(viewer, t)
            naive.append(time.perf_counter() - s)

        switch, to_client = [], []
        for p in range(1, n_pairs):
            time.sleep(0.2)
            client.drain()
            s = time.perf_counter()
            viewer.show_pair(rollouts[2 * p], rollouts[2 * p + 1], title=f"bench {p}", weak=True)
            switch.append(time.perf_counter() - s)
            arrived = client.next_arrival()
            if arrived is not None and arrived > s:
                to_client.append(arrived - s)
        click = _click_ms(viewer, 3 if quick else 10)
        frame = stats_ms(ours)
        base = stats_ms(naive)
        switch_ms = stats_ms(switch)
        return {
            "bodies_drawn": len(viewer.body_nodes["a"]),
            "bodies_moving": len(track.moving),
            "geoms_drawn": len(viewer._stage.visuals.geoms),
            "frame_ms": frame,
            "baseline_all_bodies_ms": base,
            "speedup_vs_baseline": ratio(base, frame),
            "public_setters_moving_ms": stats_ms(setters),
            "frame_target_ms": FRAME_TARGET_MS,
            "frame_ok": frame["median_ms"] <= FRAME_TARGET_MS,
            "switch_ms": switch_ms,
            "switch_to_client_ms": stats_ms(to_client) if to_client else None,
            "switch_target_ms": SWITCH_TARGET_MS,
            "switch_ok": switch_ms["median_ms"] <= SWITCH_TARGET_MS,
            "answer_click_to_handler_ms": click,
        }
    finally:
        client.close()
        viewer.stop()


def run(quick: bool = False) -> dict:
    """Every scene; a JSON-able dict of medians, ratios and target checks."""
    from easyq_tui import scenes

    out: dict[str, Any] = {
        "n_cpus": os.cpu_count(),
        "quick": quick,
        "load_average": load_average(),
        "scenes": {},
    }
    for name in scenes.names():
        out["scenes"][name] = bench_scene(name, quick)
    return out


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run(quick="--quick" in sys.argv), indent=1))
