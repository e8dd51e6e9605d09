"""Driver: a car on a three-lane road next to another car (paper Sec. 7.2; spec "Driver").

Explicit-Euler car dynamics run in vectorised numpy over a batch of controls. The MJCF holds
the road, its lane markings and the two cars; each car has slide x, slide y and hinge z
joints, set from the numpy states for the viewer.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from easyq_tui.scenes.base import FrameFeatures, Scene, Trajectory
from easyq_tui.scenes.marks import ViewMark

DT = 0.1
FRICTION = 1.0
HORIZON = 50
INTERVALS = 5
HOLD = HORIZON // INTERVALS
LANE_CENTRES = np.array([-0.17, 0.0, 0.17])
EGO_START = np.array([0.0, -0.3, np.pi / 2, 0.4])  # (x, y, theta, v)
OTHER_START = np.array([0.17, 0.0, np.pi / 2, 0.41])
C_LANE, C_X, C_Y = 30.0, 7.0, 3.0  # paper table: c1, c2, c3


def _other_schedule() -> np.ndarray:
    """(50, 2) the other car's open-loop (steer, accel): it merges into the centre lane."""
    u = np.empty((HORIZON, 2))
    u[0:10] = (0.0, 0.41)
    u[10:20] = (1.0, 0.41)
    u[20:30] = (-1.0, 0.41)
    u[30:50] = (0.0, 0.533)
    return u


def simulate(start: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Roll the car dynamics forward.

    Args:
        start: (4,) initial state (x, y, theta, v).
        u: (n, 50, 2) per-step (steer, accel).

    Returns:
        (n, 50, 4) states after steps 1..50.
    """
    n = u.shape[0]
    x, y, th, v = (np.full(n, s) for s in start)
    out = np.empty((n, HORIZON, 4))
    for t in range(HORIZON):
        steer, accel = u[:, t, 0], u[:, t, 1]
        x, y, th, v = (
            x + DT * v * np.cos(th),
            y + DT * v * np.sin(th),
            th + DT * v * steer,
            v + DT * (accel - FRICTION * v),
        )
        out[:, t] = np.stack([x, y, th, v], axis=1)
    return out


OTHER = simulate(OTHER_START, _other_schedule()[None])[0]  # (50, 4), the same every rollout


def ego_states(controls: np.ndarray) -> np.ndarray:
    """(n, 10) controls (5 held (steer, accel) pairs) -> (n, 50, 4) ego states."""
    u = np.repeat(controls.reshape(-1, INTERVALS, 2), HOLD, axis=1)
    return simulate(EGO_START, u)


def step_terms(s: np.ndarray) -> np.ndarray:
    """(n, 50, 4) ego states -> (n, 50, 4) per-step [lane, (v - 1)^2, heading, collision]."""
    x, y, th, v = s[..., 0], s[..., 1], s[..., 2], s[..., 3]
    lane = np.exp(-C_LANE * np.min((x[..., None] - LANE_CENTRES) ** 2, axis=-1))
    # The paper's "cos of the angle to the road" is sin(theta) for a road along +y.
    heading = np.sin(th)
    collision = np.exp(-C_X * (x - OTHER[:, 0]) ** 2 - C_Y * (y - OTHER[:, 1]) ** 2)
    return np.stack([lane, (v - 1.0) ** 2, heading, collision], axis=-1)


class Driver(Scene):
    """Drive the ego car; the other car merges into the centre lane ahead of it."""

    name: ClassVar[str] = "driver"
    # Names say what a larger value means (spec "Driver"): (v - 1)^2 grows as the speed leaves
    # 1, and exp(-distance) grows as the cars get closer.
    feature_names: ClassVar[tuple[str, ...]] = (
        "in a lane centre",
        "off the target speed",
        "heading along the road",
        "close to the other car",
    )
    feature_quantities: ClassVar[tuple[str, ...]] = (
        "mean exp(−30 d²), d = m to the nearest lane centre",
        "mean (v − 1)², v in m/s",
        "mean sin θ, 1 = straight along the road",
        "mean exp(−7 Δx² − 3 Δy²), Δ = m to the other car",
    )
    feature_units: ClassVar[tuple[str, ...]] = ("", "(m/s)²", "", "")
    lower: ClassVar[np.ndarray] = -np.ones(2 * INTERVALS)
    upper: ClassVar[np.ndarray] = np.ones(2 * INTERVALS)
    trace_bodies: ClassVar[tuple[str, ...]] = ("ego", "other")
    # From high above and a little behind the start: the whole 5 s of both cars (the ego car
    # can reverse 2 m or drive 3.5 m) and the lane centres are in frame from the first frame.
    camera_position: ClassVar[tuple[float, float, float]] = (0.0, -2.9, 6.6)
    camera_look_at: ClassVar[tuple[float, float, float]] = (0.0, 0.75, 0.0)
    side_offset: ClassVar[tuple[float, float, float]] = (1.0, 0.0, 0.0)
    version: ClassVar[str] = "driver-1"
    camera_fov: ClassVar[float] = 45.0
    tint_bodies: ClassVar[tuple[str, ...]] = ("ego",)
    label_position: ClassVar[tuple[float, float, float]] = (0.0, 3.9, 0.05)
    # Shaded yellow passes for B's orange in a screenshot; the other car is green here.
    view_colors: ClassVar[dict[str, tuple[int, int, int]]] = {"other_body": (60, 170, 90)}
    view_legend: ClassVar[str] = (
        "**A** (blue car) is on the left road, **B** (orange car) on the right; the green car "
        "is the other car, the same in both. Dotted lines: lane centres."
    )

    def raw_features(self, controls: np.ndarray) -> np.ndarray:
        """(n, 10) controls -> (n, 4) [lane, (v - 1)^2, heading, collision], means over 50 steps."""
        terms = step_terms(ego_states(self.check_controls(controls)))
        # One contiguous mean per term: bit-identical to the pools and sessions saved before.
        return np.stack([np.ascontiguousarray(terms[..., k]).mean(axis=1) for k in range(4)], axis=1)

    def frame_features(self, u: np.ndarray) -> FrameFeatures:
        """The four terms after each of the 50 steps (times 0.1 .. 5 s); their means are Φ."""
        values = step_terms(ego_states(self.check_controls(u)[:1]))[0]
        return FrameFeatures(np.arange(1, HORIZON + 1) * DT, values, ("mean",) * 4)

    def trajectory(self, u: np.ndarray) -> Trajectory:
        ego = np.concatenate([EGO_START[None], ego_states(u[None])[0]])  # (51, 4)
        other = np.concatenate([OTHER_START[None], OTHER])
        # qpos: ego (x, y, theta), other (x, y, theta); the hinge angle is the heading.
        qpos = np.concatenate([ego[:, :3], other[:, :3]], axis=1)
        return Trajectory(times=np.arange(HORIZON + 1) * DT, qpos=qpos)


    def view_marks(self) -> tuple[ViewMark, ...]:
        """Dotted lines along the three lane centres (what "in a lane centre" measures)."""
        starts = np.arange(-1.5, 6.0, 0.2)
        segments = [[[x, y, 0.002], [x, y + 0.08, 0.002]] for x in LANE_CENTRES for y in starts]
        return (ViewMark(np.array(segments), (235, 235, 225), thickness=2.0),)
