"""The viewer's network policy, attacked with a real websocket client (issue 14, items 1-2).

Handshake: a foreign Origin, a missing or wrong key, a foreign Host are refused (403) before
any viser message is exchanged; the viewer's own URL works. Messages: what viser's page never
sends (removing the answer buttons, dropping their callbacks, a NaN time, an unknown speed,
a share-tunnel request) is dropped, and afterwards a real click still answers and the
animation still runs.
"""

from __future__ import annotations

import http.client
import logging
import math
import time
from urllib.parse import urlsplit

import numpy as np
import pytest
import websockets
from websockets.sync.client import connect

from .conftest import toy_rollout
from .fake_client import CAMERA, PROTOCOL, FakeClient, encode, websocket_url


def uuid(viewer, key: str) -> str:
    return viewer.gui[key]._impl.uuid


def key_of(viewer) -> str:
    return urlsplit(viewer.url).query.removeprefix("key=")


def own_origin(viewer) -> str:
    return f"http://127.0.0.1:{viewer.port}"


def handshake(url: str, *, origin: str | None = None, headers: dict | None = None) -> int:
    """The HTTP status of a websocket handshake: 101 if it opened, else the refusal's."""
    try:
        with connect(
            url,
            subprotocols=[PROTOCOL],
            origin=origin,
            additional_headers=headers or {},
            open_timeout=10,
        ) as ws:
            ws.send(encode(CAMERA))
            ws.recv(timeout=10)  # the server talks to an accepted client
            return 101
    except websockets.InvalidStatus as exc:
        return exc.response.status_code


def get(viewer, path: str, headers: dict | None = None) -> http.client.HTTPResponse:
    """One plain HTTP GET; `headers` may replace Host."""
    conn = http.client.HTTPConnection("127.0.0.1", viewer.port, timeout=10)
    headers = dict(headers or {})
    conn.putrequest("GET", path, skip_host=True, skip_accept_encoding=True)
    conn.putheader("Host", headers.pop("Host", f"127.0.0.1:{viewer.port}"))
    for name, value in headers.items():
        conn.putheader(name, value)
    conn.endheaders()
    response = conn.getresponse()
    if response.status != 101:
        response.read()
    conn.close()
    return response


UPGRADE = {
    "Upgrade": "websocket",
    "Connection": "Upgrade",
    "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
    "Sec-WebSocket-Version": "13",
    "Sec-WebSocket-Protocol": PROTOCOL,
}


# -- handshake ---------------------------------------------------------------------------
def test_the_printed_url_carries_an_unguessable_key(viewer, toy_scene):
    from easyq_tui.viewer import Viewer

    assert viewer.url.startswith(f"http://127.0.0.1:{viewer.port}/?key=")
    assert len(key_of(viewer)) >= 40  # 32 random bytes, URL-safe base64
    other = Viewer(toy_scene, port=0)
    other.start()
    try:
        assert key_of(other) != key_of(viewer)
    finally:
        other.stop()


def test_the_right_key_opens_the_websocket_with_or_without_own_origin(viewer):
    ws_url = websocket_url(viewer.url)
    assert handshake(ws_url) == 101  # no Origin: not a browser
    assert handshake(ws_url, origin=own_origin(viewer)) == 101
    assert handshake(ws_url, origin=f"http://localhost:{viewer.port}") == 101


@pytest.mark.parametrize(
    "origin",
    [
        "http://evil.example",
        "http://evil.example:{port}",
        "http://127.0.0.1:1",  # another local web server (another port is another origin)
        "https://127.0.0.1:{port}",
        "null",  # sandboxed iframes and file:// pages
    ],
)
def test_a_foreign_origin_is_refused_even_with_the_key(viewer, question, origin):
    origin = origin.format(port=viewer.port)
    assert handshake(websocket_url(viewer.url), origin=origin) == 403
    assert viewer._policy.refused == 1
    assert question.got == []


