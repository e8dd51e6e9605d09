"""Physics sanity, one scene at a time: the dynamics do what the spec says they do."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from easyq_tui import scenes
from easyq_tui.scenes import driver, fetch, lds, tosser

# -- LDS ----------------------------------------------------------------------------------------


def test_lds_positions_match_the_closed_form_double_integrator() -> None:
    u = lds.LDS().sample_controls(50, np.random.default_rng(3))
    p, v = lds.simulate(u)
    steps = np.repeat(u.reshape(-1, 5, 3), 5, axis=1)  # (n, 25, 3) per-step inputs
    for t in range(1, 26):
        # p_t = c * sum_{s < t} v_s with v_s = g * sum_{r < s} u_r  =>  c g sum_r (t - 1 - r) u_r
        weights = (t - 1 - np.arange(t))[None, :, None]
        closed = lds.POSITION_GAIN * lds.CONTROL_GAIN * (weights * steps[:, :t]).sum(axis=1)
        assert np.allclose(p[:, t - 1], closed, atol=1e-12)
        assert np.allclose(v[:, t - 1], lds.CONTROL_GAIN * steps[:, :t].sum(axis=1), atol=1e-12)


def test_lds_channels_are_driven_independently() -> None:
    """The published defect fed one input to all three channels (equal speed features)."""
    scene = scenes.load("lds")
    u = np.zeros(15)
    u[0::3] = 0.1  # push bead 1 only
    f = scene.raw_features(u[None])[0]
    assert f[0] > 0 and f[2] == 0 and f[4] == 0
    assert f[3] == f[5] == 1.0  # beads 2 and 3 stay at 0, one unit from the marker


# -- Driver -------------------------------------------------------------------------------------


def test_driver_other_car_merges_into_the_centre_lane() -> None:
    x_end, _, heading_end, _ = driver.OTHER[-1]
    assert abs(x_end) < 0.02
    assert abs(heading_end - np.pi / 2) < 0.02
    assert driver.OTHER[0, 0] > 0.15  # it starts in the right lane


def test_driver_ego_coasts_straight_without_controls() -> None:
    s = driver.ego_states(np.zeros((1, 10)))[0]
    assert np.allclose(s[:, 0], 0) and np.allclose(s[:, 2], np.pi / 2)
    assert np.allclose(s[:, 3], 0.4 * 0.9 ** np.arange(1, 51))  # v += dt (0 - v)
    f = scenes.load("driver").raw_features(np.zeros((1, 10)))[0]
    assert f[0] == 1.0 and np.isclose(f[2], 1.0)  # in the centre lane, along the road


def test_driver_steering_leaves_the_lane_and_turns() -> None:
    scene = scenes.load("driver")
    straight = scene.raw_features(np.zeros((1, 10)))[0]
    u = np.tile([1.0, 1.0], 5)  # full left steer, full throttle
    turned = scene.raw_features(u[None])[0]
    assert turned[0] < straight[0] and turned[2] < straight[2]


# -- Tosser -------------------------------------------------------------------------------------


@pytest.mark.slow
def test_tosser_rollout_equals_a_step_loop() -> None:
    scene = scenes.load("tosser")
    u = scene.sample_controls(1, np.random.default_rng(4))[0]
    q = scene.simulate(u[None])[0]
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.qpos[:] = u[:5]
    for t in range(tosser.STEPS):
        d.ctrl[:] = u[5:7] if 150 <= t < 175 else u[7:9] if 175 <= t < 200 else 0.0
        mujoco.mj_step(m, d)
        assert np.array_equal(d.qpos, q[t + 1])


@pytest.mark.slow
def test_tosser_object_falls_onto_the_hand_then_flies_and_lands() -> None:
    scene = scenes.load("tosser")
    u = scene.sample_controls(60, np.random.default_rng(5))
    q = scene.simulate(u)
    z = tosser.OBJECT_START[2] + q[:, :, tosser.OBJ_Z]
    y = tosser.OBJECT_START[1] + q[:, :, tosser.OBJ_Y]
    assert np.all((z[:, 149] > 0.4) & (z[:, 149] < 0.85))  # resting on the hand at step 149
    assert np.all(z[:, -1] < 0.2)  # on the floor at the end
    forward = -y[:, -1]
    assert forward.min() < 0.3 < 0.6 < forward.max()  # some tosses go far, others drop
    f = scene.raw_features(u)
    assert np.all(f[:, 2] >= 0) and np.all((f[:, 3] > 0) & (f[:, 3] <= 1))
    assert np.ptp(f[:, 2]) > 0.3  # flips vary


# -- Fetch --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fetch_scene() -> fetch.Fetch:
    return scenes.load("fetch")


@pytest.mark.slow
def test_fetch_starts_settled_gripper_down_above_the_table(fetch_scene) -> None:
    m = fetch_scene.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, fetch_scene.snapshot, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(m, d)
    grip, link, _ = fetch_scene._ids
    assert np.allclose(d.site_xpos[grip], fetch.GRIP_START, atol=0.01)
    assert d.xmat[link].reshape(3, 3)[:, 0] @ [0, 0, -1] > 0.99  # gripper x axis points down
    assert np.abs(d.qvel).max() < 0.05
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot0:base_link")
    assert np.allclose(d.xpos[base], [0.2869 + 0.4049, 0.2641 + 0.48, 0.0])
    assert m.nu == 0 and m.nmocap == 1


@pytest.mark.slow
@pytest.mark.parametrize("push", ["random", "down", "into obstacle"])
def test_fetch_grip_moves_at_most_5cm_per_step_and_stays_above_the_table(
    fetch_scene, push: str
) -> None:
    if push == "random":
        u = fetch_scene.sample_controls(1, np.random.default_rng(6))[0]
    elif push == "down":
        u = np.tile([0.0, 0.0, -1.0], 19)
    else:
        u = np.tile([1.0, 1.0, -0.3], 19)
    x = fetch_scene.simulate(u)["grip"]
    assert x.shape == (153, 3)
    assert np.linalg.norm(np.diff(x, axis=0), axis=1).max() <= 0.05
    assert x[:, 2].min() >= fetch.TABLE_TOP
    assert np.linalg.norm(x[-1] - x[0]) > 0.05  # it did move


@pytest.mark.slow
def test_fetch_features_are_time_averages_not_the_last_step(fetch_scene) -> None:
    """The published defect used the last step for every feature (psi of rank 1)."""
    u = fetch_scene.sample_controls(1, np.random.default_rng(7))[0]
    x = fetch_scene.simulate(u)["grip"]
    f = fetch_scene.raw_features(u[None])[0]
    assert np.allclose(f, fetch.grip_features(x))
    last = fetch.grip_features(x[-2:])
    assert not np.allclose(f[:3], last[:3])
