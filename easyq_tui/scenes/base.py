"""The Scene base class: controls -> trajectory -> features, and trajectory -> viewer poses.

A scene module subclasses `Scene`, sets its class attributes (name, feature names, control
bounds, viewer framing) and implements two things: `raw_features(controls)` for a batch of
control vectors, and `_trajectory(u)` for the joint positions of one trajectory over time. The
base class turns the latter into per-frame body poses with `mj_kinematics`, so every scene is
drawn the same way from `scene.model` (paper Sec. 7.2; shared/spec/scenes.md).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from easyq_tui.errors import SceneError
from easyq_tui.rollout import Rollout

if TYPE_CHECKING:
    import mujoco

NORM_MISSING = (
    "scene '{name}' has no normalisation divisors ({path}); run `easyq normalise --scene {name}`"
)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint positions of one trajectory, sampled at known times.

    Attributes:
        times: (K,) seconds (display seconds for LDS, which has no time unit).
        qpos: (K, nq) joint positions (slide and hinge joints only, so they interpolate linearly).
        mocap_pos: (K, nmocap, 3) mocap body positions, or None when the scene has none.
    """

    times: np.ndarray
    qpos: np.ndarray
    mocap_pos: np.ndarray | None = None


class Scene:
    """One task of the paper: bounded controls, features of the trajectory, a MuJoCo model.

    Attributes:
        name: Registry name ("lds", "driver", "tosser", "fetch").
        feature_names: Human readable names of the d features, in column order. Each says what
            a *larger* value means ("off the target speed", "close to the other car"); the
            learned weight's sign then says whether the person wants more or less of it.
        feature_quantities: (d,) what each raw feature computes, in a short phrase
            ("mean (v − 1)²", "number of flips").
        feature_units: (d,) the unit of each raw feature, "" when it has none (an exp(−·)
            closeness or a sine).
        lower: (z,) lower control bounds.
        upper: (z,) upper control bounds.
        trace_bodies: Bodies whose paths the viewer traces.
        camera_position: A viewer camera position that frames both copies.
        camera_look_at: Where that camera looks.
        side_offset: Displacement from copy A to copy B in the viewer (A at -offset/2).
        version: Bumped whenever the dynamics or feature code changes (enters the hash).
        cheap: True if a batch of 1000 takes milliseconds in-process (no worker threads).
    """

    name: ClassVar[str]
    feature_names: ClassVar[tuple[str, ...]]
    feature_quantities: ClassVar[tuple[str, ...]]
    feature_units: ClassVar[tuple[str, ...]]
    lower: ClassVar[np.ndarray]
    upper: ClassVar[np.ndarray]
    trace_bodies: ClassVar[tuple[str, ...]]
    camera_position: ClassVar[tuple[float, float, float]]
    camera_look_at: ClassVar[tuple[float, float, float]]
    side_offset: ClassVar[tuple[float, float, float]]
    version: ClassVar[str] = "1"
    cheap: ClassVar[bool] = True

    @property
    def d(self) -> int:
        """Number of features."""
        return len(self.feature_names)

    def feature_phrase(self, k: int) -> str:
        """Feature k's raw quantity and unit, e.g. "mean (v − 1)², (m/s)²"."""
        unit = self.feature_units[k]
        return f"{self.feature_quantities[k]}, {unit}" if unit else self.feature_quantities[k]

    @property
    def z(self) -> int:
        """Length of a control vector."""
        return int(self.lower.shape[0])

    # -- the MJCF -----------------------------------------------------------------------------

    def mjcf_path(self) -> Path:
        """The scene's MJCF file, `scenes/<name>.xml`."""
        from easyq_tui.locations import scenes_dir

        return scenes_dir() / f"{self.name}.xml"

    def mjcf(self) -> tuple[str, dict[str, bytes]]:
        """The MJCF text and its assets (included files by name), like dm_control's loaders."""
        path = self.mjcf_path()
        common = path.parent / "common"
        assets = {f"common/{p.name}": p.read_bytes() for p in sorted(common.glob("*.xml"))}
        return path.read_text(), assets

    def _compile(self) -> mujoco.MjModel:
        import mujoco

        xml, assets = self.mjcf()
        return mujoco.MjModel.from_xml_string(xml, assets)

    @cached_property
    def model(self) -> mujoco.MjModel:
        """The compiled model, the geometry the viewer draws (cached)."""
        return self._compile()

    # -- normalisation ------------------------------------------------------------------------

    def norm_path(self) -> Path:
        """The divisors file, `scenes/<name>.norm.json`."""
        return self.mjcf_path().with_suffix(".norm.json")

    @cached_property
    def feature_std(self) -> np.ndarray:
        """(d,) normalisation divisors: std of each raw feature under uniformly random controls."""
        path = self.norm_path()
        try:
            data = json.loads(path.read_text())
            std = np.asarray(data["feature_std"], dtype=np.float64)
        except (OSError, ValueError, KeyError) as exc:
            raise SceneError(NORM_MISSING.format(name=self.name, path=path)) from exc
        if std.shape != (self.d,) or not np.all(std > 0):
            raise SceneError(f"scene '{self.name}': bad divisors in {path}")
        return std

    @cached_property
    def definition_hash(self) -> str:
        """sha256 over the MJCF and assets, the code version and the divisors."""
        xml, assets = self.mjcf()
        h = hashlib.sha256()
        for part in (self.name, self.version, xml):
            h.update(part.encode())
        for key in sorted(assets):
            h.update(key.encode())
            h.update(hashlib.sha256(assets[key]).digest())
        h.update(np.asarray(self.feature_std, dtype="<f8").tobytes())
        return h.hexdigest()

    # -- controls and features ----------------------------------------------------------------

    def sample_controls(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Uniformly random controls.

        Args:
            n: Number of control vectors.
            rng: The random generator to draw from.

        Returns:
            (n, z) controls uniform inside [lower, upper].
        """
        return rng.uniform(self.lower, self.upper, size=(n, self.z))

    def check_controls(self, controls: np.ndarray) -> np.ndarray:
        """(n, z) float64 controls, or a SceneError for a wrong shape."""
        controls = np.asarray(controls, dtype=np.float64)
        if controls.ndim == 1:
            controls = controls[None]
        if controls.ndim != 2 or controls.shape[1] != self.z:
            raise SceneError(
                f"scene '{self.name}' takes controls of shape (n, {self.z}), got {controls.shape}"
            )
        return controls

    def raw_features(self, controls: np.ndarray) -> np.ndarray:
        """Unnormalised features of a batch of trajectories.

        Args:
            controls: (n, z) control vectors.

        Returns:
            (n, d) raw features.
        """
        raise NotImplementedError

    def features(self, controls: np.ndarray) -> np.ndarray:
        """(n, z) controls -> (n, d) features divided by `feature_std`."""
        return self.raw_features(controls) / self.feature_std

    def raw_from_normalised(self, features: np.ndarray) -> np.ndarray:
        """(..., d) normalised features (a pool's) -> the raw ones, in `feature_units`."""
        return np.asarray(features, dtype=np.float64) * self.feature_std

    # -- the viewer ---------------------------------------------------------------------------

    def _trajectory(self, u: np.ndarray) -> Trajectory:
        """Joint positions of the trajectory of one (z,) control vector."""
        raise NotImplementedError

    def rollout(self, u: np.ndarray, fps: float = 30.0) -> Rollout:
        """Per-frame body poses of the trajectory of `u`, for the viewer.

        Args:
            u: (z,) control vector.
            fps: Display rate; joint positions are linearly interpolated between the
                simulated states, so any rate works.

        Returns:
            The Rollout with (T, nbody, 3) positions and (T, nbody, 4) wxyz orientations.
        """
        import mujoco

        u = self.check_controls(u)[0]
        traj = self._trajectory(u)
        frames = np.arange(0.0, traj.times[-1] + 1e-9, 1.0 / fps)
        qpos = _interp(frames, traj.times, traj.qpos)
        mocap = None if traj.mocap_pos is None else _interp(frames, traj.times, traj.mocap_pos)
        model = self.model
        data = mujoco.MjData(model)
        xpos = np.empty((len(frames), model.nbody, 3))
        xquat = np.empty((len(frames), model.nbody, 4))
        for k in range(len(frames)):
            data.qpos[:] = qpos[k]
            if mocap is not None:
                data.mocap_pos[:] = mocap[k]
            mujoco.mj_kinematics(model, data)
            xpos[k] = data.xpos
            xquat[k] = data.xquat
        return Rollout(fps=float(fps), xpos=xpos, xquat=xquat)


def _interp(t: np.ndarray, times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of (K, ...) values sampled at (K,) times, at (F,) times -> (F, ...)."""
    flat = values.reshape(len(times), -1)
    out = np.stack([np.interp(t, times, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((len(t),) + values.shape[1:])
