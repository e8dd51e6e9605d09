"""Recorded trajectories: ask about trajectories a person already has, instead of simulating.

An `.npz` file (or a folder of one `.npz` per trajectory) holds (docs/api.md):

- `features` (N, d): the raw features of each trajectory; `feature_names` (d,): what each
  measures (say what a larger value means);
- optional `feature_std` (d,): the normalisation divisors (else each feature's standard
  deviation over the N trajectories); optional `feature_units` (d,);
- optional `model`: the path of an MJCF, relative to the file, with `qpos` (N, T, nq) joint
  positions and `fps` (frames per second) for the 3D viewer, and optional `trace_bodies`.
  Without a model there is no 3D view.

In a folder each file holds one trajectory: `features` (d,) and `qpos` (T_k, nq), so T may differ
between trajectories; the other keys may be in any of the files and must agree where repeated.
Files are taken in name order (trajectory k is the k-th name).

`load(path)` checks everything (shapes, finite values, N >= 2, d >= 1, a model that compiles,
qpos as wide as the model's nq) and raises `TrajectoriesError` with one line otherwise. The
result gives the same two objects a built-in scene gives the engine: `.pool(seed)` (a
`pool.Pool` whose controls are the trajectory indices and whose fingerprint is the sha256 of
the file, or of the folder's files) and `.scene` (feature names, divisors, units, the model and
`rollout` for the viewer). `export(scene, size, seed, out)` writes a built-in pool in this
format.

One module over 400 lines on purpose: the format's reader, its checks, the scene-like view of
it and its writer are one contract (docs/api.md) and change together.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from easyq_tui.errors import EasyqError
from easyq_tui.pool import Pool
from easyq_tui.rollout import Rollout

RECORDED = "recorded"
"""The `scene` of a session (and of its pool) whose trajectories come from a file."""
D_MAX = 64
"""Most features (the session file's limit, `session.D_MAX`)."""
N_MAX = 200_000
"""Most trajectories (`options.POOL_MAX`)."""
KEYS = ("features", "feature_names", "feature_std", "feature_units", "model", "qpos", "fps",
        "trace_bodies")

Progress = Callable[[int, int], None]


class TrajectoriesError(EasyqError):
    """A trajectories file that cannot be used: one line naming the file and the problem."""


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Recorded trajectories, checked.

    Attributes:
        path: the file or folder they were read from.
        raw_features: (N, d) raw features.
        feature_names: (d,) names.
        feature_units: (d,) units, "" for none.
        feature_std: (d,) normalisation divisors.
        std_given: whether the divisors came from the file (else computed from it).
        model_path: the MJCF, or None (no 3D view).
        qpos: N arrays (T_k, nq) of joint positions, or None.
        fps: frames per second of qpos.
        trace_bodies: bodies whose paths the viewer traces.
        sha256: hex digest of the file (or of the folder's names and files' digests).
    """

    path: Path
    raw_features: np.ndarray
    feature_names: tuple[str, ...]
    feature_units: tuple[str, ...]
    feature_std: np.ndarray
    std_given: bool
    model_path: Path | None
    qpos: tuple[np.ndarray, ...] | None
    fps: float
    trace_bodies: tuple[str, ...]
    sha256: str

    @property
    def size(self) -> int:
        return int(self.raw_features.shape[0])

    @property
    def d(self) -> int:
        return int(self.raw_features.shape[1])

    @property
    def features(self) -> np.ndarray:
        """(N, d) normalised features: raw / feature_std."""
        out: np.ndarray = self.raw_features / self.feature_std
        return out

    def pool(self, seed: int = 0) -> Pool:
        """The pool the engine asks from: controls (N, 1) are the trajectory indices."""
        controls = np.arange(self.size, dtype=np.float64)[:, None]
        return Pool(RECORDED, self.size, int(seed), controls, self.features, self.sha256,
                    str(self.path), True)

    @cached_property
    def scene(self) -> RecordedScene:
        """The scene-like object the TUI and the viewer use."""
        return RecordedScene(self)


class RecordedScene:
    """What the TUI, the viewer and the engine read of a scene, for recorded trajectories.

    `rollout(u)` takes a pool's control row, which is the trajectory index. There are no
    controls to optimise (`z = 0`, `controllable = False`).
    """

    name = RECORDED
    controllable = False

    def __init__(self, trajectories: Trajectories) -> None:
        self.trajectories = trajectories
        self.feature_names = trajectories.feature_names
        self.feature_quantities: tuple[str, ...] = ()
        """None known: a file names its features but not how they were computed."""
        self.feature_units = trajectories.feature_units
        self.feature_std = trajectories.feature_std
        self.trace_bodies = trajectories.trace_bodies
        self.lower = self.upper = np.zeros(0)
        self.cheap = True
        self.definition_hash = trajectories.sha256
        self.has_model = trajectories.model_path is not None
        self.view_unavailable = (None if self.has_model else
                                 f"{trajectories.path.name} has no model")
        """Why there is no 3D view (shown by the TUI), or None."""

    @property
    def d(self) -> int:
        return len(self.feature_names)

    @property
    def z(self) -> int:
        return 0

    def feature_phrase(self, k: int) -> str:
        """Feature k's unit ("in m/s"), "" for none: a file says no more of how it was computed."""
        unit = self.feature_units[k]
        return f"in {unit}" if unit else ""

    def raw_from_normalised(self, features: np.ndarray) -> np.ndarray:
        """(..., d) normalised features -> raw ones."""
        out: np.ndarray = np.asarray(features, dtype=np.float64) * self.feature_std
        return out

    def features(self, controls: np.ndarray) -> np.ndarray:
        """(n, 1) trajectory indices -> (n, d) normalised features."""
        idx = np.asarray(controls, dtype=np.float64).reshape(-1).astype(np.int64)
        return self.trajectories.features[idx]

    @cached_property
    def model(self) -> Any:
        """The compiled MJCF (the viewer's geometry)."""
        if self.trajectories.model_path is None:
            raise TrajectoriesError(f"{self.trajectories.path}: no model, so no 3D view")
        return _compile(self.trajectories.model_path, self.trajectories.path)

    def rollout(self, u: np.ndarray, fps: float | None = None) -> Rollout:
        """Body poses of trajectory `int(u[0])` by forward kinematics of its qpos.

        Args:
            u: (1,) the trajectory's index (its pool control row).
            fps: ignored: the frames are the file's, at its own rate.
        """
        import mujoco

        qpos = self.trajectories.qpos
        if qpos is None:
            raise TrajectoriesError(f"{self.trajectories.path}: no qpos, so no 3D view")
        frames = qpos[int(np.asarray(u, dtype=np.float64).reshape(-1)[0])]
        model = self.model
        data = mujoco.MjData(model)
        xpos = np.empty((len(frames), model.nbody, 3))
        xquat = np.empty((len(frames), model.nbody, 4))
        for k, q in enumerate(frames):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            xpos[k], xquat[k] = data.xpos, data.xquat
        return Rollout(fps=self.trajectories.fps, xpos=xpos, xquat=xquat)

    @cached_property
    def _framing(self) -> tuple[np.ndarray, float]:
        """(center (3,), size) of the bodies over trajectory 0: the camera frames them."""
        pos = self.rollout(np.zeros(1)).xpos[:, 1:].reshape(-1, 3)
        if not len(pos):
            return np.zeros(3), 1.0
        lo, hi = pos.min(axis=0), pos.max(axis=0)
        return (lo + hi) / 2, float(max(np.max(hi - lo), 0.1))

    @property
    def side_offset(self) -> tuple[float, float, float]:
        return (1.4 * self._framing[1], 0.0, 0.0)

    @property
    def camera_look_at(self) -> tuple[float, float, float]:
        c = self._framing[0]
        return (float(c[0]), float(c[1]), float(c[2]))

    @property
    def camera_position(self) -> tuple[float, float, float]:
        c, size = self._framing
        return (float(c[0]), float(c[1] - 3.2 * size), float(c[2] + 1.6 * size))


# ---- reading ---------------------------------------------------------------------------------


def sha256_of(path: Path | str) -> str:
    """sha256 of a file, or of a folder's `.npz` files (their names and digests, in order)."""
    path = Path(path)
    if path.is_dir():
        h = hashlib.sha256(b"easyq-trajectories-folder\0")
        for f in _folder_files(path):
            h.update(f.name.encode() + b"\0" + bytes.fromhex(sha256_of(f)))
        return h.hexdigest()
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _folder_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.suffix == ".npz" and p.is_file())


