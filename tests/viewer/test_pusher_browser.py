"""The pusher plug-in (examples/pusher) in the viewer: both arms side by side, in chromium.

The viewer knows nothing of plug-ins: it draws any scene from its MuJoCo model. These tests
check that a scene from outside the package is drawn whole (every geom of gymnasium's
pusher_v5.xml but the hidden table) and that a real browser shows arm A in blue on the left
and arm B in orange on the right.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from easyq_tui.viewer.tracks import TINT_A, TINT_B

from .cdp import both_options as cdp_both_options
from .cdp import halves
from .conftest import CHROMIUM

PUSHER = Path(__file__).resolve().parents[2] / "examples" / "pusher" / "pusher.py"
SIZE = (1400, 900)


@pytest.fixture(scope="module")
def pusher_viewer():
    pytest.importorskip("gymnasium", reason="the pusher example needs the examples extra")
    from easyq_tui import scenes
    from easyq_tui.viewer import Viewer

    from .screenshots import show_question

    scene = scenes.load(str(PUSHER))
    viewer = Viewer(scene, port=0)
    viewer.start()
    a, b = show_question(viewer, scene)
    yield scene, viewer, (a, b)
    viewer.stop()


def test_every_geom_of_the_pusher_is_drawn_in_both_copies(pusher_viewer) -> None:
    from easyq_tui.viewer.geometry import model_visuals

    scene, viewer, (a, _b) = pusher_viewer
    visuals = model_visuals(scene.model, hidden=scene.view_hidden_geoms)
    assert [reason for _, reason in visuals.skipped] == ["hidden by the scene's view"]  # table
    assert len(visuals.geoms) == scene.model.ngeom - 1
    names = dict(zip(visuals.bodies, visuals.body_names, strict=True))
    for v in visuals.geoms:
        for copy in ("cand_a", "cand_b"):
            assert viewer.node(f"/{copy}/{names[v.body]}/{v.name}") is not None
    tips = scene.model.body("tips_arm").id
    np.testing.assert_allclose(viewer.node(f"/cand_a/{names[tips]}").position,
                               a.xpos[-1, tips], atol=1e-4)


@pytest.mark.browser
@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")
def test_chromium_shows_the_blue_arm_left_and_the_orange_arm_right(pusher_viewer, tmp_path) -> None:
    import imageio.v3 as iio

    from .cdp import Browser

    _scene, viewer, _pair = pusher_viewer
    for copy in viewer._copies.values():  # the arms themselves, not their traces
        for trace in copy.traces:
            trace.visible = False
    browser = Browser(CHROMIUM, viewer.url, SIZE)
    try:
        img = browser.wait_for(
            lambda im: cdp_both_options(im, TINT_A, TINT_B, "lr", least=500, tol=60),
            timeout=120)
        iio.imwrite(tmp_path / "pusher.png", img)  # kept by pytest for a look
        counts = halves(img, TINT_A, TINT_B, "lr", tol=60)
        # each arm's tinted links cover thousands of pixels, in its own half only
        assert counts["a_first"] > 1500 and counts["b_second"] > 1500, counts
        assert counts["a_second"] < 50 and counts["b_first"] < 50, counts
    finally:
        browser.close()
