"""The viewer draws each of the four real scenes (easyq_tui.scenes) and plays their rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from easyq_tui.viewer import Viewer
from easyq_tui.viewer.geometry import model_visuals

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
        visuals = model_visuals(scene.model, hidden=getattr(scene, "view_hidden_geoms", ()))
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
                or len(np.unique(a.xpos[:, viewer._stage.trace_ids[k]], axis=0)) < 2
            )
    finally:
        viewer.stop()


CANVAS = (1140, 900)
"""The 3D canvas of a 1400 x 900 window (the docked panel takes 260 px)."""


def _tinted_geoms(scene, visuals) -> set[int]:
    import mujoco

    bodies = {
        mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_BODY, n) for n in scene.tint_bodies
    }
    return {v.geom for v in visuals.geoms if v.body in bodies}


@pytest.mark.parametrize("name", SCENES)
def test_a_is_blue_b_is_orange_and_nothing_else_is(name):
    """Issue 13.4: the moving body of A is blue and of B orange in every scene; no other part
    of the scene has a colour that passes for either."""
    from easyq_tui import scenes
    from easyq_tui.viewer.tracks import TINT_A, TINT_B, _clashes

    scene = scenes.load(name)
    viewer = Viewer(scene, port=0)
    viewer.start()
    try:
        visuals = viewer._stage.visuals
        tinted = _tinted_geoms(scene, visuals)
        assert tinted, f"{name} names no moving body to colour"
        names = dict(zip(visuals.bodies, visuals.body_names, strict=True))
        for key, tint in (("a", TINT_A), ("b", TINT_B)):
            shade = tuple(int(0.6 * c) for c in tint)
            for v in [v for v in visuals.geoms if v.kind != "plane"]:  # grids: no colour
                color = tuple(
                    int(c) for c in viewer.node(f"/cand_{key}/{names[v.body]}/{v.name}").color
                )
                if v.geom in tinted and v.kind != "plane":
                    assert color in (tint, shade), (name, key, v.name, color)
                else:
                    assert not _clashes(color, TINT_A) and not _clashes(color, TINT_B), (
                        name,
                        key,
                        v.name,
                        color,
                    )
        for key, text in (("a", "A"), ("b", "B")):
            assert viewer.node(f"/cand_{key}_label").text == text
            assert viewer.node(f"/cand_{key}_label").visible
    finally:
        viewer.stop()


def _in_frame(scene, viewer, points: np.ndarray, margin: float = 4.0) -> np.ndarray:
    """(N,) bool: the world points land inside the 1400 x 900 window's 3D canvas."""
    from .cdp import project

    px = project(
        points, scene.camera_position, scene.camera_look_at, np.rad2deg(viewer.camera_fov), CANVAS
    )
    return (
        (px[:, 0] > margin)
        & (px[:, 0] < CANVAS[0] - margin)
        & (px[:, 1] > margin)
        & (px[:, 1] < CANVAS[1] - margin)
    )


def _copies(scene, points: np.ndarray) -> list[np.ndarray]:
    offset = np.asarray(scene.side_offset, dtype=float)
    return [points - 0.5 * offset, points + 0.5 * offset]


def test_driver_frames_both_whole_paths_the_other_car_and_the_lane_centres():
    """Issue 20: the whole 5 s of both cars and the lane centres are in frame from the start."""
    from easyq_tui import scenes
    from easyq_tui.scenes import driver

    scene = scenes.load("driver")
    viewer = Viewer(scene, port=0)
    states = driver.ego_states(scene.sample_controls(400, np.random.default_rng(5)))
    paths = np.concatenate([states[..., :2], np.zeros(states.shape[:2] + (1,))], axis=2)
    other = np.concatenate([driver.OTHER[:, :2], np.zeros((len(driver.OTHER), 1))], axis=1)
    # Lane centres from behind the start to past where the other car ends.
    y = np.linspace(-0.5, 3.0, 15)
    lanes = np.array([[x, yy, 0.0] for x in driver.LANE_CENTRES for yy in y])
    label = np.asarray(scene.label_position, dtype=float)[None]
    for copy_paths, copy_other, copy_lanes, copy_label in zip(
        _copies(scene, paths.reshape(-1, 3)),
        _copies(scene, other),
        _copies(scene, lanes),
        _copies(scene, label),
        strict=True,
    ):
        whole = _in_frame(scene, viewer, copy_paths).reshape(len(states), -1).all(axis=1)
        assert whole.mean() >= 0.95, f"only {whole.mean():.0%} of ego paths wholly in frame"
        assert _in_frame(scene, viewer, copy_other).all()
        assert _in_frame(scene, viewer, copy_lanes).all()
        assert _in_frame(scene, viewer, copy_label).all()
    marks = scene.view_marks()
    xs = np.unique(np.round(np.concatenate([m.segments[:, :, 0].ravel() for m in marks]), 3))
    np.testing.assert_allclose(xs, driver.LANE_CENTRES)  # the dotted lines are the centres


