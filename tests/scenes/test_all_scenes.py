"""One body of checks over every registered scene (dm_control's suite_test pattern)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from easyq_tui import scenes
from easyq_tui.errors import SceneError
from easyq_tui.pool import psi_rank
from easyq_tui.rollout import Rollout
from tests.scenes.conftest import fresh_features

EXPECTED_D = {"lds": 6, "driver": 4, "tosser": 4, "fetch": 4}
SLOW = {"tosser", "fetch"}
ALL = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in scenes.names()]


def halton(n: int, dim: int) -> np.ndarray:
    """(n, dim) deterministic low-discrepancy points in [0, 1)."""
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71]
    out = np.empty((n, dim))
    for j in range(dim):
        base = primes[j % len(primes)]
        for i in range(n):
            f, r, k = 1.0, 0.0, i + 1 + j // len(primes)
            while k:
                f /= base
                r += f * (k % base)
                k //= base
            out[i, j] = r
    return out


def test_registry_names_and_default() -> None:
    assert scenes.names() == ("lds", "driver", "tosser", "fetch")
    assert scenes.DEFAULT_SCENE in scenes.names()


def test_unknown_scene_is_a_clear_error() -> None:
    with pytest.raises(SceneError, match=r"unknown scene 'nosuch' \(choose from lds, driver"):
        scenes.load("nosuch")


@pytest.mark.parametrize("name", ["lds", "driver", "tosser"])
def test_mjcf_file_loads_on_its_own(name: str) -> None:
    """The self-contained MJCF files load by path; Fetch needs its gymnasium-robotics assets."""
    assert mujoco.__version__ == "4.0.1"
    m = mujoco.MjModel.from_xml_path(str(scenes.load(name).mjcf_path()))
    assert m.nbody == scenes.load(name).model.nbody


@pytest.mark.parametrize("name", scenes.names())
def test_model_compiles_and_every_element_is_named(name: str) -> None:
    scene = scenes.load(name)
    m = scene.model
    assert isinstance(m, mujoco.MjModel)
    assert scene.mjcf_path().read_text().count('<compiler angle="radian"') == 1
    for obj, count in [
        (mujoco.mjtObj.mjOBJ_BODY, m.nbody),
        (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
        (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
        (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
    ]:
        unnamed = [i for i in range(count) if not mujoco.mj_id2name(m, obj, i)]
        assert unnamed == [], f"{name}: unnamed {obj.name} {unnamed}"


@pytest.mark.parametrize("name", scenes.names())
def test_model_steps_without_warnings(name: str) -> None:
    scene = scenes.load(name)
    m = scene.model
    d = mujoco.MjData(m)
    ctrl = halton(50, max(m.nu, 1))
    for k in range(50):
        if m.nu:
            d.ctrl[:] = -1 + 2 * ctrl[k, : m.nu]
        mujoco.mj_step(m, d)
    assert [w.number for w in d.warning] == [0] * len(d.warning)


@pytest.mark.parametrize("name", scenes.names())
def test_dimensions_names_and_bounds(name: str) -> None:
    scene = scenes.load(name)
    assert scene.d == EXPECTED_D[name] == len(scene.feature_names)
    assert len(set(scene.feature_names)) == scene.d
    assert all(isinstance(f, str) and f for f in scene.feature_names)
    assert scene.lower.shape == scene.upper.shape == (scene.z,)
    assert np.all(scene.lower < scene.upper)
    assert scene.feature_std.shape == (scene.d,) and np.all(scene.feature_std > 0)
    u = scene.sample_controls(100, np.random.default_rng(0))
    assert u.shape == (100, scene.z)
    assert np.all((u >= scene.lower) & (u <= scene.upper))


@pytest.mark.parametrize("name", ALL)
def test_same_controls_give_bit_identical_features(name: str) -> None:
    scene = scenes.load(name)
    u = scene.sample_controls(3, np.random.default_rng(1))
    a = scene.features(u)
    b = scene.features(u)
    single = np.concatenate([scene.features(u[k : k + 1]) for k in range(3)])
    assert a.shape == (3, scene.d)
    assert a.tobytes() == b.tobytes() == single.tobytes()
    assert np.array_equal(a, scene.raw_features(u) / scene.feature_std)


@pytest.mark.parametrize("name", ALL)
def test_fresh_sample_has_unit_std(name: str) -> None:
    feats = fresh_features(name)
    std = feats.std(axis=0)
    # Fetch's fresh sample is small (128 rollouts), so sampling noise alone is ~7%; its
    # 1000-trajectory pool is within 5% (see the benchmark). The others use >= 1000.
    tol = 0.15 if name == "fetch" else 0.05
    assert np.all(np.abs(std - 1) < tol), f"{name}: std {std}"


@pytest.mark.parametrize("name", ALL)
def test_psi_of_random_pairs_has_full_rank(name: str) -> None:
    scene = scenes.load(name)
    assert psi_rank(fresh_features(name), np.random.default_rng(0)) == scene.d


@pytest.mark.parametrize("name", ALL)
def test_rollout_poses_have_viewer_shapes(name: str) -> None:
    scene = scenes.load(name)
    u = scene.sample_controls(1, np.random.default_rng(2))[0]
    r = scene.rollout(u, fps=30)
    assert isinstance(r, Rollout)
    assert r.fps == 30
    assert r.xpos.shape == (r.T, scene.model.nbody, 3)
    assert r.xquat.shape == (r.T, scene.model.nbody, 4)
    assert np.allclose(np.linalg.norm(r.xquat, axis=2), 1.0)
    assert 1.0 <= r.duration <= 6.0
    assert np.all(np.isfinite(r.xpos))
    for body in scene.trace_bodies:
        b = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_BODY, body)
        assert b > 0, body
        assert np.ptp(r.xpos[:, b], axis=0).max() > 1e-3, f"{body} does not move"
    assert len(scene.camera_position) == len(scene.camera_look_at) == 3
    assert np.linalg.norm(scene.side_offset) > 0
    assert scene.rollout(u, fps=10).T < r.T


@pytest.mark.parametrize("name", scenes.names())
def test_definition_hash_is_stable_and_distinct(name: str) -> None:
    scene = scenes.load(name)
    assert len(scene.definition_hash) == 64
    others = {scenes.load(n).definition_hash for n in scenes.names() if n != name}
    assert scene.definition_hash not in others
