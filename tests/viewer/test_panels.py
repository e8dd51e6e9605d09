"""`Viewer.add_panel`, the extension point for a command's own controls, and the lifecycle."""

from __future__ import annotations

import threading

from .conftest import toy_rollout
from .fake_client import FakeClient


def folder_titles(messages) -> list[str]:
    return [m["props"]["label"] for m in messages if m["type"] == "GuiFolderMessage"]


def test_a_panel_added_before_start_is_built_at_start_below_the_viewers_own(toy_scene, toy_model):
    from easyq_tui.viewer import Viewer

    made: dict = {}
    pressed = threading.Event()

    def build(gui) -> None:
        made["note"] = gui.add_markdown("pool of 7")
        made["next"] = gui.add_button("Next pair")
        made["next"].on_click(lambda _e: pressed.set())

    viewer = Viewer(toy_scene, port=0)
    viewer.add_panel("Pool", build)
    assert made == {}  # nothing to build on before the server runs
    with viewer:
        assert set(made) == {"note", "next"}
        client = FakeClient(viewer.url)
        try:
            msgs = client.wait_for(lambda m: "Pool" in folder_titles(m))
            titles = folder_titles(msgs)
            assert titles[-1] == "Pool" and titles.index("Question") < titles.index("Pool")
            folder = next(m for m in msgs if m["type"] == "GuiFolderMessage"
                          and m["props"]["label"] == "Pool")
            button = next(m for m in msgs if m.get("uuid") == made["next"]._impl.uuid)
            assert button["container_uuid"] == folder["uuid"]  # inside the folder
            client.click(made["next"]._impl.uuid)
            assert pressed.wait(5)
        finally:
            client.close()
    assert not viewer.playback.alive  # the with block stopped it


def test_a_panel_added_to_a_running_viewer_is_built_at_once_and_guarded(viewer, toy_model):
    made: dict = {}
    viewer.add_panel("Extra", lambda gui: made.setdefault("n", gui.add_number("N", 3, min=0,
                                                                               max=5, step=1)))
    assert made["n"].value == 3
    client = FakeClient(viewer.url)
    try:
        client.wait_for(lambda m: "Extra" in folder_titles(m))
        # A browser may set only a value the input can hold (inbound.py), as for the viewer's own.
        client.send(dict(type="GuiUpdateMessage", uuid=made["n"]._impl.uuid, updates={"value": 99}))
        client.send(dict(type="GuiUpdateMessage", uuid=made["n"]._impl.uuid, updates={"value": 4}))
        client.wait_for(lambda m: made["n"].value == 4)
        assert viewer._policy.dropped == 1
    finally:
        client.close()
    # The viewer's own panel still works next to it.
    viewer.show_pair(toy_rollout(toy_model, 1.0, 0.0), toy_rollout(toy_model, -0.5, 1.0),
                     title="Q1", weak=False)
    assert "Q1" in viewer.gui["title"].content
