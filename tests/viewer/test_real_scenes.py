"""The viewer draws each of the four real scenes (easyq_tui.scenes) and plays their rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.viewer import Viewer
from easyq_tui.viewer.nodes import model_visuals

SCENES = [
    "lds",
    "driver",
    "tosser",
    pytest.param("fetch", marks=pytest.mark.slow),  # settling the robot takes a few seconds
]


@pytest.mark.parametrize("name", SCENES)
def test_scene_is_drawn_in_both_copies_and_its_rollouts_play(name):
    from easyq_tui import scenes

    scene = scenes.load(name)
    a, b = (scene.rollout(u) for u in scene.sample_controls(2, np.random.default_rng(3)))
    viewer = Viewer(scene, port=0)
    viewer.start()
    try:
        visuals = model_visuals(scene.model)
        assert len(visuals.geoms) >= 3 and not [r for _, r in visuals.skipped if "type" in r]
        names = dict(zip(visuals.bodies, visuals.body_names, strict=True))
        for v in visuals.geoms:
            for copy in ("cand_a", "cand_b"):
                assert viewer.node(f"/{copy}/{names[v.body]}/{v.name}") is not None
        viewer.set_playing(False)
        viewer.show_pair(a, b, title="Question 1", weak=True)
        moving = viewer._tracks["a"].moving
        assert moving, "nothing moves in option A"
        b0 = moving[0]
        first = viewer.node(f"/cand_a/{names[b0]}").position.copy()
        viewer.playback.seek(a.duration)
        viewer.render_frame(a.duration)  # the last frame, on this thread
        last = a.xpos[-1, b0]
        # Within the writer's tolerance (changes below 5e-5 are not sent).
        np.testing.assert_allclose(viewer.node(f"/cand_a/{names[b0]}").position, last, atol=1e-4)
        assert not np.allclose(first, last)
        for k in range(len(scene.trace_bodies)):
            assert (
                viewer.node(f"/cand_a/trace{k}").visible
                or len(np.unique(a.xpos[:, viewer._trace_ids[k]], axis=0)) < 2
            )
    finally:
        viewer.stop()
