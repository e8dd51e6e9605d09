"""Pusher: gymnasium's MuJoCo Pusher arm pushes a cylinder toward a goal (an easyq plug-in scene).

Run it with `easyq run --scene examples/pusher/pusher.py` (after `pip install -e '.[examples]'`,
which brings gymnasium, whose package ships the arm's `pusher_v5.xml`). It is written only
against easyq's public scene API (`easyq_tui.scenes.Scene`, `Trajectory`, `ViewMark`), as a
scene of your own would be; docs/scenes.md explains each part.

The task: the object starts on the table 0.29 m from the red goal disc. A control vector is
two joint-space waypoints of the arm's shoulder pan, shoulder lift and elbow flex (z = 6): the
arm moves from its rest pose to waypoint 1 by t = 1 s, to waypoint 2 by t = 2 s, and holds
it until t = 3 s. Position servos on gymnasium's seven motors track the waypoints (torques
limited to the motors' ±2 N·m), so a waypoint is a pose, not a torque; MuJoCo integrates the
whole batch in one `mujoco.rollout` call, without the GIL.

Two changes to gymnasium's physics, made on a private copy of the model (the drawn one is
gymnasium's file as it is): the motors become those servos, and the object weighs 0.8 kg
instead of gymnasium's 8 mg, which its contacts could hardly push.

Features (what a larger value means, and the raw quantity):
    object far from the goal: its final distance to the goal, m
    fingertips far from the object: their closest approach to the object's centre, m
    much control effort: mean over time of the sum of squared joint torques, (N·m)²
    long fingertip path: the distance the fingertips travel, m
    jerky motion: the fingertips' mean acceleration, m/s²
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import ClassVar

import numpy as np

from easyq_tui.scenes import Scene, Trajectory
from easyq_tui.scenes.marks import ViewMark

DT = 0.01  # pusher_v5.xml's timestep, s
STEPS = 300  # 3 s
KNOTS = np.array([0.0, 1.0, 2.0, 3.0])  # rest pose, waypoint 1, waypoint 2, hold; seconds
JOINTS = (0, 1, 3)  # shoulder pan, shoulder lift, elbow flex (actuator = joint index)
OBJECT_START = np.array([-0.186, 0.217])  # qpos of obj_slidey, obj_slidex: 0.29 m from the goal
OBJECT_QPOS = slice(7, 9)  # obj_slidey, obj_slidex
OBJECT_DENSITY = 1000.0  # kg/m³: 0.8 kg for the 0.1 m x 0.05 m-radius cylinder
SERVO_KP = 10.0  # N·m/rad
TORQUE_MAX = 2.0  # N·m, gymnasium's ctrlrange of each motor
TABLE_Z = -0.325


def gymnasium_mjcf() -> Path:
    """gymnasium's pusher_v5.xml (in its package; `pip install gymnasium`)."""
    try:
        import gymnasium
    except ImportError as exc:  # one line from easyq: the file cannot be imported
        raise ImportError("the pusher example needs gymnasium: pip install -e '.[examples]'") from exc
    return Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "pusher_v5.xml"