def test_a_missing_or_wrong_key_is_refused(viewer, question):
    base = f"ws://127.0.0.1:{viewer.port}/"
    assert handshake(base) == 403
    assert handshake(base, origin=own_origin(viewer)) == 403
    assert handshake(base + "?key=" + "x" * len(key_of(viewer))) == 403
    assert handshake(base + "?key=" + key_of(viewer)[:-1]) == 403
    # The browser's path: the key in this viewer's cookie, not another port's.
    cookie = viewer._policy.cookie_name
    assert handshake(base, headers={"Cookie": f"{cookie}=nope"}) == 403
    assert handshake(base, headers={"Cookie": f"easyq-viewer-key-1={key_of(viewer)}"}) == 403
    assert handshake(base, headers={"Cookie": f"a=b; {cookie}={key_of(viewer)}"}) == 101
    assert question.got == []


def test_a_refused_client_cannot_answer_and_a_keyed_one_can(viewer, question):
    """The attack of the issue: a page on evil.example clicks Prefer A through the socket."""
    for url, origin in (
        (websocket_url(viewer.url), "http://evil.example"),
        (f"ws://127.0.0.1:{viewer.port}/", None),
    ):
        try:
            with connect(url, subprotocols=[PROTOCOL], origin=origin, open_timeout=10) as ws:
                ws.send(encode(CAMERA))
                ws.send(
                    encode(
                        dict(
                            type="GuiUpdateMessage", uuid=uuid(viewer, "A"), updates={"value": True}
                        )
                    )
                )
                time.sleep(0.5)
        except websockets.InvalidStatus:
            pass
    assert not question.event.wait(0.5) and question.got == []
    assert viewer.gui["A"].disabled is False  # the question is still open
    client = FakeClient(viewer.url, origin=own_origin(viewer))
    try:
        client.click(uuid(viewer, "A"))
        assert question.wait() == ["A"]
    finally:
        client.close()


def test_a_foreign_host_is_refused_dns_rebinding(viewer):
    # evil.example resolving to 127.0.0.1: the browser sends Host and Origin evil.example.
    path = "/?key=" + key_of(viewer)
    own = {"Origin": own_origin(viewer)}
    assert get(viewer, path, {**UPGRADE, **own}).status == 101  # the raw handshake works
    evil = {"Host": f"evil.example:{viewer.port}", "Origin": f"http://evil.example:{viewer.port}"}
    assert get(viewer, path, {**UPGRADE, **evil}).status == 403
    assert get(viewer, path, evil).status == 403
    assert get(viewer, path, {"Host": f"evil.example:{viewer.port}"}).status == 403


def test_http_needs_the_key_and_sets_the_cookie_the_websocket_uses(viewer):
    assert get(viewer, "/").status == 403
    assert get(viewer, "/?key=wrong").status == 403
    page = get(viewer, "/?key=" + key_of(viewer))
    assert page.status == 200 and page.getheader("Content-Type").startswith("text/html")
    cookie = page.getheader("Set-Cookie")
    name = viewer._policy.cookie_name
    assert cookie.startswith(f"{name}={key_of(viewer)};")
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    assert page.getheader("Referrer-Policy") == "no-referrer"
    # A reload without the query works from the cookie (and sets none).
    again = get(viewer, "/", {"Cookie": f"{name}={key_of(viewer)}"})
    assert again.status == 200 and again.getheader("Set-Cookie") is None
    # A fetch from another site is refused even with the key.
    assert get(viewer, "/?key=" + key_of(viewer), {"Origin": "http://evil.example"}).status == 403


