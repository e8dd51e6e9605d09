"""Every feature's name says what a larger value means, checked on real rollouts.

For each scene and feature: two trajectories that differ in the named quantity the way the
name says (A "more in the lane centre" than B, A "more off the target speed" than B, ...).
The premise is measured from the viewer's rollout (`scene.rollout`: body poses from MuJoCo
kinematics and the MJCF's geometry), a code path apart from `raw_features`; then the
feature must be larger for A. Driver, LDS and Fetch use built controls; Tosser's tosses are
hard to aim, so it picks the pair from a fixed random sample by the measured quantity.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import mujoco
import numpy as np
import pytest

from easyq_tui import scenes
from easyq_tui.rollout import Rollout
from easyq_tui.scenes import driver, lds

Measure = Callable[[Rollout], float]


def body(scene_name: str, name: str) -> int:
    return mujoco.mj_name2id(scenes.load(scene_name).model, mujoco.mjtObj.mjOBJ_BODY, name)


@cache
def geom_world(scene_name: str, name: str) -> np.ndarray:
    """(3,) a static geom's world position, from the MJCF."""
    model = scenes.load(scene_name).model
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data.geom_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)].copy()


def forward_axis(quat: np.ndarray) -> np.ndarray:
    """(T, 4) wxyz orientations -> (T, 3) the body's local +x axis in the world."""
    w, x, y, z = quat.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=1)


def check(scene_name: str, feature: str, more: np.ndarray, less: np.ndarray, measure: Measure,
          fps: float) -> None:
    """The quantity `feature` names is larger for `more` (premise), and so is that feature."""
    scene = scenes.load(scene_name)
    assert feature in scene.feature_names, f"{scene_name} has no feature named {feature!r}"
    k = scene.feature_names.index(feature)
    measured = [measure(scene.rollout(u, fps=fps)) for u in (more, less)]
    assert measured[0] > measured[1], f"premise: {scene.feature_names[k]} {measured}"
    f = scene.features(np.stack([more, less]))[:, k]
    assert f[0] > f[1], (
        f"'{scene.feature_names[k]}' is larger for the trajectory with less of it: {f} "
        f"(measured {measured})"
    )


# -- Driver: states at 10 frames per second are exactly the simulated ones ------------------

def driving(*pairs: tuple[float, float]) -> np.ndarray:
    """(10,) controls from five held (steer, accel) pairs."""
    return np.array(pairs, dtype=float).reshape(-1)


STRAIGHT = driving(*[(0.0, 0.5)] * 5)  # the centre lane, just behind the merging car
TO_THE_LEFT_LANE = driving((0.45, 0.5), (0.0, 0.5), (-0.45, 0.5), (0.0, 0.5), (0.0, 0.5))
HOLDS_SPEED_1 = driving(*[(0.0, 1.0)] * 5)  # v -> 1 (friction 1, accel 1)
REVERSES = driving(*[(0.0, -1.0)] * 5)
CIRCLES = driving(*[(1.0, 1.0)] * 5)


def lane_centres() -> np.ndarray:
    """Lane centres: midpoints between the road's markings, read from the MJCF."""
    names = ("edge_left", "lane_line_left", "lane_line_right", "edge_right")
    xs = np.sort([geom_world("driver", n)[0] for n in names])
    return (xs[:-1] + xs[1:]) / 2


def ego(r: Rollout) -> tuple[np.ndarray, np.ndarray]:
    """The ego car's (T, 3) positions and (T, 3) forward axes."""
    i = body("driver", "ego")
    return r.xpos[:, i], forward_axis(r.xquat[:, i])


def lane_centred(r: Rollout) -> float:
    pos, _ = ego(r)
    return -float(np.abs(pos[:, 0, None] - lane_centres()).min(axis=1).mean())


def off_speed_1(r: Rollout) -> float:
    pos, fwd = ego(r)
    v = np.sum(np.diff(pos, axis=0) * fwd[:-1], axis=1) * r.fps  # signed: reversing is < 0
    return float(np.mean(np.abs(v - 1.0)))


def along_road(r: Rollout) -> float:
    _, fwd = ego(r)
    return float(fwd[:, 1].mean())  # the road runs along +y


def near_other(r: Rollout) -> float:
    pos, _ = ego(r)
    return -float(np.linalg.norm(pos - r.xpos[:, body("driver", "other")], axis=1).mean())


