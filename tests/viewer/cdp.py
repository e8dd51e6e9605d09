"""Headless Debian chromium driven over the DevTools protocol (websockets, no playwright).

One browser tab stays open across a test, so a screenshot after show_pair shows that the
live page followed the new question (no reload).
"""

from __future__ import annotations

import base64
import io
import json
import re
import subprocess
import tempfile
import time
import urllib.request

import numpy as np
from websockets.sync.client import connect

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-features=BackForwardCache",  # a page left by navigation closes its websocket
)


class Browser:
    """One chromium process showing one page.

    Args:
        chromium: path to the chromium binary.
        url: the page to open.
        size: (width, height) of the window.
    """

    def __init__(self, chromium: str, url: str, size: tuple[int, int] = (1000, 640)) -> None:
        self._profile = tempfile.TemporaryDirectory(ignore_cleanup_errors=True)
        self.proc = subprocess.Popen(
            [
                chromium,
                *FLAGS,
                f"--user-data-dir={self._profile.name}",
                f"--window-size={size[0]},{size[1]}",
                "--remote-debugging-port=0",
                url,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        port = self._devtools_port()
        page = self._page_target(port)
        self.ws = connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=20)
        self._id = 0
        # --window-size includes the (invisible) browser frame; pin the viewport itself.
        self.call(
            "Emulation.setDeviceMetricsOverride",
            width=size[0],
            height=size[1],
            deviceScaleFactor=1,
            mobile=False,
        )

    def _devtools_port(self, timeout: float = 30.0) -> int:
        deadline = time.monotonic() + timeout
        assert self.proc.stderr is not None
        while time.monotonic() < deadline:
            line = self.proc.stderr.readline()
            m = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
            if m:
                return int(m.group(1))
            if not line and self.proc.poll() is not None:
                break
        raise RuntimeError("chromium did not start its DevTools endpoint")

    @staticmethod
    def _page_target(port: int, timeout: float = 20.0) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as r:
                pages = [t for t in json.load(r) if t.get("type") == "page"]
            if pages:
                return pages[0]
            time.sleep(0.1)
        raise RuntimeError("chromium opened no page")

    def call(self, method: str, **params) -> dict:
        """One DevTools command; returns its result."""
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            reply = json.loads(self.ws.recv(timeout=60))
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(reply["error"])
                return reply["result"]

    def screenshot(self) -> np.ndarray:
        """The page as an (H, W, 3) uint8 array."""
        import imageio.v3 as iio

        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return iio.imread(io.BytesIO(png))[..., :3]

    def wait_for(self, predicate, timeout: float = 60.0, period: float = 0.3) -> np.ndarray:
        """Screenshots until predicate(img) holds; the last one either way."""
        deadline = time.monotonic() + timeout
        img = self.screenshot()
        while not predicate(img) and time.monotonic() < deadline:
            time.sleep(period)
            img = self.screenshot()
        return img

    def close(self) -> None:
        try:
            self.ws.close()
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
            self._profile.cleanup()


# -- pixels -------------------------------------------------------------------------------
PANEL = 270
"""Width of the viewer's docked control panel (width "small"), pixels: not the 3D view."""
TOAST = 160
"""Height of chromium's "software WebGL" toast at the top left, pixels."""
TOAST_WIDTH = 330
"""Its width."""
GIZMO = 80
"""Size of viser's world-axes gizmo in the bottom-left corner, pixels."""


def tint_pixels(img: np.ndarray, tint: tuple[int, int, int], tol: int = 45) -> np.ndarray:
    """(H, W) bool: pixels within `tol` of `tint` in every channel."""
    return np.abs(img.astype(int) - np.array(tint)).max(axis=-1) <= tol


def view_of(img: np.ndarray) -> np.ndarray:
    """The 3D view of a screenshot: without the panel and the toast rows."""
    return img[TOAST:, : img.shape[1] - PANEL]


def halves(img: np.ndarray, a: tuple, b: tuple, split: str = "lr", tol: int = 45) -> dict[str, int]:
    """Pixel counts of colours a and b in the two halves of the 3D view.

    Args:
        img: (H, W, 3) screenshot.
        a, b: RGB of option A and option B.
        split: "lr" (A expected left, B right) or "tb" (A expected top, B bottom).
        tol: colour tolerance (lit, shaded surfaces need more than flat traces).

    Returns:
        {"a_first", "a_second", "b_first", "b_second"}: counts in the half where each is
        expected ("first" = left or top) and in the other.
    """
    view = img[:, : img.shape[1] - PANEL].copy()
    view[-GIZMO:, :GIZMO] = 255  # the world-axes gizmo's red and green blend into orange
    view[:TOAST, :TOAST_WIDTH] = 255  # the toast has an orange bar
    mask_a, mask_b = tint_pixels(view, a, tol), tint_pixels(view, b, tol)
    if split == "lr":
        mid = view.shape[1] // 2
        first, second = np.s_[:, :mid], np.s_[:, mid:]
    else:
        mid = view.shape[0] // 2
        first, second = np.s_[:mid], np.s_[mid:]
    return {
        "a_first": int(mask_a[first].sum()),
        "a_second": int(mask_a[second].sum()),
        "b_first": int(mask_b[first].sum()),
        "b_second": int(mask_b[second].sum()),
    }


def both_options(
    img: np.ndarray, a: tuple, b: tuple, split: str = "lr", least: int = 50, tol: int = 45
) -> bool:
    """A's colour in its half, B's in the other, each clearly more than in the wrong half."""
    s = halves(img, a, b, split, tol)
    return (
        s["a_first"] > least
        and s["a_first"] > 5 * s["a_second"]
        and s["b_second"] > least
        and s["b_second"] > 5 * s["b_first"]
    )


def drawn(img: np.ndarray) -> bool:
    """Not a blank canvas: the 3D view has structure."""
    return float(view_of(img).std()) > 8.0


def close_toasts(browser: Browser) -> None:
    """Click away viser's notifications (the software-WebGL warning), for clean screenshots."""
    browser.call(
        "Runtime.evaluate",
        expression=(
            "document.querySelectorAll('.mantine-Notification-closeButton,"
            " .mantine-Notifications-root button').forEach(b => b.click())"
        ),
    )


def project(
    points: np.ndarray,
    position: tuple[float, float, float],
    look_at: tuple[float, float, float],
    fov_deg: float,
    view: tuple[int, int],
    up: tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """Pixel coordinates of world points in a pinhole camera (viser's perspective camera).

    Args:
        points: (N, 3) world points.
        position: camera position.
        look_at: the point at the centre of the view.
        fov_deg: vertical field of view, degrees.
        view: (width, height) of the 3D canvas, pixels.
        up: world up.

    Returns:
        (N, 2) pixel (x, y), origin at the canvas's top left; points behind the camera get nan.
    """
    position, look_at, up = (np.asarray(v, dtype=float) for v in (position, look_at, up))
    forward = look_at - position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    d = np.asarray(points, dtype=float) - position
    x, y, z = d @ right, d @ true_up, d @ forward
    half = np.tan(np.deg2rad(fov_deg) / 2.0)
    width, height = view
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc_x = np.where(z > 0, x / (z * half * width / height), np.nan)
        ndc_y = np.where(z > 0, y / (z * half), np.nan)
    return np.stack([(ndc_x + 1.0) * width / 2.0, (1.0 - ndc_y) * height / 2.0], axis=1)
