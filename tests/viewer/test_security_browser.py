"""The viewer's key and Origin checks in a real browser (Debian's headless chromium).

One chromium profile goes through what a user and an attacking page would do: the address
without its key is refused; the printed URL (with `?key=`) loads, draws both options and
answers a real click, and nothing the page sends is dropped; a reload without the key works
from the cookie the first load set; and a page of another origin on the same machine (which
gets that cookie, being same-site) cannot open the viewer's websocket.
"""

from __future__ import annotations

import http.server
import json
import threading
import time

import numpy as np
import pytest

from easyq_tui.viewer.tracks import TINT_A, TINT_B

from .conftest import CHROMIUM, toy_rollout

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"
    ),
]

WIDTH, HEIGHT = 1000, 640
PANEL, TOAST = 270, 160  # the control panel on the right, chromium's WebGL toast on top


def draws_both(img: np.ndarray) -> bool:
    """A's blue in the left half of the 3D view and B's orange in the right half."""
    view = img[TOAST:, : WIDTH - PANEL].astype(int)
    mid = view.shape[1] // 2

    def count(tint, cols):
        return int((np.abs(view[:, cols] - np.array(tint)).max(axis=-1) <= 45).sum())

    return count(TINT_A, slice(None, mid)) > 50 and count(TINT_B, slice(mid, None)) > 50


def evaluate(browser, expression: str):
    reply = browser.call(
        "Runtime.evaluate", expression=expression, awaitPromise=True, returnByValue=True
    )
    return reply["result"].get("value")


def navigate(browser, url: str) -> None:
    browser.call("Page.enable")
    browser.call("Page.navigate", url=url)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        if (
            evaluate(browser, "document.readyState") == "complete"
            and evaluate(browser, "location.href") == url
        ):
            return
        time.sleep(0.1)
    raise AssertionError(f"chromium did not load {url.split('?')[0]}")


def until(condition, timeout: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.1)
    return condition()


class EvilSite:
    """Another web page on this machine (another port: another origin, the same site)."""

    def __init__(self) -> None:
        class Page(http.server.BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802 - http.server's name
                body = b"<html><body>cat pictures</body></html>"
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Page)
        self.url = f"http://127.0.0.1:{self.server.server_port}/"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


ATTACK = """
new Promise((resolve) => {
  const ws = new WebSocket(%s, [%s]);
  ws.onopen = () => {
    ws.send(new Uint8Array(%s));
    setTimeout(() => resolve("open"), 500);
  };
  ws.onerror = () => resolve("refused");
  setTimeout(() => resolve("timeout"), 8000);
})
"""


def test_the_printed_url_loads_and_other_pages_are_refused(viewer, toy_model, caplog):
    from .cdp import Browser
    from .fake_client import PROTOCOL, encode

    answers: list[str] = []
    viewer.set_answer_handler(answers.append)
    viewer.set_playing(False)
    viewer.show_pair(
        toy_rollout(toy_model, 1.0, 0.0), toy_rollout(toy_model, -0.6, 1.0), title="Q1", weak=True
    )
    policy = viewer._policy
    bare = f"http://127.0.0.1:{viewer.port}/"
    assert viewer.url.startswith(bare + "?key=")
    evil = EvilSite()
    browser = Browser(CHROMIUM, bare, (WIDTH, HEIGHT))
    try:
        # 1. The address without its key: a refusal that says what to open, no client.
        until(lambda: "needs its key" in (evaluate(browser, "document.body.innerText") or ""))
        assert "needs its key" in evaluate(browser, "document.body.innerText")
        assert policy.refused >= 1 and viewer._server.get_clients() == {}  # page (+ favicon)

        # 2. The printed URL: the page draws both options and a real click answers.
        navigate(browser, viewer.url)
        assert draws_both(browser.wait_for(draws_both)), "the keyed page did not draw"
        assert until(lambda: len(viewer._server.get_clients()) == 1)
        clicked = evaluate(
            browser,
            "(() => { const b = [...document.querySelectorAll('button')]"
            ".filter(x => x.textContent.includes('Prefer A')); b.forEach(x => x.click());"
            " return b.length; })()",
        )
        assert clicked == 1
        assert until(lambda: answers == ["A"]), answers
        # The time slider (arrow keys) and the speed dropdown pass the policy too.
        assert evaluate(
            browser,
            "(() => { const s = document.querySelector('[role=slider]'); s.focus();"
            " return document.activeElement === s; })()",
        )
        for _ in range(3):
            for kind in ("keyDown", "keyUp"):
                browser.call(
                    "Input.dispatchKeyEvent",
                    type=kind,
                    key="ArrowRight",
                    code="ArrowRight",
                    windowsVirtualKeyCode=39,
                )
        assert until(lambda: viewer.playback.t == pytest.approx(0.03)), viewer.playback.t
        evaluate(
            browser, "[...document.querySelectorAll('input')].find(x => x.value === '1x').click()"
        )
        assert until(
            lambda: evaluate(
                browser,
                "(() => { const o = [...document.querySelectorAll('[role=option]')]"
                ".find(x => x.textContent === '2x'); if (o) o.click(); return !!o; })()",
            ),
            timeout=5,
        )
        assert until(lambda: viewer.playback.speed == 2.0), viewer.playback.speed
        assert policy.dropped == 0, "the real page sent something the policy dropped"

        # 3. A reload without the query string connects with the cookie of step 2.
        navigate(browser, bare)
        assert draws_both(browser.wait_for(draws_both)), "the cookie did not let the page in"
        assert until(lambda: len(viewer._server.get_clients()) == 1)
        refused = policy.refused

        # 4. Another page on this machine gets the cookie (same site) but not the websocket,
        #    with a guessed key or none.
        navigate(browser, evil.url)
        viewer.show_pair(
            toy_rollout(toy_model, 0.3, 2.0),
            toy_rollout(toy_model, 1.2, 0.5),
            title="Q2",
            weak=True,
        )
        click = list(
            encode(
                dict(
                    type="GuiUpdateMessage",
                    uuid=viewer.gui["B"]._impl.uuid,
                    updates={"value": True},
                )
            )
        )
        for ws_url in (f"ws://127.0.0.1:{viewer.port}/", f"ws://127.0.0.1:{viewer.port}/?key=x"):
            result = evaluate(
                browser,
                ATTACK % (json.dumps(ws_url), json.dumps(PROTOCOL), click),
            )
            assert result == "refused", result
        assert policy.refused == refused + 2
        # chromium sent this site's cookie (same site): the Origin is what refused it.
        evil_origin = evil.url.rstrip("/")
        reasons = [
            r.getMessage() for r in caplog.records if "refused a websocket" in r.getMessage()
        ]
        assert len(reasons) == 2 and all(f"Origin '{evil_origin}'" in r for r in reasons), reasons
        time.sleep(0.5)
        assert answers == ["A"] and viewer._server.get_clients() == {}
        assert not viewer.gui["B"].disabled  # question 2 is still open
    finally:
        browser.close()
        evil.close()