DRIVER_CASES = [
    pytest.param("in a lane centre", STRAIGHT, CIRCLES, lane_centred,
                 id="in a lane centre: straight vs circling"),
    pytest.param("off the target speed", REVERSES, HOLDS_SPEED_1, off_speed_1,
                 id="off the target speed: reversing vs holding 1"),
    pytest.param("heading along the road", STRAIGHT, CIRCLES, along_road,
                 id="heading along the road: straight vs circling"),
    pytest.param("close to the other car", STRAIGHT, TO_THE_LEFT_LANE, near_other,
                 id="close to the other car: its lane vs a lane away"),
]


@pytest.mark.parametrize(("feature", "more", "less", "measure"), DRIVER_CASES)
def test_driver_feature_names(feature: str, more: np.ndarray, less: np.ndarray,
                              measure: Measure) -> None:
    check("driver", feature, more, less, measure, fps=1 / driver.DT)


# -- LDS: a pushed bead vs one at rest; a bead parked on its marker vs one left at 0 ---------

def lds_controls(bead: int, profile: list[float]) -> np.ndarray:
    """(15,) controls driving only `bead` (0-based) with one input per interval."""
    u = np.zeros((lds.INTERVALS, 3))
    u[:, bead] = profile
    return u.reshape(-1)


def parked_on_marker(bead: int) -> np.ndarray:
    """Accelerate for two intervals, brake for two: the bead stops exactly at position 1."""
    a = 1.0 / (100 * lds.POSITION_GAIN[bead] * lds.CONTROL_GAIN[bead])
    return lds_controls(bead, [a, a, -a, -a, 0.0])


def bead_height(r: Rollout, bead: int) -> np.ndarray:
    return r.xpos[:, body("lds", f"bead{bead + 1}"), 2]


def lds_speed(bead: int) -> Measure:
    return lambda r: float(np.abs(np.diff(bead_height(r, bead))).mean())


def lds_off_marker(bead: int) -> Measure:
    marker = geom_world("lds", f"marker{bead + 1}")[2]
    return lambda r: float(np.abs(bead_height(r, bead) - marker).mean())


LDS_CASES = []
for _b in range(3):
    LDS_CASES += [
        pytest.param(f"bead {_b + 1} speed", lds_controls(_b, [lds.INPUT_BOUND[_b]] * 5),
                     np.zeros(15), lds_speed(_b), id=f"bead {_b + 1} speed: pushed vs at rest"),
        pytest.param(f"bead {_b + 1} off its marker", np.zeros(15), parked_on_marker(_b),
                     lds_off_marker(_b), id=f"bead {_b + 1} off its marker: at rest vs parked"),
    ]


@pytest.mark.parametrize(("feature", "more", "less", "measure"), LDS_CASES)
def test_lds_feature_names(feature: str, more: np.ndarray, less: np.ndarray,
                           measure: Measure) -> None:
    check("lds", feature, more, less, measure, fps=lds.STEPS_PER_SECOND)


# -- Fetch: the gripper moved toward / away from things, or kept still -----------------------

def reach(first: tuple[float, float, float]) -> np.ndarray:
    """(57,) controls: one held displacement, then the gripper holds still."""
    u = np.zeros((19, 3))
    u[0] = first
    return u.reshape(-1)


def gripper(r: Rollout) -> np.ndarray:
    return r.xpos[:, body("fetch", "robot0:gripper_link")]


def fetch_near(target: str) -> Measure:
    return lambda r: -float(
        np.linalg.norm(gripper(r) - r.xpos[:, body("fetch", target)], axis=1).mean()
    )