def _read_npz(path: Path, where: Path) -> tuple[dict[str, np.ndarray], bytes]:
    """The arrays of an .npz (no pickles) and the bytes they were read from."""
    try:
        data = path.read_bytes()
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except OSError as exc:
        raise TrajectoriesError(f"{where}: cannot read ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - a broken zip, a pickle, a bad header: one line
        raise TrajectoriesError(f"{where}: not a readable .npz file ({_short(exc)})") from None
    unknown = sorted(set(arrays) - set(KEYS))
    if unknown:
        raise TrajectoriesError(f"{where}: unknown keys {unknown} (expected {', '.join(KEYS)})")
    return arrays, data


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:160]


def _strings(value: np.ndarray, where: str, what: str, n: int | None) -> tuple[str, ...]:
    arr = np.asarray(value)
    if arr.dtype.kind == "S":
        arr = np.char.decode(arr, "utf-8")
    if arr.dtype.kind != "U" or arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "a list of"
        raise TrajectoriesError(f"{where}: '{what}' must be {want} strings, got "
                                f"{arr.dtype} of shape {arr.shape}")
    return tuple(str(s) for s in arr)


def _scalar_string(value: np.ndarray, where: str, what: str) -> str:
    arr = np.asarray(value)
    if arr.dtype.kind == "S":
        arr = np.char.decode(arr, "utf-8")
    if arr.dtype.kind != "U" or arr.ndim != 0 or not str(arr):
        raise TrajectoriesError(f"{where}: '{what}' must be one non-empty string (a path)")
    return str(arr)