class Pusher(Scene):
    """Push the white cylinder onto the red goal with a 7-joint arm."""

    name: ClassVar[str] = "pusher"
    feature_names: ClassVar[tuple[str, ...]] = (
        "object far from the goal",
        "fingertips far from the object",
        "much control effort",
        "long fingertip path",
        "jerky motion",
    )
    feature_quantities: ClassVar[tuple[str, ...]] = (
        "distance from the object to the goal at the end",
        "closest approach of the fingertips to the object's centre",
        "mean sum of squared joint torques",
        "distance the fingertips travel",
        "mean acceleration of the fingertips",
    )
    feature_units: ClassVar[tuple[str, ...]] = ("m", "m", "(N·m)²", "m", "m/s²")
    # (pan, lift, elbow) of waypoint 1, then of waypoint 2, radians; lift > 0 lowers the arm
    # toward the table, elbow < 0 bends it up.
    lower: ClassVar[np.ndarray] = np.array([0.0, 0.0, -1.2, 0.0, 0.0, -1.2])
    upper: ClassVar[np.ndarray] = np.array([1.5, 0.9, 0.0, 1.5, 0.9, 0.0])
    cheap: ClassVar[bool] = False
    version: ClassVar[str] = "pusher-1"

    # The viewer: A and B side by side along y, seen from in front of the arms (+x), above.
    side_offset: ClassVar[tuple[float, float, float]] = (0.0, 1.6, 0.0)
    camera_position: ClassVar[tuple[float, float, float]] = (3.0, -0.2, 1.9)
    camera_look_at: ClassVar[tuple[float, float, float]] = (0.35, -0.2, -0.3)
    camera_fov: ClassVar[float] = 50.0
    trace_bodies: ClassVar[tuple[str, ...]] = ("tips_arm", "object")
    tint_bodies: ClassVar[tuple[str, ...]] = ("r_upper_arm_link", "r_forearm_link")
    view_hidden_geoms: ClassVar[tuple[str, ...]] = ("table",)  # 2 m wide: it would cover B
    label_position: ClassVar[tuple[float, float, float]] = (0.2, -0.6, 0.55)
    view_legend: ClassVar[str] = (
        "**A** (blue arm) is on the left, **B** (orange arm) on the right. Each arm tries to "
        "push the white cylinder onto the red disc; the grey outline is its table."
    )

    def __init__(self) -> None:
        self._local = threading.local()
        self._lock = threading.Lock()
        self._physics_model = None

    def mjcf_path(self) -> Path:
        return gymnasium_mjcf()

    # -- physics -------------------------------------------------------------------------------

    def physics(self):  # noqa: ANN201 - mujoco.MjModel
        """The simulated copy of the model: servos, a real object mass, fingertip sensors."""
        import mujoco

        with self._lock:
            if self._physics_model is None:
                xml, assets = self.mjcf()
                spec = mujoco.MjSpec.from_string(xml, assets=assets)
                for k, act in enumerate(spec.actuators):
                    act.name = f"motor{k}"
                    act.set_to_position(kp=SERVO_KP, dampratio=1.0)
                    act.ctrlrange = [-2.5, 2.5]  # joint angles now, radians
                    act.forcelimited = 1
                    act.forcerange = [-TORQUE_MAX, TORQUE_MAX]
                spec.body("object").first_geom().density = OBJECT_DENSITY
                for geom in ("tip_arml", "tip_armr"):
                    _sensor(spec, mujoco.mjtSensor.mjSENS_FRAMEPOS, mujoco.mjtObj.mjOBJ_GEOM, geom)
                for k in range(len(spec.actuators)):
                    _sensor(spec, mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                            mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor{k}")
                self._physics_model = spec.compile()
            return self._physics_model

    def _data(self):  # noqa: ANN202 - one MjData per worker thread
        import mujoco

        if not hasattr(self._local, "data"):
            self._local.data = mujoco.MjData(self.physics())
        return self._local.data

    def targets(self, controls: np.ndarray) -> np.ndarray:
        """(n, 6) waypoints -> (n, STEPS, 7) servo targets, linear between the knots."""
        n = controls.shape[0]
        t = np.arange(STEPS) * DT
        out = np.zeros((n, STEPS, 7))
        for k, joint in enumerate(JOINTS):
            values = np.stack([np.zeros(n), controls[:, k], controls[:, 3 + k],
                               controls[:, 3 + k]], axis=1)
            # np.interp is per row; 6 rows of 300 samples each is cheap next to the physics
            out[:, :, joint] = np.stack([np.interp(t, KNOTS, v) for v in values])
        return out

    def simulate(self, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roll out a batch.

        Args:
            controls: (n, 6) waypoints.

        Returns:
            qpos (n, STEPS + 1, 11) (row 0 is the start) and sensors (n, STEPS, 13): the two
            fingertips' positions, then the seven joint torques.
        """
        import mujoco
        from mujoco import rollout

        controls = self.check_controls(controls)
        model, data = self.physics(), self._data()
        kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
        start = np.empty((controls.shape[0], mujoco.mj_stateSize(model, kind)))
        mujoco.mj_resetData(model, data)
        data.qpos[OBJECT_QPOS] = OBJECT_START
        mujoco.mj_getState(model, data, start[0], kind)
        start[:] = start[0]
        state, sensors = rollout.rollout(model, data, start, self.targets(controls))
        qpos = np.empty((controls.shape[0], STEPS + 1, model.nq))
        qpos[:, 0] = start[:, 1 : 1 + model.nq]
        qpos[:, 1:] = state[:, :, 1 : 1 + model.nq]  # state = [time, qpos, qvel, ...]
        return qpos, sensors

    # -- the scene API -------------------------------------------------------------------------

    def raw_features(self, controls: np.ndarray) -> np.ndarray:
        """(n, 6) waypoints -> (n, 5) raw features (the module docstring lists them)."""
        qpos, sensors = self.simulate(controls)
        model = self.model
        goal = np.asarray(model.body("goal").pos[:2])
        # the object's slides add (y, x) offsets to its body position
        obj = np.asarray(model.body("object").pos)[None, None, :] + np.zeros_like(qpos[:, :, :3])
        obj[:, :, 0] += qpos[:, :, OBJECT_QPOS.start + 1]
        obj[:, :, 1] += qpos[:, :, OBJECT_QPOS.start]
        tips = 0.5 * (sensors[:, :, 0:3] + sensors[:, :, 3:6])  # (n, STEPS, 3)
        torque = sensors[:, :, 6:13]
        to_goal = np.linalg.norm(obj[:, -1, :2] - goal, axis=1)
        closest = np.min(np.linalg.norm(tips - obj[:, 1:], axis=2), axis=1)
        effort = np.mean(np.sum(torque**2, axis=2), axis=1)
        steps = np.diff(tips, axis=1)
        path = np.sum(np.linalg.norm(steps, axis=2), axis=1)
        accel = np.linalg.norm(np.diff(steps, axis=1), axis=2) / DT**2
        return np.stack([to_goal, closest, effort, path, accel.mean(axis=1)], axis=1)

    def trajectory(self, u: np.ndarray) -> Trajectory:
        qpos, _ = self.simulate(u[None])
        return Trajectory(times=np.arange(STEPS + 1) * DT, qpos=qpos[0])

    def view_marks(self) -> tuple[ViewMark, ...]:
        """The table's edge (the table itself is hidden so that it does not cover B)."""
        x0, x1, y0, y1, z = -0.15, 1.0, -0.85, 0.45, TABLE_Z
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        segments = [[[*corners[k], z], [*corners[(k + 1) % 4], z]] for k in range(4)]
        return (ViewMark(np.array(segments), (150, 150, 150), thickness=2.0),)


def _sensor(spec, kind, objtype, objname: str) -> None:  # noqa: ANN001 - mujoco spec types
    sensor = spec.add_sensor()
    sensor.type, sensor.objtype, sensor.objname = kind, objtype, objname