def near_table_top(r: Rollout) -> float:
    model = scenes.load("fetch").model
    half_height = model.geom_size[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table"), 2]
    top = geom_world("fetch", "table")[2] + half_height
    return -float(np.abs(gripper(r)[:, 2] - top).mean())


def gripper_speed(r: Rollout) -> float:
    return float(np.linalg.norm(np.diff(gripper(r), axis=0), axis=1).mean() * r.fps)


SHUTTLE = np.tile([[1.0, 0, 0], [-1.0, 0, 0]], (10, 1))[:19].reshape(-1)  # back and forth in x

FETCH_CASES = [
    pytest.param("close to the goal", reach((0.4, 0.1, -0.3)), reach((-0.5, -0.5, 0.5)),
                 fetch_near("goal"), id="close to the goal: toward vs away"),
    pytest.param("close to the table top", reach((0, 0, -0.4)), reach((0, 0, 0.6)),
                 near_table_top, id="close to the table top: down vs up"),
    pytest.param("close to the obstacle", reach((0.3, 0.6, 0)), reach((0, -0.6, 0)),
                 fetch_near("obstacle"), id="close to the obstacle: toward vs away"),
    pytest.param("gripper speed", SHUTTLE, np.zeros(57), gripper_speed,
                 id="gripper speed: shuttling vs still"),
]


@pytest.mark.slow  # a Fetch rollout costs ~70 ms of physics, twice per trajectory here
@pytest.mark.parametrize(("feature", "more", "less", "measure"), FETCH_CASES)
def test_fetch_feature_names(feature: str, more: np.ndarray, less: np.ndarray,
                             measure: Measure) -> None:
    check("fetch", feature, more, less, measure, fps=100.0)


# -- Tosser: the extremes of a fixed random sample, by the measured quantity -----------------

TOSS_FPS = 500.0  # one frame per physics step
OBSERVED = 200  # the features look at steps 200..999


def obj(r: Rollout) -> np.ndarray:
    return r.xpos[OBSERVED:, body("tosser", "object")]


def thrown_forward(r: Rollout) -> float:
    return float(np.max(-obj(r)[:, 1]))  # tossing goes along -y, away from the post at 0


def highest(r: Rollout) -> float:
    return float(np.max(obj(r)[:, 2]))


def flips(r: Rollout) -> float:
    q = r.xquat[OBSERVED:, body("tosser", "object")]
    angle = np.unwrap(2 * np.arctan2(q[:, 1], q[:, 0]))  # a rotation about x only
    return float(np.abs(np.diff(angle)).sum() / (2 * np.pi))


def near_basket(r: Rollout) -> float:
    end = obj(r)[-1, :2]
    baskets = [r.xpos[-1, body("tosser", b), :2] for b in ("basket_red", "basket_green")]
    return -float(min(np.linalg.norm(end - b) for b in baskets))


TOSSER_MEASURES: dict[str, Measure] = {
    "distance thrown forward": thrown_forward,
    "maximum height": highest,
    "number of flips": flips,
    "lands near a basket": near_basket,
}


@cache
def tosses() -> tuple[np.ndarray, np.ndarray]:
    """A fixed random sample of 24 tosses and their (24, 4) measured quantities."""
    scene = scenes.load("tosser")
    controls = scene.sample_controls(24, np.random.default_rng(13))
    rollouts = [scene.rollout(u, fps=TOSS_FPS) for u in controls]
    return controls, np.array([[m(r) for m in TOSSER_MEASURES.values()] for r in rollouts])


def ranks(x: np.ndarray) -> np.ndarray:
    return np.argsort(np.argsort(x)).astype(float)


@pytest.mark.slow  # 24 tosses simulated and replayed through the viewer's kinematics
@pytest.mark.parametrize("feature", TOSSER_MEASURES)
def test_tosser_feature_names(feature: str) -> None:
    controls, measured = tosses()
    m = measured[:, list(TOSSER_MEASURES).index(feature)]
    hi, lo = int(np.argmax(m)), int(np.argmin(m))
    check("tosser", feature, controls[hi], controls[lo], TOSSER_MEASURES[feature], fps=TOSS_FPS)
    # Across the whole sample, too, the feature rises with the measured quantity.
    scene = scenes.load("tosser")
    f = scene.features(controls)[:, scene.feature_names.index(feature)]
    assert np.corrcoef(ranks(f), ranks(m))[0, 1] > 0.8


# -- every scene ----------------------------------------------------------------------------

CHECKED = {
    "lds": LDS_CASES,
    "driver": DRIVER_CASES,
    "tosser": list(TOSSER_MEASURES),
    "fetch": FETCH_CASES,
}


@pytest.mark.parametrize("name", scenes.names())
def test_every_feature_name_is_checked(name: str) -> None:
    """The cases above cover every feature of every scene, by its current name."""
    checked = {c if isinstance(c, str) else c.values[0] for c in CHECKED[name]}
    assert checked == set(scenes.load(name).feature_names)


@pytest.mark.parametrize("name", scenes.names())
def test_every_feature_has_a_quantity_and_unit(name: str) -> None:
    scene = scenes.load(name)
    assert len(scene.feature_quantities) == len(scene.feature_units) == scene.d
    assert all(q.strip() for q in scene.feature_quantities)
    phrase = scene.feature_phrase(0)
    assert phrase.startswith(scene.feature_quantities[0])
    raw = scene.raw_from_normalised(np.ones(scene.d))
    np.testing.assert_allclose(raw, scene.feature_std)