def test_on_every_address_the_origin_must_be_the_host_the_page_was_loaded_from(toy_scene):
    from easyq_tui.viewer import Viewer

    v = Viewer(toy_scene, host="0.0.0.0", port=0)
    v.start()
    try:
        ws_url = f"ws://127.0.0.1:{v.port}/?key={key_of(v)}"
        assert v.url.startswith(f"http://127.0.0.1:{v.port}/?key=")
        assert handshake(ws_url, origin=f"http://127.0.0.1:{v.port}") == 101
        assert handshake(ws_url, origin=f"http://192.0.2.7:{v.port}") == 403
        assert handshake(ws_url, origin="http://evil.example") == 403
        assert handshake(f"ws://127.0.0.1:{v.port}/", origin=f"http://127.0.0.1:{v.port}") == 403
    finally:
        v.stop()


def test_the_key_is_never_logged(viewer, question, caplog):
    key = key_of(viewer)
    with caplog.at_level(logging.DEBUG):
        assert handshake(websocket_url(viewer.url), origin="http://evil.example") == 403
        assert get(viewer, f"/?key={key}", {"Origin": "http://evil.example"}).status == 403
        assert handshake(f"ws://127.0.0.1:{viewer.port}/?key={key[:-1]}") == 403
        cookie = f"{viewer._policy.cookie_name}={key}"
        assert handshake(f"ws://127.0.0.1:{viewer.port}/", headers={"Cookie": cookie}) == 101
        client = FakeClient(viewer.url)
        try:
            client.send(dict(type="GuiUpdateMessage", uuid=uuid(viewer, "A"), updates={"x": key}))
            client.wait_for(lambda m: viewer._policy.dropped >= 1)
        finally:
            client.close()
    # Everything the viewer's process logs (this test's own websockets client logs its URL).
    text = "\n".join(r.getMessage() for r in caplog.records if r.name != "websockets.client")
    assert "refused a websocket" in text and "evil.example" in text and "ignored" in text
    assert key not in text and key[:-1] not in text


# -- messages ----------------------------------------------------------------------------
def poses_of(client, name: str) -> int:
    return sum(
        m["type"] == "SetOrientationMessage" and m["name"] == name for m in list(client.messages)
    )


def processed(viewer, client, mark: float = 7.0) -> None:
    """Wait until the server handled everything `client` sent so far.

    A client's messages are handled in order; a camera report ends the sequence and shows up
    in the server's state of that client (whether or not the policy dropped what came before).
    """
    client.send(dict(CAMERA, position=(mark, mark, mark)))
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if any(np.allclose(c.camera.position, mark) for c in viewer._server.get_clients().values()):
            time.sleep(0.2)  # the GUI callbacks run on viser's thread pool
            return
        time.sleep(0.02)
    raise AssertionError("the server never handled the client's camera report")


def assert_still_works(viewer, question, client, toy_model):
    """The animation runs (the clock advances, poses reach the tab) and a click answers."""
    assert viewer.playback.playing
    t0, n0 = viewer.playback.t, poses_of(client, "/cand_b/link1")
    client.wait_for(lambda m: poses_of(client, "/cand_b/link1") > n0 + 3)
    t1 = viewer.playback.t
    assert math.isfinite(t1) and t1 != t0, (t0, t1)
    assert viewer.playback.alive
    client.click(uuid(viewer, "A"))
    assert question.wait() == ["A"]
    # ... and the next question still reaches the buttons.
    viewer.show_pair(
        toy_rollout(toy_model, 0.3, 2.0), toy_rollout(toy_model, 1.2, 0.5), title="Q2", weak=True
    )
    client.click(uuid(viewer, "B"))
    assert question.wait(2) == ["A", "B"]


ATTACKS = {
    "remove the button": ("A", {"removed": True}),
    "drop its callbacks": ("A", {"update_cb": []}),
    "a value and a removal": ("A", {"value": True, "removed": True}),
    "disable it": ("A", {"props": None}),
    "break its sync": ("A", {"sync_cb": 0}),
    "a button value that is no press": ("A", {"value": "x"}),
    "a NaN time": ("time", {"value": math.nan}),
    "an infinite time": ("time", {"value": -math.inf}),
    "a time as text viser would cast": ("time", {"value": "nan"}),
    "a time past the end": ("time", {"value": 1e9}),
    "a NaN speed": ("speed", {"value": "nanx"}),
    "a speed that is not offered": ("speed", {"value": "0x"}),
    "play as a string": ("play", {"value": "no"}),
}