def test_tosser_is_seen_from_the_side_with_both_baskets_and_a_ruler_every_quarter_metre():
    """Issue 20: camera perpendicular to the toss; baskets, arcs and the ruler in frame."""
    import mujoco

    from easyq_tui import scenes
    from easyq_tui.scenes import tosser

    scene = scenes.load("tosser")
    viewer = Viewer(scene, port=0)
    view = np.asarray(scene.camera_look_at) - np.asarray(scene.camera_position)
    toss = np.array([0.0, -1.0, 0.0])
    horizontal = view * np.array([1.0, 1.0, 0.0])
    # The view's horizontal direction is across the toss, not along it (it was along it).
    assert abs(horizontal @ toss) / np.linalg.norm(horizontal) < 0.1
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    baskets = [
        data.geom_xpos[g] + s * np.array([0.0, 0.12, 0.0])
        for g in range(model.ngeom)
        if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g).split("_")[0] in ("red", "green")
        for s in (-1, 1)
    ]
    q = scene.simulate(scene.sample_controls(40, np.random.default_rng(2)))
    arcs = np.stack(
        [
            np.zeros(q.shape[:2]),
            tosser.OBJECT_START[1] + q[:, :, tosser.OBJ_Y],
            tosser.OBJECT_START[2] + q[:, :, tosser.OBJ_Z],
        ],
        axis=-1,
    ).reshape(-1, 3)
    (ruler,) = scene.view_marks()
    texts = [t for t, _ in ruler.texts]
    assert texts == [f"{0.25 * k:g} m" for k in range(8)]  # 0 m ... 1.75 m from the post
    ticks = np.array([p for _, p in ruler.texts])
    np.testing.assert_allclose(-ticks[:, 1], 0.25 * np.arange(8))
    for points in (np.array(baskets), arcs, ticks):
        for copy in _copies(scene, points):
            assert _in_frame(scene, viewer, copy).all()


def test_lds_shows_position_1_on_every_rail():
    """Issue 20: a target bar at position 1 across the three rails of each copy, in frame."""
    import mujoco

    from easyq_tui import scenes
    from easyq_tui.scenes import lds

    scene = scenes.load("lds")
    viewer = Viewer(scene, port=0)
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    markers = np.array([data.geom_xpos[model.geom(f"marker{k}").id] for k in (1, 2, 3)])
    origins = np.array([data.geom_xpos[model.geom(f"origin{k}").id] for k in (1, 2, 3)])
    np.testing.assert_allclose(markers[:, 2] - origins[:, 2], lds.DISPLAY_SCALE * lds.TARGET)
    target = scene.view_marks()[0]
    (segment,) = target.segments
    assert segment[0, 0] < markers[:, 0].min() and segment[1, 0] > markers[:, 0].max()
    np.testing.assert_allclose(segment[:, 2], markers[0, 2])  # the bar is at position 1
    assert [t for t, _ in target.texts] == ["1"]
    for copy in _copies(scene, np.concatenate([markers, origins, segment])):
        assert _in_frame(scene, viewer, copy).all()
    assert "speed" in scene.view_note and "distance" in scene.view_note


def test_the_panel_explains_the_features_highlights_the_focus_and_shows_the_chances():
    """Issue 20: one line per feature; the question's main feature marked; answer chances."""
    from easyq_tui import scenes

    scene = scenes.load("lds")
    controls = scene.sample_controls(2, np.random.default_rng(4))
    fa, fb = scene.features(controls)
    a, b = (scene.rollout(u) for u in controls)
    viewer = Viewer(scene, port=0)
    viewer.start()
    try:
        viewer.show_pair(a, b, title="Question 1", weak=True)  # the old call still works
        text = viewer.gui["features"].content
        assert all(f"**{n}**" in text for n in scene.feature_names) and "▶" not in text
        assert not viewer.gui["chance"].visible
        weights = np.zeros(scene.d)
        weights[3] = 1.0
        probs = {"A": 0.62, "B": 0.3, "equal": 0.08}
        viewer.show_pair(
            a, b, title="Question 2", weak=True, features=(fa, fb), weights=weights, probs=probs
        )
        lines = viewer.gui["features"].content.splitlines()
        rows = [line for line in lines if line.startswith("- ")]
        assert len(rows) == scene.d
        assert rows[3].startswith(f"- ▶ **{scene.feature_names[3]}**")
        assert sum("▶" in r for r in rows) == 1
        assert viewer.gui["chance"].visible
        assert "A 62 %" in viewer.gui["chance"].content
        assert "about equal 8 %" in viewer.gui["chance"].content
        viewer.show_pair(a, b, title="Q3", weak=False, features=(fa, fb), focus=0)
        rows = [r for r in viewer.gui["features"].content.splitlines() if r.startswith("- ")]
        assert rows[0].startswith("- ▶")
        with pytest.raises(ValueError, match="features"):
            viewer.show_pair(a, b, title="Q", weak=False, features=(fa[:2], fb))
        viewer.show_single(a, title="Best")
        assert "▶" not in viewer.gui["features"].content and not viewer.gui["chance"].visible
    finally:
        viewer.stop()
