"""A pure-Python browser (viser's msgpack websocket protocol) clicks the answer buttons."""

from __future__ import annotations

import threading

import pytest

from .conftest import toy_rollout
from .fake_client import FakeClient


def uuid(viewer, key):
    return viewer.gui[key]._impl.uuid


def test_clicking_prefer_a_calls_the_handler_with_a_on_viser_thread(viewer, question):
    client = FakeClient(viewer.url)
    try:
        client.wait_for(lambda m: any(x["type"] == "GuiButtonMessage" for x in m))
        client.click(uuid(viewer, "A"))
        assert question.wait() == ["A"]
        assert question.threads[0] != threading.main_thread().name
        # The buttons are disabled for this question: a double click answers once.
        client.click(uuid(viewer, "B"))
        client.wait_for(
            lambda m: any(
                x["type"] == "GuiUpdateMessage"
                and x["uuid"] == uuid(viewer, "B")
                and x["updates"].get("disabled") is True
                for x in m
            )
        )
        assert question.got == ["A"]
    finally:
        client.close()


def test_about_equal_only_on_weak_questions(viewer, toy_model, question):
    client = FakeClient(viewer.url)
    try:
        a, b = toy_rollout(toy_model, 0.2, 0.0), toy_rollout(toy_model, 0.9, 1.0)
        viewer.show_pair(a, b, title="Q2 (strict)", weak=False)
        client.click(uuid(viewer, "equal"))  # hidden: a stale tab's click is ignored
        client.click(uuid(viewer, "B"))
        assert question.wait() == ["B"]
        viewer.show_pair(a, b, title="Q3 (weak)", weak=True)
        client.click(uuid(viewer, "equal"))
        assert question.wait(2) == ["B", "equal"]
    finally:
        client.close()


def test_no_handler_means_clicks_do_nothing(viewer, question):
    viewer.set_answer_handler(None)
    client = FakeClient(viewer.url)
    try:
        client.click(uuid(viewer, "A"))
        client.wait_for(lambda m: len(m) > 0)
        assert not question.event.wait(0.5)
    finally:
        client.close()


def test_two_tabs_stay_in_sync_and_a_closed_tab_breaks_nothing(viewer, toy_model, question):
    tab1, tab2 = FakeClient(viewer.url), FakeClient(viewer.url)
    try:
        # Both tabs receive the poses of the animation.
        for tab in (tab1, tab2):
            tab.wait_for(
                lambda m: (
                    sum(
                        x["type"] == "SetOrientationMessage" and x["name"] == "/cand_b/link1"
                        for x in m
                    )
                    > 3
                )
            )
        tab1.drop()  # a tab killed without a close handshake
        tab2.click(uuid(viewer, "B"))
        assert question.wait() == ["B"]
        # The next question reaches the remaining tab: new traces arrive.
        n_before = len(tab2.of_type("SceneNodeUpdateMessage"))
        viewer.show_pair(
            toy_rollout(toy_model, 0.3, 2.0),
            toy_rollout(toy_model, 1.2, 0.5),
            title="Q2",
            weak=True,
        )
        tab2.wait_for(
            lambda m: (
                sum(
                    x["type"] == "SceneNodeUpdateMessage"
                    and "points" in x.get("update", x.get("updates", {}))
                    for x in m
                )
                > n_before
            )
        )
        # A reconnecting tab gets the current state and can answer the new question.
        tab3 = FakeClient(viewer.url)
        try:
            tab3.wait_for(lambda m: any(x["type"] == "GuiButtonMessage" for x in m))
            tab3.click(uuid(viewer, "A"))
            assert question.wait(2) == ["B", "A"]
        finally:
            tab3.close()
    finally:
        tab2.close()


def test_a_new_tab_gets_the_scene_camera(viewer, toy_scene):
    want_pos, want_look = list(toy_scene.camera_position), list(toy_scene.camera_look_at)

    def camera(initial):
        return lambda m: (
            any(
                x["type"] == "SetCameraPositionMessage"
                and x["initial"] is initial
                and x["position"] == pytest.approx(want_pos)
                for x in m
            )
            and any(
                x["type"] == "SetCameraLookAtMessage"
                and x["initial"] is initial
                and x["look_at"] == pytest.approx(want_look)
                for x in m
            )
        )

    tab = FakeClient(viewer.url)
    try:
        tab.wait_for(camera(True))  # server.initial_camera
        tab.wait_for(camera(False))  # set for this client on connect
    finally:
        tab.close()