def _numbers(value: np.ndarray, where: str, what: str, ndim: int, shape: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf" or arr.ndim != ndim:
        raise TrajectoriesError(f"{where}: '{what}' must be {shape} numbers, got {arr.dtype} "
                                f"of shape {arr.shape}")
    arr = arr.astype(np.float64)
    bad = ~np.isfinite(arr)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise TrajectoriesError(f"{where}: '{what}' has {int(bad.sum())} values that are not "
                                f"finite (the first at index {list(first)})")
    return arr


def load(path: Path | str) -> Trajectories:
    """Read and check recorded trajectories (a file, or a folder of one file per trajectory).

    Raises:
        TrajectoriesError: one line naming the file and the first problem found.
    """
    path = Path(path)
    if path.is_dir():
        files = _folder_files(path)
        if not files:
            raise TrajectoriesError(f"{path}: a folder with no .npz files")
        parts = [_read_npz(f, f)[0] for f in files]
        rows, qpos_list = [], []
        shared: dict[str, tuple[Path, np.ndarray]] = {}
        for f, arrays in zip(files, parts, strict=True):
            if "features" not in arrays:
                raise TrajectoriesError(f"{f}: no 'features' array")
            rows.append(_numbers(arrays["features"], str(f), "features", 1, "(d,)"))
            if "qpos" in arrays:
                qpos_list.append(_numbers(arrays["qpos"], str(f), "qpos", 2, "(T, nq)"))
            for key in ("feature_names", "feature_std", "feature_units", "model", "fps",
                        "trace_bodies"):
                if key in arrays:
                    if key in shared and not np.array_equal(shared[key][1], arrays[key]):
                        raise TrajectoriesError(f"{f}: '{key}' differs from {shared[key][0].name}'s")
                    shared.setdefault(key, (f, arrays[key]))
        if len({r.shape for r in rows}) != 1:
            raise TrajectoriesError(f"{path}: the files' 'features' have different lengths "
                                    f"{sorted({r.shape[0] for r in rows})}")
        if qpos_list and len(qpos_list) != len(files):
            raise TrajectoriesError(f"{path}: {len(qpos_list)} of {len(files)} files have 'qpos'")
        merged = {k: v for k, (_, v) in shared.items()}
        merged["features"] = np.stack(rows)
        return _check(path, merged, qpos_list or None, sha256_of(path))
    if not path.exists():
        raise TrajectoriesError(f"{path}: no such file or folder")
    arrays, data = _read_npz(path, path)
    qpos = None
    if "qpos" in arrays:
        q = _numbers(arrays["qpos"], str(path), "qpos", 3, "(N, T, nq)")
        qpos = list(q)
    return _check(path, arrays, qpos, hashlib.sha256(data).hexdigest())


def _check(path: Path, arrays: dict[str, np.ndarray], qpos: list[np.ndarray] | None,
           digest: str, where: str | None = None) -> Trajectories:
    where = where or str(path)
    for key in ("features", "feature_names"):
        if key not in arrays:
            raise TrajectoriesError(f"{where}: no '{key}' array (keys: {', '.join(sorted(arrays))})")
    raw = _numbers(arrays["features"], where, "features", 2, "(N, d)")
    n, d = raw.shape
    if n < 2:
        raise TrajectoriesError(f"{where}: {n} trajectories; a question needs at least 2")
    if n > N_MAX:
        raise TrajectoriesError(f"{where}: {n} trajectories, more than {N_MAX}")
    if not 1 <= d <= D_MAX:
        raise TrajectoriesError(f"{where}: {d} features; from 1 to {D_MAX} are allowed")
    names = _strings(arrays["feature_names"], where, "feature_names", d)
    if any(not s.strip() for s in names):
        raise TrajectoriesError(f"{where}: a feature name is empty")
    units = (_strings(arrays["feature_units"], where, "feature_units", d)
             if "feature_units" in arrays else ("",) * d)
    given = "feature_std" in arrays
    if given:
        std = _numbers(arrays["feature_std"], where, "feature_std", 1, "(d,)")
        if std.shape != (d,) or not np.all(std > 0):
            raise TrajectoriesError(f"{where}: 'feature_std' must be ({d},) positive numbers")
    else:
        std = raw.std(axis=0)
        flat = np.flatnonzero(~(std > 0))
        if flat.size:
            k = int(flat[0])
            raise TrajectoriesError(f"{where}: feature {names[k]!r} has the same value in every "
                                    "trajectory (spread 0): drop it, or give 'feature_std'")
    model_path, fps = None, 30.0
    trace: tuple[str, ...] = ()
    if "model" in arrays:
        model_path = ((path if path.is_dir() else path.parent) / _scalar_string(
            arrays["model"], where, "model")).resolve()
        if qpos is None:
            raise TrajectoriesError(f"{where}: a 'model' but no 'qpos' to show with it")
        if "fps" not in arrays:
            raise TrajectoriesError(f"{where}: 'qpos' needs 'fps' (frames per second)")
        fps_arr = _numbers(arrays["fps"], where, "fps", 0, "one")
        fps = float(fps_arr)
        if not fps > 0:
            raise TrajectoriesError(f"{where}: 'fps' must be positive, got {fps:g}")
        trace = (_strings(arrays["trace_bodies"], where, "trace_bodies", None)
                 if "trace_bodies" in arrays else ())
        model = _compile(model_path, path)
        if len(qpos) != n:
            raise TrajectoriesError(f"{where}: 'qpos' holds {len(qpos)} trajectories, "
                                    f"'features' {n}")
        for k, q in enumerate(qpos):
            if q.shape[0] < 1 or q.shape[1] != model.nq:
                raise TrajectoriesError(f"{where}: trajectory {k}'s qpos is {q.shape[1]} wide "
                                        f"({q.shape[0]} frames); the model has nq = {model.nq}"
                                        if q.shape[0] else f"{where}: trajectory {k} has no frames")
        _check_bodies(model, trace, where)
    elif qpos is not None:
        raise TrajectoriesError(f"{where}: 'qpos' without a 'model' (the MJCF it moves)")
    return Trajectories(path=path, raw_features=raw, feature_names=names, feature_units=units,
                        feature_std=std, std_given=given, model_path=model_path,
                        qpos=None if model_path is None else tuple(qpos or ()), fps=fps,
                        trace_bodies=trace, sha256=digest)


def from_arrays(features: Any, feature_names: Sequence[str] | None = None,
                feature_std: Any = None, feature_units: Sequence[str] | None = None
                ) -> Trajectories:
    """Trajectories from arrays in memory (the Python API), checked as a file is.

    Args:
        features: (N, d) raw features.
        feature_names: (d,) names; default "feature 1", ..., "feature d".
        feature_std: (d,) divisors; default each feature's standard deviation.
        feature_units: (d,) units; default none.

    Returns:
        Trajectories with no file (`sha256` is "" until they are written).
    """
    arr = np.asarray(features)
    arrays: dict[str, np.ndarray] = {"features": arr}
    d = arr.shape[1] if arr.ndim == 2 else 0
    arrays["feature_names"] = np.asarray(
        list(feature_names) if feature_names is not None
        else [f"feature {k + 1}" for k in range(d)], dtype=str)
    if feature_std is not None:
        arrays["feature_std"] = np.asarray(feature_std)
    if feature_units is not None:
        arrays["feature_units"] = np.asarray(list(feature_units), dtype=str)
    return _check(Path("features"), arrays, None, "", where="features")


def _check_bodies(model: Any, names: Sequence[str], where: str) -> None:
    import mujoco

    missing = [b for b in names if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) < 0]
    if missing:
        raise TrajectoriesError(f"{where}: trace_bodies {missing} are not bodies of the model")


