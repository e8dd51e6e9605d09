"""Questions of K = 2..4 options in the viewer (issue 17, items 1 and 6), on the real LDS scene:
K copies in order with their colours and labels, a camera that frames them in every scene,
the panel's K columns and chances, answers 1..K from the keyed page only, and key moments."""

from __future__ import annotations

import time

import numpy as np
import pytest
from websockets.sync.client import connect

from easyq_tui.viewer.tracks import KEYS, LABELS, TINTS, _clashes

from .conftest import Answers
from .fake_client import CAMERA, PROTOCOL, FakeClient, encode

CANVAS = (1140, 900)
"""The 3D canvas of a 1400 x 900 window (the docked panel takes 260 px)."""


@pytest.fixture(scope="module")
def lds():
    from easyq_tui import scenes

    scene = scenes.load("lds")
    controls = scene.sample_controls(4, np.random.default_rng(11))
    return scene, controls, [scene.rollout(u) for u in controls], scene.features(controls)


@pytest.fixture
def lds_viewer(lds):
    from easyq_tui.viewer import Viewer

    viewer = Viewer(lds[0], port=0)
    viewer.start()
    yield viewer
    viewer.stop()


def test_k_options_are_drawn_in_order_in_their_colours_with_k_columns(lds, lds_viewer):
    scene, controls, rollouts, feats = lds
    viewer = lds_viewer
    viewer.set_answer_handler(lambda _word: None)
    assert viewer.node("/cand_c") is None  # a pairwise page loads two copies only
    probs = np.array([0.5, 0.3, 0.2])
    viewer.show_options(rollouts[:3], title="Question 1", features=feats[:3], probs=probs)
    stage = viewer._stage
    for i, key in enumerate(KEYS[:3]):
        np.testing.assert_allclose(viewer.node(f"/cand_{key}").position, stage.positions(3)[i])
        label = viewer.node(f"/cand_{key}_label")
        assert label.visible and label.text == LABELS[i]
        bead = viewer.node(f"/cand_{key}/bead1/bead1")
        assert tuple(int(c) for c in bead.color) == TINTS[LABELS[i]]
    # One colour each, none passing for another; A and B keep their colours.
    assert TINTS["A"] == (31, 119, 180) and TINTS["B"] == (255, 127, 14)
    assert all(not _clashes(TINTS[x], TINTS[y]) for x in LABELS for y in LABELS if x != y)
    assert viewer.node("/cand_d") is None and viewer._copies["c"].root.visible
    assert np.ptp(stage.positions(3)[:, 0]) == pytest.approx(2 * scene.side_offset[0])
    rows = [r for r in viewer.gui["features"].content.splitlines() if r.startswith("- ")]
    assert len(rows) == scene.d and all(" · A " in r and " · C " in r for r in rows)
    assert "guess of the best: A 50 % · B 30 % · C 20 %" in viewer.gui["chance"].content
    assert "**C** (pink)" in viewer.gui["legend"].content
    shown = {k for k in ("A", "B", "C", "D", "equal") if viewer.gui[k].visible}
    assert shown == {"A", "B", "C"}
    # Back to a pair: C is hidden, the camera is the scene's own again, the legend its own.
    viewer.show_pair(rollouts[0], rollouts[1], title="Question 2", weak=True)
    assert not viewer._copies["c"].root.visible and not viewer.node("/cand_c_label").visible
    assert viewer._camera == stage.camera_position
    assert viewer.gui["legend"].content == scene.view_legend
    assert {k for k in ("A", "B", "C", "equal") if viewer.gui[k].visible} == {"A", "B", "equal"}
    viewer.show_options(rollouts, title="Question 3", labels="WXYZ")
    assert [viewer.node(f"/cand_{k}_label").text for k in KEYS] == list("WXYZ")
    for bad, match in (
        (dict(trajectories=rollouts[:1]), "2 to 4"),
        (dict(trajectories=rollouts * 2), "2 to 4"),
        (dict(trajectories=rollouts[:3], weak=True), "About Equal"),
        (dict(trajectories=rollouts[:3], labels="AAB"), "distinct"),
        (dict(trajectories=rollouts[:3], probs=[0.5, 0.5]), "3 chances"),
        (dict(trajectories=rollouts[:3], probs={"D": 1.0}), "not shown"),
        (dict(trajectories=rollouts[:3], features=feats[:2]), "features"),
        (dict(trajectories=rollouts[:3], focus=0, controls=controls[:2]), "controls"),
    ):
        with pytest.raises(ValueError, match=match):
            viewer.show_options(title="bad", **bad)


