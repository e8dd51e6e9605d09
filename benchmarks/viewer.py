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

The client runs in its own process (as a browser would), so its decoding does not compete
for this process's GIL.

The machine is shared: read medians and ratios.
"""

from __future__ import annotations

import asyncio
import os
import time
from typing import Any

import numpy as np

FRAME_TARGET_MS = 2.0
SWITCH_TARGET_MS = 200.0

# A browser counts as connected once it reports its camera: the first message any client sends.
HELLO = dict(
    type="ViewerCameraMessage", wxyz=(1.0, 0.0, 0.0, 0.0), position=(3.0, 0.0, 2.0), fov=1.0,
    near=0.01, far=100.0, image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0),
    up_direction=(0.0, 0.0, 1.0),
)


def _ws_url(viewer: Any) -> str:
    """The viewer's websocket address with its key (the viewer refuses one without)."""
    return "ws://" + viewer.url.removeprefix("http://")


def _client_main(url: str, arrivals: Any, ready: Any) -> None:
    """A browser stand-in in its own process: sends the camera, decodes every frame.

    Puts the perf_counter time (system-wide monotonic clock) of each arrival of B's
    new trace on `arrivals`, and the number of messages decoded when told to stop.
    """
    import msgspec
    import viser
    import websockets
    import zstandard

    async def main() -> None:
        async with websockets.connect(
            url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        ) as ws:
            await ws.send(msgspec.msgpack.encode(HELLO))
            ready.set()
            dec = zstandard.ZstdDecompressor()
            n = 0
            try:
                async for frame in ws:
                    n_inner = int.from_bytes(frame[0:8], "little")
                    n_comp = int.from_bytes(frame[8:16], "little")
                    inner = dec.decompress(frame[16 : 16 + n_comp], max_output_size=n_inner)
                    now = time.perf_counter()
                    for m in msgspec.msgpack.decode(inner)["messages"]:
                        n += 1
                        if (
                            m.get("type") == "SceneNodeUpdateMessage"
                            and m.get("name") == "/cand_b/trace0"
                            and "points" in m["updates"]
                        ):
                            arrivals.put(now)
            except websockets.ConnectionClosed:
                pass
            arrivals.put(-float(n))

    asyncio.run(main())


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
    viewer.server.flush()


def _click_ms(viewer: Any, n: int) -> dict[str, float] | None:
    """Browser click -> answer handler called: a websocket sends the button's GuiUpdateMessage."""
    import threading

    import msgspec
    import viser
    from websockets.sync.client import connect

    got = threading.Event()
    viewer.set_answer_handler(lambda answer: got.set())
    uuid = viewer.gui["A"]._impl.uuid
    seconds = []
    with connect(
        _ws_url(viewer), subprotocols=[f"viser-v{viser.__version__}"], max_size=None
    ) as ws:
        ws.send(msgspec.msgpack.encode(HELLO))
        time.sleep(0.3)
        for _ in range(n):
            got.clear()
            viewer.set_answer_handler(lambda answer: got.set())  # re-arms the buttons
            s = time.perf_counter()
            ws.send(
                msgspec.msgpack.encode(
                    dict(type="GuiUpdateMessage", uuid=uuid, updates={"value": True})
                )
            )
            if got.wait(5.0):
                seconds.append(time.perf_counter() - s)
    return _stats_ms(seconds) if seconds else None


def _setter_frame(viewer: Any, t: float) -> None:
    """Reference: viser's public setters on the moving bodies only, inside atomic()."""
    with viewer.server.atomic():
        for key, track in viewer._tracks.items():
            bodies = viewer.body_nodes[key]
            k = track.frame(t)
            for b in track.moving:
                bodies[b].position = track.xpos[k, b]
                bodies[b].wxyz = track.xquat[k, b]


def _stats_ms(seconds: list[float]) -> dict[str, float]:
    a = np.asarray(seconds) * 1e3
    return {
        "median": round(float(np.median(a)), 4),
        "p90": round(float(np.percentile(a, 90)), 4),
        "max": round(float(a.max()), 4),
        "n": int(a.size),
    }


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
    client = _Client(_ws_url(viewer))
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
        frame = _stats_ms(ours)
        base = _stats_ms(naive)
        switch_ms = _stats_ms(switch)
        return {
            "bodies_drawn": len(viewer.body_nodes["a"]),
            "bodies_moving": len(track.moving),
            "geoms_drawn": len(viewer._visuals.geoms),
            "frame_ms": frame,
            "baseline_all_bodies_ms": base,
            "speedup_vs_baseline": round(base["median"] / max(frame["median"], 1e-9), 2),
            "public_setters_moving_ms": _stats_ms(setters),
            "frame_target_ms": FRAME_TARGET_MS,
            "frame_ok": frame["median"] <= FRAME_TARGET_MS,
            "switch_ms": switch_ms,
            "switch_to_client_ms": _stats_ms(to_client) if to_client else None,
            "switch_target_ms": SWITCH_TARGET_MS,
            "switch_ok": switch_ms["median"] <= SWITCH_TARGET_MS,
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
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "scenes": {},
    }
    for name in scenes.names():
        out["scenes"][name] = bench_scene(name, quick)
    return out


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run(quick="--quick" in sys.argv), indent=1))
