"""Real-browser checks: Debian's headless chromium renders the viewer page (WebGL in software)."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.viewer.tracks import TINT_A, TINT_B

from .cdp import PANEL, TOAST, halves
from .cdp import both_options as cdp_both_options
from .conftest import CHROMIUM, toy_rollout

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"
    ),
]

WIDTH, HEIGHT = 1000, 640


def sides(img: np.ndarray) -> dict[str, int]:
    """Blue (A) and orange (B) pixel counts in the left and right half of the 3D view."""
    return halves(img, TINT_A, TINT_B, "lr")


def both_options(img: np.ndarray) -> bool:
    return cdp_both_options(img, TINT_A, TINT_B, "lr")


def test_screenshots_show_both_options_and_follow_the_question(viewer, toy_model, tmp_path):
    import imageio.v3 as iio

    from .cdp import Browser

    viewer.set_answer_handler(lambda answer: None)
    viewer.set_playing(False)  # fixed frames: the screenshots differ only by the pair
    viewer.show_pair(
        toy_rollout(toy_model, 1.0, 0.0),
        toy_rollout(toy_model, -0.6, 1.0),
        title="Question 1",
        weak=True,
    )
    browser = Browser(CHROMIUM, viewer.url, (WIDTH, HEIGHT))
    try:
        first = browser.wait_for(both_options)
        iio.imwrite(tmp_path / "question1.png", first)
        assert first.shape == (HEIGHT, WIDTH, 3)
        assert first.std() > 10, "blank screenshot"
        assert both_options(first), sides(first)  # A's blue trace left, B's orange right

        viewer.show_pair(
            toy_rollout(toy_model, -0.5, 2.0),
            toy_rollout(toy_model, 0.4, 0.5),
            title="Question 2",
            weak=False,
        )

        def moved(img):
            diff = np.abs(img.astype(int) - first.astype(int)).max(axis=-1) > 30
            return diff[TOAST:, : WIDTH - PANEL].sum() > 500

        second = browser.wait_for(moved, timeout=30)
        iio.imwrite(tmp_path / "question2.png", second)
        assert moved(second), "the open page did not follow the new question"
        assert both_options(second), sides(second)
    finally:
        browser.close()


# -- the four real scenes: one viewer server per scene, shared by its tests ---------------
SCENE_SIZE = (1400, 900)  # the window a person uses; the trials were at this size
RELOAD_SIZE = (900, 560)  # smaller: ten software-rendered loads per scene
RELOADS = {"lds": 4, "fetch": 4, "driver": 2, "tosser": 2}
"""Fresh loads per scene: four where a blank or half-drawn page was reported (LDS, Fetch),
two elsewhere (each software-rendered load takes 5-17 s; ten per scene cost the suite 2.5 min,
loaded). The other browser tests each open fresh pages too."""
DRAW_TIMEOUT = 90.0  # seconds; a load under a busy machine took up to 16 s


def split_of(name: str) -> str:
    from .screenshots import SPLIT

    return SPLIT.get(name, "lr")


@pytest.fixture(scope="module", params=["lds", "driver", "tosser", "fetch"])
def scene_viewer(request):
    """A started viewer of one real scene, showing a question paused at its end."""
    from easyq_tui import scenes
    from easyq_tui.viewer import Viewer

    from .screenshots import show_question

    scene = scenes.load(request.param)
    viewer = Viewer(scene, port=0)
    viewer.start()
    a, b = show_question(viewer, scene)
    yield request.param, scene, viewer, (a, b)
    viewer.stop()


def horizontal_extent(mask: np.ndarray, least: int = 2) -> int:
    """Width in pixels of the columns holding at least `least` pixels of the mask."""
    cols = np.flatnonzero(mask.sum(axis=0) >= least)
    return int(cols[-1] - cols[0] + 1) if len(cols) else 0


def label_ink(img: np.ndarray, anchor: np.ndarray) -> int:
    """Dark (text) pixels in the box a bottom-centred label occupies above `anchor` (x, y)."""
    x, y = int(round(anchor[0])), int(round(anchor[1]))
    box = img[max(y - 48, 0) : max(y, 0), max(x - 22, 0) : x + 22]
    return int((box.max(axis=-1) < 90).sum())


def test_each_scene_shows_a_and_b_in_their_halves_and_the_finish_shows_one(scene_viewer, tmp_path):
    """Issue 13.4 / 20: both options' colours in their halves; after finish only one copy
    (no orange, no stray "B" label); Tosser seen from the side."""
    import imageio.v3 as iio

    from .cdp import Browser, project

    name, scene, viewer, (a, b) = scene_viewer
    split = split_of(name)
    if name == "tosser":
        # The two tosses that go farthest: seen end-on their arcs would be vertical lines.
        controls = scene.sample_controls(32, np.random.default_rng(1))
        far = np.argsort(scene.raw_features(controls)[:, 0])[-2:]
        a, b = (scene.rollout(u) for u in controls[far])
        viewer.show_pair(a, b, title="Question 1", weak=True)
        viewer.playback.seek(a.duration)
        viewer.render_frame(a.duration)
    width, height = SCENE_SIZE
    canvas = (width - 260, height)  # the docked panel is 260 px wide
    offset = np.asarray(scene.side_offset, dtype=float)
    top = viewer._stage.label_position
    label_b = project(
        (top + 0.5 * offset)[None],
        scene.camera_position,
        scene.camera_look_at,
        np.rad2deg(viewer.camera_fov),
        canvas,
    )[0]
    browser = Browser(CHROMIUM, viewer.url, SCENE_SIZE)
    try:
        # The labels' text is drawn a little after the geometry (its font is loaded then).
        img = browser.wait_for(
            lambda im: cdp_both_options(im, TINT_A, TINT_B, split) and label_ink(im, label_b) > 20,
            timeout=DRAW_TIMEOUT,
        )
        counts = halves(img, TINT_A, TINT_B, split)
        assert cdp_both_options(img, TINT_A, TINT_B, split), (name, counts)
        # Not only the traces: the moving bodies themselves are blue in A and orange in B.
        traces = [h for copy in viewer._copies.values() for h in copy.traces]
        shown = [h.visible for h in traces]
        for h in traces:
            h.visible = False
        bodies = browser.wait_for(
            lambda im: cdp_both_options(im, TINT_A, TINT_B, split, least=15, tol=60), timeout=30
        )
        for h, v in zip(traces, shown, strict=True):
            h.visible = v
        iio.imwrite(tmp_path / f"{name}-bodies.png", bodies)  # kept by pytest for a look
        iio.imwrite(tmp_path / f"{name}.png", img)
        assert cdp_both_options(bodies, TINT_A, TINT_B, split, least=15, tol=60), (
            "the moving bodies are not in the options' colours",
            halves(bodies, TINT_A, TINT_B, split, tol=60),
        )
        ink_pair = label_ink(img, label_b)
        assert ink_pair > 20, f"no 'B' label drawn where expected ({label_b})"
        if name == "tosser":
            view = img[:, : width - PANEL]
            mid = view.shape[0] // 2
            blue = tint_mask(view[:mid], TINT_A)
            orange = tint_mask(view[mid:], TINT_B)
            extent = horizontal_extent(blue), horizontal_extent(orange)
            # From behind the post (the old view) both arcs were ~20 px wide vertical lines.
            assert min(extent) >= width / 10 and sum(extent) >= width / 4, extent

        viewer.show_single(a, title="The best trajectory under what you taught it")
        viewer.playback.seek(a.duration)
        viewer.render_frame(a.duration)

        def single(im):
            s = halves(im, TINT_A, TINT_B, split)
            return s["b_first"] + s["b_second"] < 20 and s["a_first"] + s["a_second"] > 50

        finish = browser.wait_for(single, timeout=DRAW_TIMEOUT)
        s = halves(finish, TINT_A, TINT_B, split)
        assert single(finish), (name, s)  # one copy, A's colour only
        ink_single = label_ink(finish, label_b)
        assert ink_single < 0.2 * ink_pair, f"a stray 'B' label over the finish view ({ink_single})"
    finally:
        browser.close()


def tint_mask(img: np.ndarray, tint) -> np.ndarray:
    from .cdp import tint_pixels

    return tint_pixels(img, tint)


def test_each_scene_draws_on_every_fresh_page_load(scene_viewer):
    """Issue 20: loads in a row (RELOADS: four for LDS and Fetch), a fresh browser each, all drawn."""
    import time

    from .cdp import Browser
    from .screenshots import show_question

    name, scene, viewer, _ = scene_viewer
    show_question(viewer, scene)  # another test may have left the finish view on
    split = split_of(name)
    seconds = []
    for k in range(RELOADS[name]):
        t0 = time.monotonic()
        browser = Browser(CHROMIUM, viewer.url, RELOAD_SIZE)
        try:
            img = browser.wait_for(
                lambda im: cdp_both_options(im, TINT_A, TINT_B, split, least=20),
                timeout=DRAW_TIMEOUT,
                period=0.5,
            )
            seconds.append(time.monotonic() - t0)
            assert img.std() > 10, f"load {k + 1}: blank page"
            assert cdp_both_options(img, TINT_A, TINT_B, split, least=20), (
                f"load {k + 1} of {name} not drawn after {DRAW_TIMEOUT:.0f} s",
                halves(img, TINT_A, TINT_B, split),
            )
        finally:
            browser.close()
    print(f"{name}: drawn after {np.median(seconds):.1f} s median, {max(seconds):.1f} s max")
