"""Server-side scene-graph checks on a real viser server (no browser)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import viser

from easyq_tui.viewer import Viewer, host_warning
from easyq_tui.viewer.geometry import SUPPORTED_TYPES, model_visuals

from .conftest import toy_rollout

HANDLE_OF_KIND = {
    "box": viser.BoxHandle,
    "sphere": viser.IcosphereHandle,
    "cylinder": viser.CylinderHandle,
    "plane": viser.GridHandle,
    "capsule": viser.MeshHandle,
    "ellipsoid": viser.MeshHandle,
    "mesh": viser.MeshHandle,
}


def wait_until(predicate, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return False


def test_every_geom_type_is_drawn_in_both_copies(viewer, toy_model):
    visuals = model_visuals(toy_model)
    assert {v.kind for v in visuals.geoms} == set(SUPPORTED_TYPES.values())
    names = dict(zip(visuals.bodies, visuals.body_names, strict=True))
    for v in visuals.geoms:
        for copy in ("/cand_a", "/cand_b"):
            handle = viewer.node(f"{copy}/{names[v.body]}/{v.name}")
            assert isinstance(handle, HANDLE_OF_KIND[v.kind]), (copy, v.name, v.kind)
    # The group-3 collision box is not drawn (it would duplicate visuals).
    assert viewer.node("/cand_a/world/ghost") is None
    assert viewer.node("/cand_b/world/ghost") is None


def test_static_geometry_is_in_both_copies_at_the_side_offset(viewer, toy_scene):
    for copy in ("/cand_a", "/cand_b"):
        assert isinstance(viewer.node(f"{copy}/world/floor"), viser.GridHandle)
        assert isinstance(viewer.node(f"{copy}/world/post"), viser.CylinderHandle)
    offset = np.array(toy_scene.side_offset)
    np.testing.assert_allclose(viewer.node("/cand_a").position, -offset / 2)
    np.testing.assert_allclose(viewer.node("/cand_b").position, offset / 2)
    assert viewer.node("/cand_a_label").text == "A"
    assert viewer.node("/cand_b_label").text == "B"


def test_geom_colours_come_from_rgba_or_material(viewer):
    assert tuple(viewer.node("/cand_a/base/base_box").color) == (
        229,
        26,
        26,
    )  # float32 0.9 * 255 = 229.4999
    # hand_mesh has the default rgba and material "green" -> the material's colour.
    assert tuple(viewer.node("/cand_b/hand/hand_mesh").color) == (26, 204, 51)


def test_mesh_vertices_are_drawn_at_geom_pos(viewer, toy_model):
    mesh = viewer.node("/cand_a/hand/hand_mesh")
    g = toy_model.geom("hand_mesh").id
    np.testing.assert_allclose(mesh.position, toy_model.geom_pos[g])
    np.testing.assert_allclose(mesh.wxyz, toy_model.geom_quat[g])
    # MuJoCo re-centred the tetrahedron: the drawn vertices are around 0.
    assert abs(mesh.vertices.mean(axis=0)).max() < 0.03


def test_poses_change_over_time_during_playback(viewer, toy_model):
    a, b = toy_rollout(toy_model, 1.0, 0.0), toy_rollout(toy_model, -0.6, 1.0)
    viewer.show_pair(a, b, title="Question 1", weak=True)
    link = {k: viewer.node(f"/cand_{k}/link1") for k in "ab"}
    ball = viewer.node("/cand_a/ball")
    first = {k: link[k].wxyz.copy() for k in "ab"}
    first_ball = ball.position.copy()
    assert wait_until(lambda: viewer.playback.t > 0.4)
    for k in "ab":
        assert not np.allclose(link[k].wxyz, first[k]), k
    assert not np.allclose(ball.position, first_ball)
    # A and B play different rollouts.
    assert not np.allclose(link["a"].wxyz, link["b"].wxyz)


def test_paused_playback_holds_the_pose_and_seek_renders(viewer, toy_model):
    a, b = toy_rollout(toy_model, 1.0, 0.0), toy_rollout(toy_model, -0.6, 1.0)
    viewer.show_pair(a, b, title="Question 1", weak=False)
    viewer.playback.set_playing(False)
    viewer.playback.seek(1.0)
    link = viewer.node("/cand_a/link1")
    k = int(1.0 * a.fps)  # frame 30 of 60
    b1 = toy_model.body("link1").id
    assert wait_until(lambda: np.allclose(link.wxyz, a.xquat[k, b1]))
    time.sleep(0.2)
    assert np.allclose(link.wxyz, a.xquat[k, b1])
    assert viewer.playback.t == pytest.approx(1.0)


def test_only_moving_bodies_are_updated_per_frame(viewer, toy_model):
    a = toy_rollout(toy_model, 1.0, 0.0)
    track = viewer._stage.track(a)
    moving = {toy_model.body(b).name for b in track.moving}
    assert moving == {"link1", "link2", "hand", "ball"}
    assert {toy_model.body(b).name for b in track.still} == {"world", "base"}


def test_show_pair_swaps_poses_and_traces_without_rebuilding(viewer, toy_model):
    a1, b1 = toy_rollout(toy_model, 1.0, 0.0), toy_rollout(toy_model, -0.6, 1.0)
    viewer.show_pair(a1, b1, title="Question 1", weak=True)
    before = {name: viewer.node(name) for name in ("/cand_a/link1", "/cand_b/hand/hand_mesh")}
    viewer.playback.set_playing(False)
    a2, b2 = toy_rollout(toy_model, 0.3, 2.0), toy_rollout(toy_model, 1.2, 0.5)
    viewer.show_pair(a2, b2, title="Question 2", weak=False)
    for name, handle in before.items():
        assert viewer.node(name) is handle  # same nodes: nothing rebuilt
    hand = toy_model.body("hand").id
    np.testing.assert_allclose(viewer.node("/cand_a/hand").position, a2.xpos[0, hand])
    np.testing.assert_allclose(viewer.node("/cand_b/hand").position, b2.xpos[0, hand])
    trace_a = viewer.node("/cand_a/trace0")
    np.testing.assert_allclose(trace_a.points[0], a2.xpos[0, hand], atol=1e-6)
    np.testing.assert_allclose(trace_a.points[-1], a2.xpos[-1, hand], atol=1e-6)
    assert trace_a.visible and viewer.node("/cand_b/trace1").visible
    assert tuple(trace_a.color) != tuple(viewer.node("/cand_b/trace0").color)
    assert viewer.last_switch_seconds is not None


def test_show_single_hides_b_and_the_answer_buttons(viewer, toy_model):
    viewer.set_answer_handler(lambda answer: None)
    viewer.show_single(toy_rollout(toy_model, 1.0, 0.0), title="Best trajectory")
    assert viewer.node("/cand_a").visible and not viewer.node("/cand_b").visible
    np.testing.assert_allclose(viewer.node("/cand_a").position, 0.0)
    assert not any(viewer.gui[k].visible for k in ("A", "B", "equal"))
    # Issue 13.4: no stray "B" over the single trajectory, and no "A" either (nothing to
    # tell apart); the label moved with its copy.
    assert not viewer.node("/cand_b_label").visible
    assert not viewer.node("/cand_a_label").visible
    viewer.show_pair(toy_rollout(toy_model, 1, 0), toy_rollout(toy_model, 1, 1), title="Q", weak=1)
    assert viewer.node("/cand_b").visible
    assert viewer.node("/cand_a_label").visible and viewer.node("/cand_b_label").visible
    offset = np.asarray(viewer.scene.side_offset)
    np.testing.assert_allclose(
        viewer.node("/cand_b_label").position - viewer.node("/cand_a_label").position, offset
    )


def test_question_focus_weighs_the_difference_by_the_mean_weights():
    from easyq_tui.viewer.panel import question_focus

    a, b = np.array([1.0, 0.0, 3.0]), np.array([0.0, 0.5, 0.0])
    assert question_focus(a, b) == 2  # largest |difference| without weights
    assert question_focus(a, b, np.array([0.9, 0.1, 0.05])) == 0  # 0.9 > 0.05 * 3 = 0.15
    assert question_focus(a, b, np.array([0.0, -0.8, 0.0])) == 1
    assert question_focus(a, b, np.zeros(3)) == 2  # the prior's mean: back to the difference


def test_buttons_follow_the_handler_and_the_question_kind(viewer, toy_model):
    a, b = toy_rollout(toy_model, 1.0, 0.0), toy_rollout(toy_model, -0.6, 1.0)
    viewer.show_pair(a, b, title="Question 1", weak=True)
    assert not any(viewer.gui[k].visible for k in ("A", "B", "equal"))  # no handler yet
    got = []
    viewer.set_answer_handler(got.append)
    assert all(viewer.gui[k].visible for k in ("A", "B", "equal"))
    viewer.show_pair(a, b, title="Question 2", weak=False)
    assert viewer.gui["A"].visible and viewer.gui["B"].visible and not viewer.gui["equal"].visible
    viewer.set_answer_handler(None)
    assert not viewer.gui["A"].visible


def test_rollout_of_another_model_is_refused(viewer, toy_model):
    a = toy_rollout(toy_model, 1.0, 0.0)
    bad = type(a)(a.fps, a.xpos[:, :3], a.xquat[:, :3])
    with pytest.raises(ValueError, match="do not match"):
        viewer.show_pair(bad, a, title="Q", weak=False)


def test_stop_ends_the_playback_thread_and_is_idempotent(toy_scene):
    v = Viewer(toy_scene, port=0)
    v.start()
    assert v.playback.alive
    v.stop()
    v.stop()
    assert not v.playback.alive
    assert not [t for t in threading.enumerate() if t.name == "easyq-viewer-playback"]


def test_port_comes_from_the_server(toy_scene):
    v1 = Viewer(toy_scene, port=0)
    v1.start()
    try:
        v2 = Viewer(toy_scene, port=v1.port)  # busy: viser moves on, the url must follow
        v2.start()
        try:
            assert v2.port != v1.port and v2.url.startswith(f"http://127.0.0.1:{v2.port}/?key=")
        finally:
            v2.stop()
    finally:
        v1.stop()


@pytest.mark.parametrize(
    ("host", "warns"),
    [
        ("127.0.0.1", False),
        ("localhost", False),
        ("::1", False),
        ("127.0.0.2", False),
        ("0.0.0.0", True),
        ("192.168.1.20", True),
        ("myhost.example", True),
        ("::", True),
    ],
)
def test_host_warning(host, warns):
    text = host_warning(host)
    assert (text is not None) == warns
    if warns:
        assert "anyone" in text and "answer" in text


def test_an_address_of_another_machine_fails_fast(toy_scene):
    from easyq_tui.errors import EasyqError

    # 192.0.2.1 is TEST-NET-1 (never assigned); viser alone would retry and then hang.
    with pytest.raises(EasyqError, match="cannot listen on '192.0.2.1'"):
        Viewer(toy_scene, host="192.0.2.1", port=0).start()


def test_a_stopped_viewer_starts_again_and_plays(toy_scene, toy_model):
    v = Viewer(toy_scene, port=0)
    v.show_pair(toy_rollout(toy_model, 1, 0), toy_rollout(toy_model, -1, 1), title="Q1", weak=True)
    v.start()  # state set before start is applied
    assert v.node("/cand_a/trace0").visible
    v.stop()
    v.start()
    try:
        assert v.playback.alive
        t0 = v.playback.t
        assert wait_until(lambda: v.playback.t != t0)
        assert v.node("/cand_b/trace0").visible
    finally:
        v.stop()


def test_feature_panel_uses_the_scenes_unit_phrases_and_raw_values_when_it_has_them():
    """The panel says what each feature measures, in its unit, with A's and B's raw values."""
    from easyq_tui.viewer.panel import feature_panel

    class Plain:
        feature_names = ("off the target speed", "close to the other car")

    class WithUnits(Plain):
        feature_std = np.array([2.0, 0.5])

        def feature_phrase(self, k):
            return ("mean (v − 1)², v in m/s, (m/s)²", "mean exp(−7 Δx² − 3 Δy²)")[k]

        def raw_from_normalised(self, f):
            return np.asarray(f) * self.feature_std

    a, b = np.array([1.0, 4.0]), np.array([0.5, 2.0])
    plain = feature_panel(Plain(), (a, b), focus=1).splitlines()
    assert "- ▶ **close to the other car** · A 4 · B 2" in plain
    assert any("divided by each feature's spread" in line for line in plain)  # unitless: said so
    rich = feature_panel(WithUnits(), (a, b), focus=0).splitlines()
    assert "- ▶ **off the target speed**: mean (v − 1)², v in m/s, (m/s)² · A 2 · B 1" in rich
    assert "- **close to the other car**: mean exp(−7 Δx² − 3 Δy²) · A 2 · B 1" in rich
    assert not any("spread" in line for line in rich)
    assert rich[0] == "This question is mostly about **off the target speed** (▶)."
