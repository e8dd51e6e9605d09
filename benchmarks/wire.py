"""A browser stand-in: viser's wire protocol (msgpack over a websocket) spoken from Python.

The one client of this protocol: the viewer's tests (tests/viewer, tests/tui, tests/study)
and the viewer benchmark (benchmarks/viewer.py) both use it.

Server -> client frames are [8 B inner length][8 B compressed length][zstd msgpack]
[aligned raw buffers]; the msgpack holds {"messages": [{"type": ..., ...}, ...]}.
Client -> server messages are plain msgpack dicts with a "type". A client counts as
connected once it has sent its first ViewerCameraMessage.

The viewer refuses a websocket without its key (easyq_tui/viewer/network.py): give the
client the viewer's URL (`viewer.url`, which carries `?key=`), not just its port.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from typing import Any
from urllib.parse import urlsplit

import msgspec
import viser
import websockets
import zstandard

PROTOCOL = f"viser-v{viser.__version__}"
"""The websocket subprotocol viser's page asks for."""

CAMERA = dict(
    type="ViewerCameraMessage",
    wxyz=(1.0, 0.0, 0.0, 0.0),
    position=(0.0, -3.0, 1.5),
    fov=1.0,
    near=0.01,
    far=100.0,
    image_height=480,
    image_width=640,
    look_at=(0.0, 0.0, 0.3),
    up_direction=(0.0, 0.0, 1.0),
)


def decode(frame: bytes) -> list[dict[str, Any]]:
    """The messages of one server frame."""
    n_inner = int.from_bytes(frame[0:8], "little")
    n_comp = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(
        frame[16 : 16 + n_comp], max_output_size=n_inner
    )
    return list(msgspec.msgpack.decode(inner)["messages"])


def encode(message: dict[str, Any]) -> bytes:
    """One client -> server message as the page sends it."""
    return msgspec.msgpack.encode(message)


def websocket_url(url: str) -> str:
    """The websocket address of a viewer URL: http://h:p/?key=k -> ws://h:p/?key=k."""
    if url.startswith("http://"):
        return "ws://" + url[len("http://") :]
    return url


class FakeClient:
    """One browser tab, run on its own thread and event loop.

    Args:
        url: the viewer's URL with its key (`viewer.url`), or a ws:// address.
        origin: an Origin header to send (a browser always sends one; None sends none).
        headers: more handshake headers (e.g. a Cookie).
        on_frame: called on the client's thread with (perf_counter time of arrival, the
            frame's messages) for every server frame.
        keep: whether to keep every message in `messages` (a long benchmark does not).
    """

    def __init__(
        self,
        url: str,
        *,
        origin: str | None = None,
        headers: dict[str, str] | None = None,
        on_frame: Callable[[float, list[dict[str, Any]]], None] | None = None,
        keep: bool = True,
    ) -> None:
        if not isinstance(url, str):
            raise TypeError("FakeClient needs the viewer's URL (viewer.url), not its port")
        self.url = websocket_url(url)
        self.port = urlsplit(url).port
        self._origin = origin
        self._headers = headers or {}
        self._on_frame = on_frame
        self._keep = keep
        self.messages: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self._loop = asyncio.new_event_loop()
        self._ws: Any = None
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)
        self._thread.start()
        self._call(self._connect())

    def _call(self, coro, timeout: float = 10.0):
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout)

    async def _connect(self) -> None:
        self._ws = await websockets.connect(
            self.url,
            subprotocols=[PROTOCOL],
            max_size=None,
            origin=self._origin,
            additional_headers=self._headers,
        )
        await self._ws.send(encode(CAMERA))
        self._reader = self._loop.create_task(self._read())

    async def _read(self) -> None:
        try:
            async for frame in self._ws:
                now = time.perf_counter()
                msgs = decode(frame)
                if self._on_frame is not None:
                    self._on_frame(now, msgs)
                if self._keep:
                    with self._lock:
                        self.messages.extend(msgs)
        except websockets.ConnectionClosed:
            pass

    def send(self, message: dict[str, Any]) -> None:
        """Send one client -> server message."""
        self._call(self._ws.send(encode(message)))

    def click(self, uuid: str) -> None:
        """Press a GUI button, as the browser does."""
        self.send(dict(type="GuiUpdateMessage", uuid=uuid, updates={"value": True}))

    def of_type(self, type_name: str) -> list[dict[str, Any]]:
        with self._lock:
            return [m for m in self.messages if m.get("type") == type_name]

    def wait_for(self, predicate, timeout: float = 10.0) -> list[dict[str, Any]]:
        """Messages (so far) once predicate(messages) is true; AssertionError on timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                msgs = list(self.messages)
            if predicate(msgs):
                return msgs
            time.sleep(0.02)
        raise AssertionError("the fake client never saw the expected messages")

    def close(self) -> None:
        """Close the tab (a clean websocket close)."""
        self._call(self._ws.close())
        self._stop()

    def drop(self) -> None:
        """Vanish without a close handshake (a killed tab / lost network)."""
        self._ws.transport.abort() if hasattr(self._ws, "transport") else None
        self._stop()

    def _stop(self) -> None:
        # Finish the reader and the websocket's keepalive before stopping the loop; a loop stopped
        # under pending tasks makes asyncio print "Task was destroyed" at garbage collection.
        self._call(self._cancel_tasks())
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(5)
        if not self._thread.is_alive():
            self._loop.close()

    async def _cancel_tasks(self) -> None:
        tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
