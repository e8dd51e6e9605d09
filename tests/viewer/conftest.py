"""A small scene with every geom type, and rollouts from mj_kinematics (no scene module needed)."""

from __future__ import annotations

import shutil
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pytest

TOY_XML = Path(__file__).with_name("toy.xml")


@dataclass(frozen=True)
class ToyRollout:
    """The contract's Rollout fields (easyq_tui.rollout.Rollout has the same)."""

    fps: float
    xpos: np.ndarray
    xquat: np.ndarray

    @property
    def T(self) -> int:  # noqa: N802 - the contract's name
        return self.xpos.shape[0]

    @property
    def duration(self) -> float:
        return (self.T - 1) / self.fps


@dataclass
class ToyScene:
    """The Scene attributes the viewer reads."""

    model: mujoco.MjModel
    name: str = "toy"
    trace_bodies: tuple[str, ...] = ("hand", "ball")
    camera_position: tuple[float, float, float] = (0.0, -3.2, 1.6)
    camera_look_at: tuple[float, float, float] = (0.0, 0.0, 0.3)
    side_offset: tuple[float, float, float] = (1.4, 0.0, 0.0)


def toy_rollout(
    model: mujoco.MjModel, amplitude: float, phase: float, T: int = 60, fps: float = 30.0
) -> ToyRollout:
    """Swing the arm and move the free ball; poses from mj_kinematics.

    Returns:
        xpos (T, nbody, 3) and xquat (T, nbody, 4).
    """
    data = mujoco.MjData(model)
    xpos = np.zeros((T, model.nbody, 3))
    xquat = np.zeros((T, model.nbody, 4))
    for t in range(T):
        s = t / fps
        data.qpos[0] = amplitude * np.sin(2.0 * s + phase)
        data.qpos[1] = 0.5 * amplitude * np.sin(3.0 * s)
        data.qpos[2:5] = (0.4, 0.1 * np.sin(s + phase), 0.3 + 0.2 * s)
        data.qpos[5:9] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(model, data)
        xpos[t] = data.xpos
        xquat[t] = data.xquat
    return ToyRollout(fps, xpos, xquat)


@pytest.fixture(scope="session")
def toy_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(TOY_XML))


@pytest.fixture
def toy_scene(toy_model) -> ToyScene:
    return ToyScene(toy_model)


@pytest.fixture
def viewer(toy_scene):
    from easyq_tui.viewer import Viewer

    v = Viewer(toy_scene, port=0)
    v.start()
    yield v
    v.stop()


CHROMIUM = shutil.which("chromium") or (
    "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None
)


class Answers:
    """An answer handler that records what arrives (the TUI would save it) and on which thread."""

    def __init__(self) -> None:
        self.got: list[str] = []
        self.threads: list[str] = []
        self.event = threading.Event()

    def __call__(self, answer: str) -> None:
        self.got.append(answer)
        self.threads.append(threading.current_thread().name)
        self.event.set()

    def wait(self, n: int = 1, timeout: float = 5.0) -> list[str]:
        deadline = time.monotonic() + timeout
        while len(self.got) < n and time.monotonic() < deadline:
            self.event.wait(0.05)
        return self.got


@pytest.fixture
def question(viewer, toy_model) -> Answers:
    """The viewer showing a weak question; its answers are recorded."""
    answers = Answers()
    viewer.set_answer_handler(answers)
    viewer.show_pair(
        toy_rollout(toy_model, 1.0, 0.0), toy_rollout(toy_model, -0.6, 1.0), title="Q1", weak=True
    )
    return answers
