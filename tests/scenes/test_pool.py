"""Pools: caching, corruption and staleness detection, determinism, psi rank, the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from easyq_tui import scenes
from easyq_tui.errors import PoolError
from easyq_tui.pool import build_pool, cache_path, load_pool, psi_rank


def test_pool_is_cached_and_reused(cache_dir: Path) -> None:
    calls: list[tuple[int, int]] = []
    first = load_pool("driver", 200, 3, progress=lambda done, total: calls.append((done, total)))
    assert not first.from_cache and calls[-1] == (200, 200)
    assert Path(first.cache_path).parent == cache_dir
    again = load_pool("driver", 200, 3)
    assert again.from_cache
    assert again.features.tobytes() == first.features.tobytes()
    assert again.controls.tobytes() == first.controls.tobytes()
    assert again.fingerprint == first.fingerprint
    assert first.features.shape == (200, 4) and first.controls.shape == (200, 10)
    assert list(cache_dir.glob("*.tmp")) == []  # the atomic write left nothing behind


def test_key_includes_size_seed_and_definition(cache_dir: Path) -> None:
    a = load_pool("lds", 100, 0)
    b = load_pool("lds", 100, 1)
    c = load_pool("lds", 101, 0)
    assert len({a.cache_path, b.cache_path, c.cache_path}) == 3
    assert a.fingerprint != b.fingerprint
    assert scenes.load("lds").definition_hash[:16] in a.cache_path


@pytest.mark.parametrize("damage", ["truncate", "garbage", "flip a feature", "empty"])
def test_corrupt_cache_file_is_rebuilt(cache_dir: Path, damage: str) -> None:
    good = load_pool("lds", 120, 5)
    path = Path(good.cache_path)
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        path.write_bytes(b"not a pool" * 100)
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a valid npz whose features no longer match the checksum inside it
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["features"] = arrays["features"].copy()
        arrays["features"][7, 2] += 1e-9
        np.savez(path, **arrays)
        assert zipfile.is_zipfile(path)
    rebuilt = load_pool("lds", 120, 5)
    assert not rebuilt.from_cache
    assert rebuilt.features.tobytes() == good.features.tobytes()
    assert load_pool("lds", 120, 5).from_cache  # and the file is whole again


def test_stale_cache_file_is_not_trusted(cache_dir: Path) -> None:
    good = load_pool("driver", 50, 0)
    path = Path(good.cache_path)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    meta["definition_hash"] = "0" * 64  # written by an older scene definition
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)
    assert not load_pool("driver", 50, 0).from_cache


def test_files_of_an_older_definition_are_removed(cache_dir: Path) -> None:
    good = load_pool("driver", 40, 0)
    old = Path(good.cache_path).with_name("pool-driver-n40-s0-0123456789abcdef.npz")
    old.write_bytes(Path(good.cache_path).read_bytes())
    Path(good.cache_path).unlink()
    load_pool("driver", 40, 0)
    assert not old.exists() and Path(good.cache_path).exists()


def test_same_seed_gives_bit_identical_features(cache_dir: Path) -> None:
    scene = scenes.load("driver")
    a = build_pool(scene, 300, 11)
    b = build_pool(scene, 300, 11)
    assert a.features.tobytes() == b.features.tobytes() and a.fingerprint == b.fingerprint
    assert build_pool(scene, 300, 12).fingerprint != a.fingerprint


@pytest.mark.slow
def test_features_do_not_depend_on_workers(cache_dir: Path) -> None:
    scene = scenes.load("tosser")
    one = build_pool(scene, 60, 2, workers=1)
    two = build_pool(scene, 60, 2, workers=2)
    assert one.features.tobytes() == two.features.tobytes()


def test_psi_rank_detects_a_degenerate_feature() -> None:
    rng = np.random.default_rng(0)
    feats = rng.normal(size=(500, 4))
    assert psi_rank(feats, np.random.default_rng(1)) == 4
    feats[:, 3] = 2 * feats[:, 0] - feats[:, 1]  # a dependent column, as in the published LDS
    assert psi_rank(feats, np.random.default_rng(1)) == 3


@pytest.mark.parametrize("args", [(1, 0, 1), (10, -1, 1), (10, 0, 0)])
def test_bad_pool_arguments_raise_pool_error(cache_dir: Path, args) -> None:
    size, seed, workers = args
    with pytest.raises(PoolError):
        load_pool("lds", size, seed, workers=workers)


def _easyq(*args: str, env_dir: Path) -> subprocess.CompletedProcess[str]:
    import os

    env = {**os.environ, "EASYQ_CACHE_DIR": str(env_dir)}
    return subprocess.run(
        [sys.executable, "-m", "easyq_tui", *args], capture_output=True, text=True, env=env
    )


def test_cli_pool_json_line_and_reload(tmp_path: Path) -> None:
    args = ("pool", "--scene", "lds", "--size", "80", "--seed", "4", "--json")
    first = _easyq(*args, env_dir=tmp_path)
    assert first.returncode == 0, first.stderr
    lines = first.stdout.splitlines()
    assert len(lines) == 1
    rec = json.loads(lines[0])
    assert set(rec) == {
        "scene", "locator", "size", "seed", "d", "feature_names", "feature_std", "psi_rank",
        "seconds", "cache_path",
    }  # fmt: skip
    assert rec["scene"] == rec["locator"] == "lds" and rec["size"] == 80 and rec["seed"] == 4 and rec["d"] == 6
    assert rec["psi_rank"] == 6 and len(rec["feature_std"]) == 6
    assert Path(rec["cache_path"]).is_file()
    assert Path(rec["cache_path"]).parent == tmp_path
    assert Path(rec["cache_path"]).name == cache_path(scenes.load("lds"), 80, 4).name
    again = json.loads(_easyq(*args, env_dir=tmp_path).stdout)
    assert again["feature_std"] == rec["feature_std"]


@pytest.mark.parametrize(
    "args",
    [
        ("--scene", "nosuch"),
        ("--scene", "lds", "--size", "1"),
        ("--scene", "lds", "--workers", "0"),
    ],
)
def test_cli_pool_bad_input_is_one_line_exit_2(tmp_path: Path, args) -> None:
    proc = _easyq("pool", *args, env_dir=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    if "nosuch" in args:
        assert "unknown scene 'nosuch'" in proc.stderr


def test_cli_normalise_unknown_scene_exit_2(tmp_path: Path) -> None:
    proc = _easyq("normalise", "--scene", "nosuch", env_dir=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
