"""Trajectory pools: N trajectories with their controls and normalised features, cached on disk.

The candidate queries are all unordered pairs of a pool (spec "Query spaces"): a pool of 1000
gives 499,500 pairs from 1000 simulations. A pool is a pure function of (scene definition,
size, seed): the controls are drawn from `default_rng(seed)` up front, and the features are
computed in fixed chunks whatever the number of workers, so they are bit-identical across
runs and across `workers` values.

The cache file is an `.npz` whose metadata carries a sha256 of its arrays; a file that fails
to parse, whose checksum does not match, or whose key differs is rebuilt, never trusted.
Writes go to a temporary file in the same folder and are moved into place with `os.replace`.
"""

from __future__ import annotations

import hashlib
import io
import json
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from easyq_tui.atomic import write_atomic
from easyq_tui.errors import EasyqWarning, PoolError, SceneError
from easyq_tui.scenes import Scene, load

FORMAT = 1
CHUNK = 25  # trajectories per task for simulated scenes; fixed, so results ignore `workers`

Progress = Callable[[int, int], None]


@dataclass(frozen=True, eq=False)
class Pool:
    """A pool of trajectories; its pairs are the candidate queries.

    Attributes:
        scene: The scene's locator (its name for a built-in; `easyq_tui.scenes`).
        size: Number of trajectories N.
        seed: Seed of the control sample.
        controls: (N, z) control vectors.
        features: (N, d) normalised features.
        fingerprint: sha256 over scene.definition_hash, size, seed and the feature bytes.
        cache_path: The cache file it was stored in or read from.
        from_cache: True when it was read from the cache instead of built.
    """

    scene: str
    size: int
    seed: int
    controls: np.ndarray
    features: np.ndarray
    fingerprint: str
    cache_path: str | None = None
    from_cache: bool = False


def fingerprint(definition_hash: str, size: int, seed: int, features: np.ndarray) -> str:
    """sha256 hex digest identifying a pool's content."""
    h = hashlib.sha256(f"{definition_hash}|{size}|{seed}|".encode())
    h.update(np.ascontiguousarray(features, dtype="<f8").tobytes())
    return h.hexdigest()


def cache_path(scene: Scene, size: int, seed: int) -> Path:
    """Where the pool (scene, size, seed) is cached; the name carries the definition hash."""
    from easyq_tui.locations import cache_dir

    return cache_dir() / f"pool-{scene.name}-n{size}-s{seed}-{scene.definition_hash[:16]}.npz"


def raw_features(
    scene: Scene,
    controls: np.ndarray,
    *,
    workers: int = 1,
    progress: Progress | None = None,
) -> np.ndarray:
    """Raw features of many trajectories, in fixed chunks over `workers` threads.

    MuJoCo releases the GIL while it steps, so threads scale; each scene keeps one MjData per
    thread. Cheap (numpy) scenes run in one batch on the calling thread.

    Args:
        scene: The scene.
        controls: (n, z) control vectors.
        workers: Number of worker threads.
        progress: Called as progress(done, total) on the calling thread.

    Returns:
        (n, d) raw features.
    """
    n = controls.shape[0]
    if scene.cheap:
        out = checked_features(scene, controls, 0)
        if progress:
            progress(n, n)
        return out
    _ = scene.model  # compile once here, not once per racing worker thread
    starts = range(0, n, CHUNK)
    out = np.empty((n, scene.d))
    done = 0
    ex = ThreadPoolExecutor(max_workers=workers)
    try:
        futures = {ex.submit(checked_features, scene, controls[s : s + CHUNK], s): s
                   for s in starts}
        if progress:
            progress(0, n)
        for fut in as_completed(futures):
            s = futures[fut]
            out[s : s + CHUNK] = fut.result()
            done += min(CHUNK, n - s)
            if progress:
                progress(done, n)
    finally:
        # On Ctrl-C (or a failing chunk) drop the queued chunks instead of finishing them.
        ex.shutdown(wait=True, cancel_futures=True)
    return out


def checked_features(scene: Scene, controls: np.ndarray, first: int = 0) -> np.ndarray:
    """`scene.raw_features(controls)`, refused unless it is a finite (n, d) array.

    Args:
        scene: The scene.
        controls: (n, z) control vectors, rows `first`, `first + 1`, ... of the whole batch.
        first: Index of the first row in the batch (for the message).

    Raises:
        SceneError: a wrong shape, or NaN or inf (one line, naming the trajectory and feature).
    """
    n = controls.shape[0]
    where = f"scene {scene.locator}: raw_features"
    try:
        out = np.asarray(scene.raw_features(controls), dtype=np.float64)
    except (TypeError, ValueError) as exc:  # not numbers at all
        raise SceneError(f"{where} did not return numbers ({exc})") from None
    if out.shape != (n, scene.d):
        raise SceneError(f"{where} returned shape {out.shape} for {n} control vectors; expected "
                         f"({n}, {scene.d}), one column per feature name")
    bad = ~np.isfinite(out)
    if bad.any():
        row, col = (int(k) for k in np.argwhere(bad)[0])
        raise SceneError(f"{where} returned {out[row, col]} for trajectory #{first + row}, "
                         f"feature {scene.feature_names[col]!r}; features must be finite")
    return out


