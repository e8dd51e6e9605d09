"""Real-browser checks: Debian's headless chromium renders the viewer page (WebGL in software)."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.viewer.server import TINT_A, TINT_B

from .conftest import CHROMIUM, toy_rollout

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"
    ),
]

WIDTH, HEIGHT = 1000, 640
# The viewer's fixed control panel (260 px at width "small") holds blue and orange buttons,
# and chromium shows a "software WebGL" toast at the top left: look only at the 3D view.
PANEL, TOAST = 270, 160


def tint_pixels(img: np.ndarray, tint: tuple[int, int, int], tol: int = 45) -> np.ndarray:
    return np.abs(img.astype(int) - np.array(tint)).max(axis=-1) <= tol


def sides(img: np.ndarray) -> dict[str, int]:
    """Blue (A) and orange (B) pixel counts in the left and right half of the 3D view."""
    view = img[TOAST:, : WIDTH - PANEL]
    mid = (WIDTH - PANEL) // 2  # the camera looks at the middle between A and B
    blue, orange = tint_pixels(view, TINT_A), tint_pixels(view, TINT_B)
    return {
        "blue_left": int(blue[:, :mid].sum()),
        "blue_right": int(blue[:, mid:].sum()),
        "orange_left": int(orange[:, :mid].sum()),
        "orange_right": int(orange[:, mid:].sum()),
    }


def both_options(img: np.ndarray) -> bool:
    s = sides(img)
    return (
        s["blue_left"] > 50
        and s["blue_left"] > 5 * s["blue_right"]
        and s["orange_right"] > 50
        and s["orange_right"] > 5 * s["orange_left"]
    )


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
