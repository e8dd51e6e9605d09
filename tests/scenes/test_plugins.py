"""Plug-in scenes: a file, `module:Class` and an entry point; their identity; their errors.

A tiny plug-in (a bead on a rail, numpy features, its own MJCF) is written into a temporary
folder by each test, so every route runs the real resolver, the real MuJoCo compiler and the
real `easyq` commands. The pusher example at the end is the one users copy.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from easyq_tui import cli, scenes
from easyq_tui.errors import EasyqWarning, SceneError, SessionError

REPO = Path(__file__).resolve().parents[2]
PUSHER = REPO / "examples" / "pusher" / "pusher.py"

MJCF = """<mujoco model="bead">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="rail" type="box" size="1 0.01 0.01" rgba="0.5 0.5 0.5 1"/>
    <body name="bead">
      <joint name="x" type="slide" axis="1 0 0"/>
      <geom name="bead" type="sphere" size="0.05" rgba="0.9 0.9 0.9 1"/>
    </body>
  </worldbody>
</mujoco>
"""

FEATURES = "np.stack([c[:, 0], c[:, 1] ** 2, np.sin(c[:, 2])], axis=1)"

SCENE = '''
import numpy as np
from typing import ClassVar
from easyq_tui.scenes import Scene, Trajectory


class {cls}(Scene):
    name: ClassVar[str] = "{name}"
    feature_names: ClassVar[tuple[str, ...]] = ("far right", "fast", "high")
    feature_quantities: ClassVar[tuple[str, ...]] = ("final x", "speed squared", "sine")
    feature_units: ClassVar[tuple[str, ...]] = ("m", "(m/s)²", "")
    lower: ClassVar[np.ndarray] = -np.ones(3)
    upper: ClassVar[np.ndarray] = np.ones(3)
    trace_bodies: ClassVar[tuple[str, ...]] = ("bead",)

    def raw_features(self, controls):
        c = self.check_controls(controls)
        return {features}

    def trajectory(self, u):
        t = np.linspace(0.0, 1.0, 11)
        return Trajectory(times=t, qpos=(t * u[0])[:, None])
'''


def write_scene(folder: Path, *, cls: str = "Bead", name: str = "bead", features: str = FEATURES,
                extra: str = "", mjcf: str | None = MJCF, stem: str = "bead") -> Path:
    """A plug-in scene file `<stem>.py` with its MJCF `<name>.xml` beside it."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{stem}.py"
    path.write_text(SCENE.format(cls=cls, name=name, features=features) + textwrap.dedent(extra))
    if mjcf is not None:
        (folder / f"{name}.xml").write_text(mjcf)
    return path