def build_pool(
    scene: Scene, size: int, seed: int, *, workers: int = 1, progress: Progress | None = None
) -> Pool:
    """Simulate a pool (no cache).

    Args:
        scene: The scene.
        size: Number of trajectories N.
        seed: Seed of `np.random.default_rng` for the controls.
        workers: Worker threads for simulated scenes.
        progress: Called as progress(done, total).

    Returns:
        The Pool.
    """
    controls = scene.sample_controls(size, np.random.default_rng(seed))
    feats = raw_features(scene, controls, workers=workers, progress=progress) / scene.feature_std
    fp = fingerprint(scene.definition_hash, size, seed, feats)
    return Pool(scene.locator, size, seed, controls, feats, fp)


def _checksum(controls: np.ndarray, features: np.ndarray) -> str:
    h = hashlib.sha256(np.ascontiguousarray(controls, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(features, dtype="<f8").tobytes())
    return h.hexdigest()


def _write(path: Path, pool: Pool, scene: Scene) -> None:
    """Write the cache file atomically, so two processes never see half a pool."""
    meta = {
        "format": FORMAT,
        "scene": scene.name,
        "size": pool.size,
        "seed": pool.seed,
        "definition_hash": scene.definition_hash,
        "fingerprint": pool.fingerprint,
        "checksum": _checksum(pool.controls, pool.features),
    }
    buf = io.BytesIO()
    np.savez(buf, controls=pool.controls, features=pool.features, meta=np.array(json.dumps(meta)))
    write_atomic(path, buf.getvalue())


def _read(path: Path, scene: Scene, size: int, seed: int) -> Pool | None:
    """The cached pool, or None if the file is missing, corrupt or stale."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            controls, feats = z["controls"], z["features"]
    except Exception:  # noqa: BLE001 - any unreadable file is rebuilt, whatever broke it
        return None
    expected = {
        "format": FORMAT,
        "scene": scene.name,
        "size": size,
        "seed": seed,
        "definition_hash": scene.definition_hash,
    }
    if any(meta.get(k) != v for k, v in expected.items()):
        return None
    if controls.shape != (size, scene.z) or feats.shape != (size, scene.d):
        return None
    if meta.get("checksum") != _checksum(controls, feats):
        return None
    fp = fingerprint(scene.definition_hash, size, seed, feats)
    if meta.get("fingerprint") != fp:
        return None
    return Pool(scene.locator, size, seed, controls, feats, fp, str(path), True)


def load_pool(
    scene: str | Scene,
    size: int,
    seed: int,
    *,
    workers: int = 1,
    progress: Progress | None = None,
) -> Pool:
    """The pool (scene, size, seed): from the cache if it is intact, else built and cached.

    Args:
        scene: A scene name or Scene.
        size: Number of trajectories N (at least 2, so there is a pair).
        seed: Seed of the control sample (>= 0).
        workers: Worker threads for simulated scenes (>= 1); the result does not depend on it.
        progress: Called as progress(done, total) while building.

    Returns:
        The Pool, with `cache_path` set.

    Raises:
        SceneError: Unknown scene name.
        PoolError: Bad size, seed or workers.
    """
    scene = load(scene) if isinstance(scene, str) else scene
    if size < 2:
        raise PoolError(f"pool size must be at least 2, got {size}")
    if seed < 0:
        raise PoolError(f"seed must be non-negative, got {seed}")
    if workers < 1:
        raise PoolError(f"workers must be at least 1, got {workers}")
    path = cache_path(scene, size, seed)
    cached = _read(path, scene, size, seed)
    if cached is not None:
        if progress:
            progress(size, size)
        warn_rank(scene, cached)
        return cached
    pool = build_pool(scene, size, seed, workers=workers, progress=progress)
    warn_rank(scene, pool)
    try:
        _write(path, pool, scene)
    except OSError:
        return pool  # an unwritable cache costs a rebuild next time, nothing more
    _remove_stale(path)
    return Pool(pool.scene, size, seed, pool.controls, pool.features, pool.fingerprint, str(path))


def rank_warning(scene: Scene, pool: Pool) -> str | None:
    """A one-line warning when psi = Phi(A) - Phi(B) over the pool does not span R^d."""
    rank = psi_rank(pool.features, np.random.default_rng(pool.seed))
    if rank >= scene.d:
        return None
    return (f"scene {scene.locator}: psi has rank {rank} of d = {scene.d} over random pairs of "
            f"the pool; the weights along {scene.d - rank} direction(s) of the features cannot "
            "be learned (a feature is constant or a combination of others)")


def warn_rank(scene: Scene, pool: Pool) -> None:
    """`rank_warning` as an `EasyqWarning` (the CLI prints it as one line on stderr)."""
    message = rank_warning(scene, pool)
    if message is not None:
        warnings.warn(message, EasyqWarning, stacklevel=3)


def _remove_stale(path: Path) -> None:
    """Delete cache files of the same (scene, size, seed) made by older scene definitions."""
    prefix = path.name.rsplit("-", 1)[0] + "-"
    for old in path.parent.glob(prefix + "*.npz"):
        if old != path:
            old.unlink(missing_ok=True)


def psi_rank(features: np.ndarray, rng: np.random.Generator, n_pairs: int = 2000) -> int:
    """Numerical rank of psi = Phi(A) - Phi(B) over random pairs of the pool.

    Args:
        features: (N, d) pool features.
        rng: Draws the pairs.
        n_pairs: Number of random pairs (i != j).

    Returns:
        The rank of the (n_pairs, d) matrix of differences; d means psi spans R^d.
    """
    n = features.shape[0]
    i = rng.integers(0, n, size=n_pairs)
    j = (i + rng.integers(1, n, size=n_pairs)) % n  # j != i
    return int(np.linalg.matrix_rank(features[i] - features[j]))
