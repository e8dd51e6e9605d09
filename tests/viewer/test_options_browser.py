"""Three options in Debian's headless chromium (issue 17): three colours in three regions of the
3D view, the key moments marked on the time slider, and its button moving the playback time."""

from __future__ import annotations

import time

import numpy as np
import pytest

from easyq_tui.viewer.tracks import LABELS, TINTS

from .cdp import GIZMO, PANEL, TOAST, TOAST_WIDTH, tint_pixels
from .conftest import CHROMIUM

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"
    ),
]

SIZE = (1400, 900)


def regions(img: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """(k, k) pixel counts: row i = option i's colour, column j = the j-th region from the left.

    Args:
        img: (H, W, 3) screenshot.
        bounds: (k - 1,) x pixels between neighbouring copies.
    """
    k = len(bounds) + 1
    view = img[:, : img.shape[1] - PANEL].copy()
    view[-GIZMO:, :GIZMO] = 255  # the world-axes gizmo's red and green blend into orange
    view[:TOAST, :TOAST_WIDTH] = 255  # the software-WebGL toast has an orange bar
    edges = np.concatenate([[0], np.round(bounds).astype(int), [view.shape[1]]])
    counts = np.zeros((k, k), dtype=int)
    for i, label in enumerate(LABELS[:k]):
        mask = tint_pixels(view, TINTS[label])
        for j in range(k):
            counts[i, j] = int(mask[:, edges[j] : edges[j + 1]].sum())
    return counts


def each_in_its_region(img: np.ndarray, bounds: np.ndarray, least: int = 50) -> bool:
    """Every option's colour is in its own region, clearly more than in all others."""
    c = regions(img, bounds)
    own = np.diag(c)
    return bool((own > least).all() and (own > 5 * (c.sum(axis=1) - own)).all())


def copy_bounds(viewer, k: int) -> np.ndarray:
    """(k - 1,) x pixels halfway between the copies' label anchors, as the camera sees them."""
    from .cdp import project

    stage = viewer._stage
    anchors = stage.positions(k) + stage.label_position
    px = project(anchors, stage.camera_for(k), stage.camera_look_at,
                 np.rad2deg(stage.camera_fov), (SIZE[0] - 260, SIZE[1]))
    return (px[1:, 0] + px[:-1, 0]) / 2.0


def evaluate(browser, expression: str):
    reply = browser.call(
        "Runtime.evaluate", expression=expression, awaitPromise=True, returnByValue=True
    )
    return reply["result"].get("value")


def test_three_options_in_three_colours_and_the_key_moment_button(tmp_path):
    import imageio.v3 as iio

    from easyq_tui import scenes
    from easyq_tui.viewer import Viewer

    from .cdp import Browser, close_toasts
    from .screenshots import question_pair

    scene = scenes.load("lds")
    pair, _ = question_pair(scene, seed=3)
    controls = np.concatenate([pair, scene.sample_controls(1, np.random.default_rng(5))])
    feats = scene.features(controls)
    viewer = Viewer(scene, port=0)
    viewer.start()
    browser = None
    try:
        viewer.set_answer_handler(lambda _word: None)
        viewer.set_playing(False)
        viewer.show_options(
            [scene.rollout(u) for u in controls],
            title="Question 1",
            features=feats,
            probs=[0.5, 0.3, 0.2],
            controls=controls,
        )
        duration = viewer.playback.duration
        viewer.playback.seek(duration)  # the whole traces, the beads where they stop
        viewer.render_frame(duration)
        moments = viewer.moments
        assert moments, "no key moments for three different trajectories"
        bounds = copy_bounds(viewer, 3)
        browser = Browser(CHROMIUM, viewer.url, SIZE)
        img = browser.wait_for(lambda im: each_in_its_region(im, bounds), timeout=90)
        close_toasts(browser)
        time.sleep(1.0)
        img = browser.wait_for(lambda im: each_in_its_region(im, bounds), timeout=10)
        iio.imwrite(tmp_path / "lds-three-options.png", img)
        assert each_in_its_region(img, bounds), (bounds, regions(img, bounds))
        # The slider shows a mark per key moment; the button pauses there.
        marks = evaluate(
            browser,
            "[...document.querySelectorAll('.mantine-Slider-markLabel')].map(x => x.textContent)",
        )
        written = [m.label for m in viewer.gui["time"]._marks if m.label is not None]
        assert written and marks == written, marks
        pressed = evaluate(
            browser,
            "(() => { const b = [...document.querySelectorAll('button')]"
            ".filter(x => x.textContent.includes('Jump to key moment')); b.forEach(x => x.click());"
            " return b.length; })()",
        )
        assert pressed == 1
        deadline = time.monotonic() + 10
        while viewer.playback.t != pytest.approx(moments[0]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert viewer.playback.t == pytest.approx(moments[0]) and not viewer.playback.playing
        assert viewer._policy.dropped == 0, "the page sent something the policy dropped"
    finally:
        if browser is not None:
            browser.close()
        viewer.stop()
