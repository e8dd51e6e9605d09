"""Refused browser clients change nothing in the app or the session file (issue 14, item 1).

The real app (Textual Pilot) runs a real session with the real viewer. A page of another
origin that knows the key, and clients without the key, try to answer through the
websocket and to break the buttons; the question on screen, the session's answers and the
file's bytes stay as they were. Then the user's own tab answers, and the key is not in the
session file.
"""

from __future__ import annotations

import asyncio
import math
from urllib.parse import urlsplit

import websockets
from websockets.asyncio.client import connect

from easyq_tui.engine import LoopSession, SessionConfig
from easyq_tui.tui.app import make_app
from easyq_tui.viewer import Viewer
from tests.tui.helpers import TINY, settle

from .fake_client import CAMERA, PROTOCOL, FakeClient, encode, websocket_url


async def until(pilot, condition, what: str, tries: int = 400) -> None:
    for _ in range(tries):
        if condition():
            return
        await pilot.pause(0.025)
    raise AssertionError(f"never happened: {what}")


async def attempt(url: str, origin: str | None, messages: list[dict]) -> str:
    """Connect like an attacking page would and send `messages`; 'refused' or 'open'."""
    try:
        async with connect(url, subprotocols=[PROTOCOL], origin=origin) as ws:
            await ws.send(encode(CAMERA))
            for m in messages:
                await ws.send(encode(m))
            await asyncio.sleep(0.3)
            return "open"
    except websockets.InvalidStatus as exc:
        assert exc.response.status_code == 403
        return "refused"


async def test_refused_clients_leave_the_app_and_the_file_unchanged(tmp_path, monkeypatch):
    monkeypatch.setenv("EASYQ_SESSIONS_DIR", str(tmp_path))
    path = tmp_path / "s.json"
    session = LoopSession.create(SessionConfig(**TINY), path)
    viewer = Viewer(session.scene, port=0)
    app = make_app(session, viewer=viewer)
    async with app.run_test(size=(100, 30)) as pilot:
        await settle(pilot)
        await until(pilot, lambda: app.viewer_url is not None, "the viewer started")
        await until(pilot, lambda: viewer.gui["A"].visible, "question 1 in the browser")
        before = path.read_bytes()
        number = app.screen.question.number
        key = urlsplit(viewer.url).query.removeprefix("key=")
        ws_keyed = websocket_url(viewer.url)
        bare = f"ws://127.0.0.1:{viewer.port}/"
        answer = dict(
            type="GuiUpdateMessage", uuid=viewer.gui["A"]._impl.uuid, updates={"value": True}
        )
        remove = dict(
            type="GuiUpdateMessage", uuid=viewer.gui["B"]._impl.uuid, updates={"removed": True}
        )
        nan = dict(
            type="GuiUpdateMessage", uuid=viewer.gui["time"]._impl.uuid, updates={"value": math.nan}
        )
        results = [
            await attempt(ws_keyed, "http://evil.example", [answer, remove]),
            await attempt(bare, None, [answer, remove]),
            await attempt(bare + "?key=guess", f"http://127.0.0.1:{viewer.port}", [answer]),
            await attempt(bare + f"?key={key[:-1]}", None, [answer]),
        ]
        assert results == ["refused"] * 4
        await pilot.pause(0.5)
        await settle(pilot)
        assert session.records == [] and app.screen.question.number == number
        assert path.read_bytes() == before

        # A client with the key that sends what no page sends changes nothing either...
        assert await attempt(ws_keyed, None, [remove, nan]) == "open"
        await pilot.pause(0.3)
        await settle(pilot)
        assert session.records == [] and path.read_bytes() == before
        assert viewer._policy.dropped == 2

        # ... and the user's own tab still answers.
        client = await asyncio.to_thread(FakeClient, viewer.url)
        try:
            await asyncio.to_thread(
                client.wait_for, lambda m: any(x["type"] == "GuiButtonMessage" for x in m)
            )
            await asyncio.to_thread(client.click, viewer.gui["B"]._impl.uuid)
            await until(pilot, lambda: len(session.records) == 1, "the click was recorded")
            await settle(pilot)
        finally:
            await asyncio.to_thread(client.close)
        assert session.records[0].answer == "B"
        assert key not in path.read_text()