def _compile(model_path: Path, where: Path) -> Any:
    import mujoco

    if not model_path.is_file():
        raise TrajectoriesError(f"{where}: its model {model_path} does not exist")
    try:
        return mujoco.MjModel.from_xml_path(str(model_path))
    except Exception as exc:  # noqa: BLE001 - MuJoCo's parse and compile errors: one line
        raise TrajectoriesError(f"{where}: its model {model_path} does not load "
                                f"({_short(exc)})") from None


def is_path(scene: str) -> bool:
    """Whether a run's scene names recorded trajectories: an `.npz` file, or a folder written
    with its final "/" (so a folder that happens to share a scene's name is never taken)."""
    return scene.endswith((".npz", "/"))


def resolve(path: str | Path, session_path: Path | None = None) -> Path:
    """A session's trajectories path: a relative one is relative to the session file's folder."""
    p = Path(path)
    if p.is_absolute() or session_path is None:
        return p
    return Path(session_path).parent / p


# ---- writing ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Record:
    """What `write` stores (see the module docstring for each key)."""

    features: np.ndarray
    feature_names: Sequence[str]
    feature_std: np.ndarray | None = None
    feature_units: Sequence[str] | None = None
    model: str | None = None
    qpos: np.ndarray | None = None
    fps: float | None = None
    trace_bodies: Sequence[str] = field(default_factory=tuple)