def _copy_points(scene, rollouts, stage) -> np.ndarray:
    """(N, 3) what one copy shows, in its frame: traced bodies over time and the labels."""
    ids = list(stage.trace_ids)
    paths = np.concatenate([r.xpos[:, ids].reshape(-1, 3) for r in rollouts])
    return np.concatenate([paths, stage.label_position[None]])


@pytest.mark.parametrize(
    "name", ["lds", "driver", "tosser", pytest.param("fetch", marks=pytest.mark.slow)]
)
def test_every_scenes_camera_frames_all_k_copies(name):
    """Every copy's traced paths and label land inside the 3D canvas, for K = 2, 3 and 4."""
    from easyq_tui import scenes
    from easyq_tui.viewer.tracks import Stage

    from .cdp import project

    scene = scenes.load(name)
    stage = Stage(scene)
    n = 2 if name == "fetch" else 6
    rollouts = [scene.rollout(u) for u in scene.sample_controls(n, np.random.default_rng(2))]
    points = _copy_points(scene, rollouts, stage)
    for k in (2, 3, 4):
        camera = stage.camera_for(k)
        for i, at in enumerate(stage.positions(k)):
            px = project(points + at, camera, scene.camera_look_at,
                         np.rad2deg(stage.camera_fov), CANVAS)
            inside = (px > 2).all(axis=1) & (px[:, 0] < CANVAS[0] - 2) & (px[:, 1] < CANVAS[1] - 2)
            assert inside.mean() > 0.99, (name, k, LABELS[i], float(inside.mean()))
    assert stage.camera_for(2) == tuple(scene.camera_position)


def test_only_the_keyed_page_answers_and_only_with_a_shown_option(lds, lds_viewer):
    """Answers 1..K: C answers "C"; a hidden D, a second click, an unkeyed socket do not."""
    _, _, rollouts, _ = lds
    viewer = lds_viewer
    answers = Answers()
    viewer.set_answer_handler(answers)
    viewer.show_options(rollouts[:3], title="Question 1")
    press_c = encode(dict(type="GuiUpdateMessage", uuid=viewer.gui["C"]._impl.uuid,
                          updates={"value": True}))
    # No key: refused at the handshake, before any message.
    with pytest.raises(Exception, match="403"):
        with connect(f"ws://127.0.0.1:{viewer.port}/", subprotocols=[PROTOCOL], open_timeout=10) as ws:
            ws.send(encode(CAMERA))
            ws.send(press_c)
    assert not answers.event.wait(0.3)
    client = FakeClient(viewer.url)
    try:
        client.click(viewer.gui["D"]._impl.uuid)  # hidden with three options
        client.click(viewer.gui["C"]._impl.uuid)
        assert answers.wait() == ["C"]
        client.click(viewer.gui["A"]._impl.uuid)  # answered: the buttons are closed
        client.wait_for(lambda m: viewer.gui["A"].disabled)
        time.sleep(0.3)
        assert answers.got == ["C"] and viewer._policy.dropped >= 1
        # Four options, labels of the caller's: the handler gets the label of the option.
        viewer.show_options(rollouts, title="Question 2", labels=("P", "Q", "R", "S"))
        client.click(viewer.gui["D"]._impl.uuid)
        assert answers.wait(2) == ["C", "S"]
    finally:
        client.close()