def easyq(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None
          ) -> subprocess.CompletedProcess[str]:
    """The `easyq` command in a new process, with this checkout first on the path."""
    full = {**os.environ, "PYTHONPATH": str(REPO), "MUJOCO_GL": "egl", **(env or {})}
    return subprocess.run([sys.executable, "-m", "easyq_tui", *args], capture_output=True,
                          text=True, cwd=cwd or REPO, env=full, timeout=300)


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("EASYQ_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("EASYQ_SESSIONS_DIR", str(tmp_path / "sessions"))
    return tmp_path / "cache"


def normalised(path: Path) -> Path:
    """Run `easyq normalise` on a plug-in (in-process); the divisors land beside it."""
    assert cli.main(["normalise", "--scene", str(path), "--n", "400"]) == 0
    return path.with_name(scenes.load(str(path)).name + ".norm.json")


# ---- the three routes ---------------------------------------------------------------------


def test_file_scene_is_found_normalised_and_pooled(tmp_path: Path, cache: Path, capsys) -> None:
    path = write_scene(tmp_path / "mine")
    scene = scenes.load(str(path))
    assert scene.locator == str(path.resolve()) and scene.origin == "file"
    assert (scene.d, scene.z, scene.name) == (3, 3, "bead")
    # the relative spelling from another folder is the same scene (one instance)
    os.chdir(tmp_path)
    try:
        assert scenes.load("mine/bead.py") is scene
        assert scenes.canonical("mine/bead.py") == str(path.resolve())
    finally:
        os.chdir(REPO)
    norm = normalised(path)
    record = json.loads(norm.read_text())
    assert norm.parent == path.parent and record["feature_names"] == list(scene.feature_names)
    # uniform controls on [-1, 1]: std of u is 1/sqrt(3), of u^2 is sqrt(4/45)
    assert record["feature_std"][0] == pytest.approx(3 ** -0.5, rel=0.1)
    assert record["feature_std"][1] == pytest.approx((4 / 45) ** 0.5, rel=0.1)
    capsys.readouterr()
    assert cli.main(["pool", "--scene", str(path), "--size", "30", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["locator"] == str(path.resolve()) and out["psi_rank"] == 3 and out["d"] == 3
    assert Path(out["cache_path"]).parent == cache


def test_module_class_route(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "labscenes"
    write_scene(package, cls="Rail", name="rail", stem="rail")
    (package / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(tmp_path))
    scene = scenes.load("labscenes.rail:Rail")
    assert scene.locator == "labscenes.rail:Rail" and scene.origin == "module"
    assert scene.mjcf_path() == package / "rail.xml"
    with pytest.raises(SceneError, match="has no Scene subclass named Nope"):
        scenes.load("labscenes.rail:Nope")
    with pytest.raises(SceneError, match=r"cannot import labscenes_nope.rail \(ModuleNotFoundError: No module named 'labscenes_nope'; is its package installed"):
        scenes.load("labscenes_nope.rail:Rail")


def test_module_route_finds_modules_of_the_current_folder(tmp_path: Path) -> None:
    write_scene(tmp_path / "cwdscenes", cls="Here", name="here", stem="here")
    (tmp_path / "cwdscenes" / "__init__.py").write_text("")
    proc = easyq("scenes", "cwdscenes.here:Here", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in proc.stdout.splitlines()]
    assert rows[-1]["locator"] == "cwdscenes.here:Here" and rows[-1]["d"] == 3


def fake_distribution(root: Path, entry: str) -> Path:
    """An installed package `beadpkg` (a dist-info folder) with an easyq.scenes entry point."""
    write_scene(root / "beadpkg", cls="Bead", name="bead", stem="scene")
    (root / "beadpkg" / "__init__.py").write_text("")
    info = root / "beadpkg-0.3.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: beadpkg\nVersion: 0.3\n")
    (info / "entry_points.txt").write_text(f"[easyq.scenes]\n{entry}\n")
    return root


def test_entry_point_route_and_easyq_scenes_lists_where_from(
        tmp_path: Path, cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = fake_distribution(tmp_path / "site", "bead = beadpkg.scene:Bead")
    env = {"PYTHONPATH": os.pathsep.join([str(REPO), str(root)])}
    proc = easyq("scenes", cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert [ln.split()[0] for ln in lines if not ln.startswith(" ")][:5] == [
        "lds", "driver", "tosser", "fetch", "bead"]
    assert "bead  (entry point of beadpkg)  3 features, 3 controls" in lines
    assert "    far right (final x, m)" in lines
    # the entry point's name is a --scene like a built-in one
    monkeypatch.syspath_prepend(str(root))
    scenes._load.cache_clear()
    assert cli.main(["normalise", "--scene", "bead", "--n", "200"]) == 0
    assert (root / "beadpkg" / "bead.norm.json").is_file()
    assert scenes.load("bead").origin == "entry point of beadpkg"
    scenes._load.cache_clear()


def test_entry_point_that_does_not_load_is_listed_with_its_error(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    root = fake_distribution(tmp_path / "site", "broken = beadpkg.missing:Nope")
    monkeypatch.syspath_prepend(str(root))
    capsys.readouterr()
    assert cli.main(["scenes"]) == 0
    assert any(ln.startswith("broken  (entry point beadpkg.missing:Nope)  cannot be loaded: ")
               for ln in capsys.readouterr().out.splitlines())
    with pytest.raises(SystemExit) as stop:
        cli.main(["pool", "--scene", "broken"])
    assert stop.value.code == 2
    assert "cannot load it (ModuleNotFoundError" in one_line(capsys.readouterr().err)


# ---- identity: the definition hash ----------------------------------------------------------


def fresh_load(path: Path):
    scenes._load.cache_clear()  # a new process would import the edited file anew
    return scenes.load(str(path))


def test_editing_the_file_or_its_mjcf_changes_the_hash_and_rebuilds_the_pool(
        tmp_path: Path, cache: Path) -> None:
    from easyq_tui.pool import load_pool

    path = write_scene(tmp_path / "edit")
    normalised(path)
    first = load_pool(fresh_load(path), 20, 0)
    assert load_pool(fresh_load(path), 20, 0).from_cache  # reloaded, not rebuilt
    hashes = {fresh_load(path).definition_hash}
    path.write_text(path.read_text() + "\n# a comment is an edit too\n")
    hashes.add(fresh_load(path).definition_hash)
    again = load_pool(fresh_load(path), 20, 0)
    assert not again.from_cache and again.fingerprint != first.fingerprint
    (path.parent / "bead.xml").write_text(MJCF.replace('size="0.05"', 'size="0.06"'))
    hashes.add(fresh_load(path).definition_hash)
    assert len(hashes) == 3
    assert len(list(cache.glob("pool-bead-n20-s0-*.npz"))) == 1  # the stale ones were removed


def test_session_of_a_plugin_resumes_from_anywhere_and_refuses_another_version(
        tmp_path: Path, cache: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    from easyq_tui import session as store
    from easyq_tui.engine import LoopSession, SessionConfig

    path = write_scene(tmp_path / "sess")
    normalised(path)
    monkeypatch.chdir(tmp_path / "sess")
    config = SessionConfig(scene="bead.py", pool_size=20, seed=0, n_samples=20)
    assert config.scene == str(path.resolve())  # stored as the way to find it again
    session = LoopSession.create(config)
    assert session.path.name.endswith("-bead.json")
    session.next_question()
    session.answer("A", 1.0)
    session.close()
    record = store.load(session.path)
    assert record.scene == str(path.resolve())
    assert record.pool["definition"] == scenes.load(str(path)).definition_hash
    monkeypatch.chdir(REPO)
    fresh_load(path)
    resumed = LoopSession.open(session.path)
    assert len(resumed.records) == 1 and resumed.scene.locator == str(path.resolve())
    resumed.close()
    # another version of the scene: one line, before any pool is built
    path.write_text(path.read_text().replace("np.sin(c[:, 2])", "np.cos(c[:, 2])"))
    fresh_load(path)
    with pytest.raises(SessionError, match=r"made with another version of the scene 'bead'"):
        LoopSession.open(session.path)
    before = session.path.read_bytes()
    capsys.readouterr()
    assert cli.main(["run", "--no-viewer", "--session", str(session.path)]) == 2
    assert "made with another version of the scene 'bead'" in one_line(capsys.readouterr().err)
    assert session.path.read_bytes() == before
    # a scene file that is gone: one line naming it
    path.unlink()
    scenes._load.cache_clear()
    assert cli.main(["replay", str(session.path), "--no-viewer"]) == 2
    assert f"scene file {path.resolve()} not found" in one_line(capsys.readouterr().err)
    assert session.path.read_bytes() == before


# ---- errors: one line, exit 2 ------------------------------------------------------------


TWO = '''

class Second(Bead):
    name: ClassVar[str] = "second"
'''

BAD_FILES = {
    "no Scene subclass": (dict(cls="Bead", extra=""), "defines no Scene subclass",
                          lambda p: p.write_text("import numpy as np\nclass Bead:\n    pass\n")),
    "two subclasses": (dict(extra=TWO), "defines 2 Scene subclasses (Bead, Second)", None),
    "broken MJCF": (dict(mjcf=MJCF.replace("</worldbody>", "")), "does not compile", None),
    "MJCF missing": (dict(mjcf=None), "cannot read its MJCF", None),
    "syntax error": (dict(extra="\ndef broken(:\n"), "cannot import it (SyntaxError", None),
    "import error": (dict(extra="\nimport not_a_module_anywhere\n"),
                     "cannot import it (ModuleNotFoundError", None),
    "bad name": (dict(name="My Scene"), "`name` must be a short lower-case name", None),
    "bounds reversed": (dict(extra="\nBead.lower = np.ones(3)\nBead.upper = -np.ones(3)\n"),
                        "lower < upper", None),
    "names and units disagree": (dict(extra="\nBead.feature_units = ('m',)\n"),
                                 "1 `feature_units` for 3 feature names", None),
    "trace body not in the model": (dict(extra="\nBead.trace_bodies = ('ghost',)\n"),
                                    "`trace_bodies` names 'ghost'", None),
    "not a python file": (dict(stem="bead"), "is not a Python file",
                          lambda p: p.rename(p.with_suffix(".txt"))),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
@pytest.mark.parametrize("command", ["run", "scenes"])
def test_bad_scene_file_is_one_line_exit_2(tmp_path: Path, cache: Path, capsys, case: str,
                                          command: str) -> None:
    kwargs, message, change = BAD_FILES[case]
    path = write_scene(tmp_path / "bad", **kwargs)
    if change is not None:
        change(path)
        path = path if path.exists() else path.with_suffix(".txt")
    capsys.readouterr()
    argv = [command, str(path)] if command == "scenes" else [command, "--scene", str(path)]
    with pytest.raises(SystemExit) as stop:  # argparse's --scene check, or the command's
        raise SystemExit(cli.main(argv))
    assert stop.value.code == 2
    assert message in one_line(capsys.readouterr().err)


def test_two_subclasses_pick_one_with_path_colon_class(tmp_path: Path) -> None:
    path = write_scene(tmp_path / "two", extra=TWO)
    (path.parent / "second.xml").write_text(MJCF)
    scene = scenes.load(f"{path}:Second")
    assert scene.name == "second" and scene.locator == f"{path.resolve()}:Second"


SHAPES = {
    "one column short": "c[:, :2]",
    "one column more": "np.concatenate([c, c[:, :1]], axis=1)",
    "a row short": "c[1:]",
    "flat": "c[:, 0]",
    "a scalar": "0.0",
    "not numbers": "[['a'] * 3] * len(c)",
}


@pytest.mark.parametrize("case", sorted(SHAPES))
def test_features_of_the_wrong_shape_are_one_line_exit_2(tmp_path: Path, cache: Path, capsys,
                                                         case: str) -> None:
    path = write_scene(tmp_path / "shape", features=SHAPES[case])
    capsys.readouterr()
    assert cli.main(["normalise", "--scene", str(path), "--n", "50"]) == 2
    line = one_line(capsys.readouterr().err.replace(
        "easyq normalise: note: the spec asks for >= 10000 rollouts, using 50\n", ""))
    assert "raw_features" in line and ("returned shape" in line or "did not return numbers" in line)


@pytest.mark.parametrize("seed", range(4))
def test_nan_or_inf_anywhere_is_named_one_line_exit_2(tmp_path: Path, cache: Path, capsys,
                                                      seed: int) -> None:
    rng = np.random.default_rng(seed)
    row, col = int(rng.integers(0, 50)), int(rng.integers(0, 3))
    bad = ("np.nan", "np.inf", "-np.inf")[seed % 3]
    features = (f"(lambda f: (f.__setitem__(({row}, {col}), {bad}), f)[1])({FEATURES})")
    path = write_scene(tmp_path / f"nan{seed}", features=features)
    capsys.readouterr()
    assert cli.main(["normalise", "--scene", str(path), "--n", "50"]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    names = ("far right", "fast", "high")
    assert f"for trajectory #{row}, feature {names[col]!r}; features must be finite" in err


def test_rank_deficient_psi_is_a_one_line_warning_not_an_error(tmp_path: Path, cache: Path,
                                                               capsys) -> None:
    # feature 3 = feature 1 + feature 2: every psi lies in a plane
    path = write_scene(tmp_path / "rank", features=(
        "np.stack([c[:, 0], c[:, 1] ** 2, c[:, 0] + 2 * c[:, 1] ** 2], axis=1)"))
    assert cli.main(["normalise", "--scene", str(path), "--n", "400"]) == 0
    err = capsys.readouterr().err
    assert "warning: scene" in err and "psi has rank 2 of d = 3" in err
    with pytest.warns(EasyqWarning, match=r"psi has rank 2 of d = 3"):
        from easyq_tui.pool import load_pool

        load_pool(str(path), 30, 0)
    proc = easyq("pool", "--scene", str(path), "--size", "30",
                 env={"EASYQ_CACHE_DIR": str(cache)})
    assert proc.returncode == 0
    assert one_line(proc.stderr).startswith("easyq pool: warning: scene ")
    assert "psi rank 2 of d = 3" in proc.stdout


def test_session_files_name_their_scene_by_locator(tmp_path: Path) -> None:
    """What a session file's `scene` may be, checked without importing anything."""
    assert scenes.is_locator("driver") and not scenes.is_locator("moonbase")
    assert scenes.is_locator(str(tmp_path / "gone.py")) and scenes.is_locator("pkg.mod:Cls")
    assert not scenes.is_locator("x" * 300) and not scenes.is_locator("")


# ---- the pusher example -------------------------------------------------------------------


@pytest.fixture(scope="module")
def pusher():
    pytest.importorskip("gymnasium", reason="the pusher example needs the examples extra")
    return scenes.load(str(PUSHER))


def test_pusher_uses_only_the_public_api() -> None:
    import ast

    tree = ast.parse(PUSHER.read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {a.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                 for a in node.names}
    ours = {m for m in imported if m and m.startswith("easyq_tui")}
    assert ours == {"easyq_tui.scenes", "easyq_tui.scenes.marks"}
    private = [n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)
               and n.attr.startswith("_") and not n.attr.startswith("__")
               and not (isinstance(n.value, ast.Name) and n.value.id == "self")]
    assert private == [], private


def test_pusher_pool_is_full_rank_and_a_simulated_user_gets_five_questions(
        pusher, cache: Path) -> None:
    from easyq_tui import users
    from easyq_tui.engine import LoopSession, SessionConfig
    from easyq_tui.pool import psi_rank

    assert pusher.d == 5 and pusher.z == 6 and pusher.locator == str(PUSHER)
    session = LoopSession.create(SessionConfig(scene=str(PUSHER), pool_size=50, seed=0,
                                               n_samples=50))
    pool = session.pool
    assert pool.features.shape == (50, 5) and np.all(np.isfinite(pool.features))
    assert psi_rank(pool.features, np.random.default_rng(0)) == 5
    # the object really is pushed in some trajectories, and not in others
    raw = pusher.raw_from_normalised(pool.features)
    assert raw[:, 0].min() < 0.25 < raw[:, 0].max()
    rng = np.random.default_rng(1)
    user = users.make_user(5, rng)
    for _ in range(5):
        q = session.next_question()
        psi = q.features_a - q.features_b
        session.answer(("A", "B", "equal")[users.answer(user, psi, q.weak, rng)], 1.0)
    belief = session.belief()
    session.close()
    assert len(session.records) == 5 and belief.n_answers == 5
    assert float(belief.mean @ user.w) > 0  # five answers already point the right way


def test_pusher_divisors_are_stored_beside_it(pusher) -> None:
    record = json.loads((PUSHER.parent / "pusher.norm.json").read_text())
    assert record["n"] >= 10000 and record["feature_names"] == list(pusher.feature_names)
    assert pusher.norm_path() == PUSHER.parent / "pusher.norm.json"


def test_pusher_rollout_moves_the_arm_and_the_object(pusher) -> None:
    u = np.array([0.2, 0.38, 0.0, 0.8, 0.38, 0.0])  # lower the gripper, sweep it to the goal
    roll = pusher.rollout(u)
    obj = pusher.model.body("object").id
    tips = pusher.model.body("tips_arm").id
    assert roll.T == 91
    assert np.linalg.norm(roll.xpos[-1, obj] - roll.xpos[0, obj]) > 0.1
    assert np.linalg.norm(roll.xpos[-1, tips] - roll.xpos[0, tips]) > 0.3
    raw = pusher.raw_features(u[None])[0]
    assert raw[0] < 0.1  # pushed to within 10 cm of the goal (it starts 0.29 m away)
    still = pusher.raw_features(np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]))[0]
    assert still[0] == pytest.approx(0.2858, abs=1e-3)  # an arm at rest leaves it there


async def test_easyq_run_on_the_pusher_asks_in_the_app_and_shows_both_arms(
        pusher, cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`easyq run --scene examples/pusher/pusher.py` as the command builds it: the flags, the
    session, the viewer; then two answers by key under Textual's Pilot."""
    from easyq_tui import session as store
    from easyq_tui.commands import run
    from easyq_tui.tui.app import make_app
    from tests.tui.helpers import settle, text_of

    monkeypatch.chdir(REPO)
    args = cli.build_parser().parse_args(
        ["run", "--scene", "examples/pusher/pusher.py", "--pool", "50", "--port", "0"])
    assert args.scene == str(PUSHER)
    session = run.open_session(args, run.PoolProgress())
    viewer = run.make_viewer(args, session.scene)
    assert viewer is not None
    app = make_app(session, viewer=viewer)
    try:
        async with app.run_test(size=(110, 34)) as pilot:
            await settle(pilot)
            for key in ("1", "2"):
                await pilot.press(key)
                await settle(pilot)
            for _ in range(100):  # the viewer shows the third question's pair off the loop
                if viewer._mode == "pair" and viewer._title.startswith("Question 3"):
                    break
                await pilot.pause(0.05)
            assert viewer._mode == "pair" and viewer._title.startswith("Question 3")
            assert viewer.url.startswith("http://127.0.0.1:")
            # the status line names the scene, not its path, so the viewer's address fits
            status = text_of(pilot, "#status")
            assert status.strip().startswith("easyq pusher ") and "3D view: http://127.0.0.1:" in status
            # both copies of the arm are in the page, A and B side by side along y
            a = viewer.node("/cand_a").position
            b = viewer.node("/cand_b").position
            np.testing.assert_allclose(np.asarray(b) - np.asarray(a), pusher.side_offset)
    finally:
        viewer.stop()
        session.close()
    record = store.load(session.path)
    assert [q.answer for q in record.queries] == ["A", "B"]
    assert record.scene == str(PUSHER) and session.path.name.endswith("-pusher.json")


def test_a_scene_with_no_framing_is_drawn_from_its_model_extent(tmp_path: Path, cache: Path) -> None:
    """Only the required attributes: the viewer frames the model from its size."""
    from easyq_tui.viewer import Viewer

    path = write_scene(tmp_path / "bare", extra="\nBead.trace_bodies = ()\n")
    scene = scenes.load(str(path))
    assert scene.trace_bodies == () and scene.side_offset[0] > 0.5  # the 2 m rail, and a gap
    assert scene.camera_position[1] < scene.camera_look_at[1]  # in front, looking at it
    viewer = Viewer(scene, port=0)
    viewer.start()
    try:
        a, b = (scene.rollout(u) for u in scene.sample_controls(2, np.random.default_rng(0)))
        viewer.show_pair(a, b, title="Question 1", weak=True)
        bead = scene.model.body("bead").id
        offset = np.asarray(viewer.node("/cand_b").position) - viewer.node("/cand_a").position
        np.testing.assert_allclose(offset, scene.side_offset)
        assert a.xpos.shape[1] == scene.model.nbody and a.xpos[-1, bead, 0] != 0.0
    finally:
        viewer.stop()