def write(path: Path | str, record: Record) -> None:
    """Write a trajectories `.npz` atomically (temporary file, fsync, rename)."""
    from easyq_tui.atomic import write_atomic

    arrays: dict[str, np.ndarray] = {
        "features": np.asarray(record.features, dtype=np.float64),
        "feature_names": np.asarray(list(record.feature_names), dtype=str),
    }
    if record.feature_std is not None:
        arrays["feature_std"] = np.asarray(record.feature_std, dtype=np.float64)
    if record.feature_units is not None:
        arrays["feature_units"] = np.asarray(list(record.feature_units), dtype=str)
    if record.model is not None:
        arrays["model"] = np.asarray(record.model)
        arrays["qpos"] = np.asarray(record.qpos, dtype=np.float64)
        arrays["fps"] = np.asarray(float(record.fps or 30.0))
        if record.trace_bodies:
            arrays["trace_bodies"] = np.asarray(list(record.trace_bodies), dtype=str)
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    write_atomic(path, buf.getvalue())


def export(scene: Any, size: int, seed: int, out: Path | str, *, poses: bool = True,
           fps: float = 30.0, workers: int = 1, progress: Progress | None = None) -> Record:
    """Write the built-in pool (scene, size, seed) as recorded trajectories.

    The raw features are the pool's own (the same controls, simulated the same way), so asking
    from the file asks the same questions as `--scene`. With `poses`, every trajectory's joint
    positions at `fps` are stored with the scene's MJCF (by its path relative to `out`).

    Returns:
        What was written.
    """
    from easyq_tui import pool as pool_mod

    controls = scene.sample_controls(size, np.random.default_rng(seed))
    raw = pool_mod.raw_features(scene, controls, workers=workers, progress=progress)
    out = Path(out)
    model = qpos = None
    if poses:
        from easyq_tui.scenes.base import _interp

        frames = []
        for u in controls:
            traj = scene.trajectory(u)
            t = np.arange(0.0, traj.times[-1] + 1e-9, 1.0 / fps)
            frames.append(_interp(t, traj.times, traj.qpos))
        length = max(len(f) for f in frames)
        # The built-in scenes have one horizon; pad any shorter one by holding its last frame.
        qpos = np.stack([np.concatenate([f, np.repeat(f[-1:], length - len(f), axis=0)])
                         for f in frames])
        model = os.path.relpath(scene.mjcf_path().resolve(), out.resolve().parent)
    record = Record(features=raw, feature_names=scene.feature_names,
                    feature_std=scene.feature_std, feature_units=scene.feature_units,
                    model=model, qpos=qpos, fps=fps if poses else None,
                    trace_bodies=tuple(scene.trace_bodies) if poses else ())
    write(out, record)
    return record