@pytest.mark.parametrize("attack", ATTACKS, ids=list(ATTACKS))
def test_a_gui_update_the_page_never_sends_is_ignored(viewer, question, toy_model, attack):
    target, updates = ATTACKS[attack]
    attacker, user = FakeClient(viewer.url), FakeClient(viewer.url)
    try:
        attacker.send(dict(type="GuiUpdateMessage", uuid=uuid(viewer, target), updates=updates))
        processed(viewer, attacker)
        assert_still_works(viewer, question, user, toy_model)
        assert viewer._policy.dropped == 1
    finally:
        attacker.close()
        user.close()


def test_other_messages_the_page_never_sends_are_ignored(viewer, question, toy_model, monkeypatch):
    import viser._viser

    tunnels = []  # a share tunnel would expose the viewer on share.viser.studio
    monkeypatch.setattr(viser._viser, "ViserTunnel", lambda *a, **k: tunnels.append(a))
    client = FakeClient(viewer.url)
    try:
        bad = [
            dict(type="ShareUrlRequest"),
            dict(
                type="FileTransferStartUpload",
                source_component_uuid=uuid(viewer, "A"),
                transfer_uuid="t",
                filename="f",
                mime_type="x",
                part_count=10**9,
                size_bytes=10**12,
            ),
            dict(type="GuiButtonHoldMessage", uuid=uuid(viewer, "A"), frequency=1.0),
            dict(CAMERA, position=(math.nan, 0.0, 0.0)),
            dict(CAMERA, image_width=-1),
            dict(type="GuiUpdateMessage", uuid="no-such-input", updates={"value": True}),
        ]
        for message in bad:
            client.send(message)
        client._call(client._ws.send(b"\xc1 not msgpack"))
        client._call(client._ws.send("a text frame"))
        processed(viewer, client)
        assert tunnels == []
        # The same connection is still served, and the rest of the viewer works.
        assert_still_works(viewer, question, client, toy_model)
        assert viewer._policy.dropped == len(bad) + 2
    finally:
        client.close()


def test_what_the_page_sends_passes(viewer, question):
    def set_value(key, value):
        client.send(dict(type="GuiUpdateMessage", uuid=uuid(viewer, key), updates={"value": value}))

    client = FakeClient(viewer.url)
    try:
        client.send(dict(CAMERA, position=(1.0, -2.0, 0.5)))
        set_value("speed", "2x")
        set_value("play", False)
        assert until(lambda: viewer.playback.speed == 2.0 and not viewer.playback.playing)
        set_value("time", 0.5)
        assert until(lambda: viewer.playback.t == pytest.approx(0.5))
        client.click(uuid(viewer, "equal"))
        assert question.wait() == ["equal"]
        assert viewer._policy.dropped == 0
    finally:
        client.close()


def until(condition, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.02)
    return condition()


@pytest.mark.slow
def test_easyq_view_prints_the_keyed_url_and_refuses_without_it(tmp_path):
    import re

    from .test_view_command import start_view, stop

    proc, line = start_view(tmp_path)
    try:
        url = re.search(r"http://\S+", line).group(0)
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/\?key=[\w-]{40,}", url), url
        key = urlsplit(url).query.removeprefix("key=")
        port = urlsplit(url).port
        assert handshake(f"ws://127.0.0.1:{port}/") == 403
        assert handshake(websocket_url(url), origin="http://evil.example") == 403
        assert handshake(websocket_url(url), origin=f"http://127.0.0.1:{port}") == 101
    finally:
        code, err = stop(proc)
    assert code == 0, err
    assert "refused a websocket" in err and key not in err