def test_key_moments_are_marked_on_the_slider_and_the_button_jumps_there(lds, lds_viewer):
    from easyq_tui.viewer.moments import key_moments

    scene, controls, rollouts, feats = lds
    viewer = lds_viewer
    weights = np.zeros(scene.d)
    weights[1] = 1.0  # the robot cares about bead 1's distance from its marker
    viewer.show_pair(rollouts[0], rollouts[1], title="Q1", weak=False, features=feats[:2],
                     weights=weights, controls=controls[:2])
    assert viewer._question.focus == 1
    frames = [scene.frame_features(u) for u in controls[:2]]
    expected = key_moments(frames[0].times, np.stack([f.values[:, 1] for f in frames]))
    assert expected and viewer.moments == pytest.approx(expected)
    marks = viewer.gui["time"]._marks
    assert [m.value for m in marks] == pytest.approx([round(t, 2) for t in expected])
    assert marks[0].label == f"{expected[0]:.1f}"  # the most important one is always written
    assert viewer.gui["moment"].visible and "bead 1 off its marker" in viewer.gui["moments"].content
    viewer.set_playing(True)
    client = FakeClient(viewer.url)
    try:
        client.click(viewer.gui["moment"]._impl.uuid)
        deadline = time.monotonic() + 5
        while viewer.playback.t != pytest.approx(expected[0]) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert viewer.playback.t == pytest.approx(expected[0])
        assert not viewer.playback.playing and viewer.gui["play"].value is False
    finally:
        client.close()
    if len(expected) > 1:
        assert viewer.jump_to_moment() == pytest.approx(expected[1])  # then the next one
    # No controls (or a single trajectory): no marks, no button.
    viewer.show_pair(rollouts[0], rollouts[1], title="Q2", weak=False, features=feats[:2])
    assert viewer.moments == () and viewer.gui["time"]._marks is None
    assert not viewer.gui["moment"].visible and viewer.jump_to_moment() is None


def test_the_apps_link_shows_k_options_on_its_thread_and_reports_a_failure(lds, lds_viewer):
    """tui/viewer_link.py: the app's way in; rollouts made on the link's thread, in order."""
    import threading

    from easyq_tui.tui.viewer_link import ViewerLink

    _, controls, rollouts, feats = lds

    class Owner:
        def __init__(self) -> None:
            self.failed: list[str] = []
            self.event = threading.Event()

        def post_message(self, message) -> None:
            self.failed.append(message.error)
            self.event.set()

    owner = Owner()
    link = ViewerLink(owner)  # type: ignore[arg-type]
    made_on: list[str] = []

    def make():
        made_on.append(threading.current_thread().name)
        return rollouts[:3]

    link.show_options(lds_viewer, make, title="Question 5", features=feats[:3], controls=controls[:3])
    link.show_options(lds_viewer, rollouts * 2, title="eight options")  # refused: one line
    assert owner.event.wait(10)
    link.close()
    assert made_on == ["easyq-viewer"] and len(lds_viewer._tracks) == 3
    assert "Question 5" in lds_viewer.gui["title"].content and lds_viewer.moments
    assert len(owner.failed) == 1 and "2 to 4 options" in owner.failed[0]


def test_slider_labels_do_not_overlap() -> None:
    # Fetch's key moments 1.4, 0.7 and 1.2 s on a 1.49 s slider were drawn "0.7 1.21.4".
    from easyq_tui.viewer.panel import LABEL_GAP, _marks

    marks = _marks((1.4, 0.7, 1.2), 1.49)
    assert [m.value for m in marks] == [1.4, 0.7, 1.2]
    assert [m.label for m in marks] == ["1.4", "0.7", None]
    labelled = [m.value for m in marks if m.label]
    gaps = [abs(a - b) for i, a in enumerate(labelled) for b in labelled[i + 1:]]
    assert min(gaps) >= LABEL_GAP * 1.49
    assert [m.label for m in _marks((0.5, 4.0, 9.0), 10.0)] == ["0.5", "4.0", "9.0"]
    assert _marks((), 3.0) is None
